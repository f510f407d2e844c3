"""The compiled engine of the batch solver: a chunk packed, solved by the kernel.

:func:`solve_chunk` takes what :meth:`parashock.forward.chunk.Chunk.solve` takes and
returns what it returns (the summary columns, the histories, the failures with their
reasons, the filling-time evaluations), computed by the numba kernel
(:mod:`parashock.forward.kernel_block`) instead of numpy arrays. The setup the two
engines share (the per-case constants, the filling's start and the checks that raise
on bad input) is the numpy path's own.

The engine is chosen per call (``engine=`` of :func:`~parashock.forward.batch.solve_batch`)
or for a whole process by :func:`set_engine` or the environment variable
``PARASHOCK_ENGINE`` (``numba``, the default, or ``numpy``, the reference the tests
compare it with). The kernel compiles on its first use and is cached on disk
(numba's ``cache=True``), so later processes load it in well under a second.
"""

from __future__ import annotations

import math
import os
import threading

import numpy as np

from parashock.exceptions import OptionsError
from parashock.forward.chunk import END_KEYS, SUMMARY_KEYS
from parashock.forward.integrator import MAX_WINDOW_STEPS
from parashock.forward.results import history_columns
from parashock.physics.dynamics import filling_start
from parashock.physics.geometry import get_cap

__all__ = [
    "ENGINES",
    "solve_chunk",
    "set_engine",
    "default_engine",
    "resolve_engine",
]

ENGINES = ("numba", "numpy")
"""The engines of the batch solver: the compiled kernel, and the numpy path."""

_ENGINE_VARIABLE = "PARASHOCK_ENGINE"

_KERNEL_LOCK = threading.Lock()
"""One kernel call at a time in a process: the kernel releases the GIL while it
runs, and numba's default threading layer (workqueue) must not be entered by two
threads at once; the kernel's own threads are the parallelism."""

_HISTORY_BYTES = 64 * 2**20
"""Most memory the kernel's history buffer of one call takes (sized for the most
nodes a case may have); a chunk with more cases is solved in parts, each part's
buffer trimmed to the nodes its cases used (each case is solved on its own: the
results are the same)."""


def set_engine(engine: str) -> None:
    """Make ``engine`` the default of this process (and of workers it starts)."""
    resolve_engine(engine)
    os.environ[_ENGINE_VARIABLE] = engine


def default_engine() -> str:
    """The process's engine: ``PARASHOCK_ENGINE``, else ``"numba"``."""
    return resolve_engine(os.environ.get(_ENGINE_VARIABLE) or "numba")


def resolve_engine(engine: str | None) -> str:
    """``engine`` checked (``None``: the process's default)."""
    if engine is None:
        return default_engine()
    if engine not in ENGINES:
        raise OptionsError(
            f"engine: expected one of {', '.join(ENGINES)}, found {engine!r}"
        )
    return engine


def _case_table(cases, pair, fill_start, volume_gain) -> np.ndarray:
    """The kernel's case table (:data:`~parashock.forward.kernel_terms.CASE_COLUMNS`)."""
    g = cases.geometry
    n = cases.n
    mouth = np.inf if g.mouth_diameter is None else g.mouth_diameter
    gain = np.full(n, np.nan) if volume_gain is None else volume_gain
    columns = (
        cases.suspended_mass,
        cases.system_mass,
        cases.air_density,
        cases.snatch_velocity,
        cases.nominal_diameter,
        cases.drag_coefficient,
        cases.load_drag_area,
        cases.trajectory_angle,
        cases.free.astype(float),
        cases.gravity,
        g.line_length,
        g.max_projected_area,
        g.max_projected_diameter,
        g.max_volume,
        mouth,
        fill_start,
        gain,
        pair,
    )
    return np.ascontiguousarray(
        np.column_stack(
            [np.broadcast_to(np.asarray(c, dtype=float), (n,)) for c in columns]
        )
    )


def _option_row(options) -> np.ndarray:
    """The kernel's option row (:data:`~parashock.forward.kernel_terms.OPTION_COLUMNS`)."""
    from parashock.forward.kernel_terms import APPARENT_MASS_CODES

    cap = get_cap(options.cap)
    area = options.initial_drag_area
    return np.array(
        [
            float(options.mode == "continuity"),
            cap.volume_coefficient,
            cap.arc_coefficient,
            float(APPARENT_MASS_CODES[options.apparent_mass]),
            float(options.included_mass),
            float(options.initial_phase == "transit"),
            float(options.initial_phase_end),
            np.nan if area is None else float(area),
            float(options.end_time),
        ]
    )


def _own(values) -> np.ndarray:
    """A fresh, writable, C-ordered float copy of ``values``.

    The one array type the kernel is compiled for: numba compiles again for a
    read-only or strided array.
    """
    return np.array(values, dtype=np.float64, order="C", copy=True)


def block_order(cases, pair) -> np.ndarray:
    """The order in which the kernel takes a chunk's cases: by pair, then mass ratio.

    A block of lanes iterates until its slowest case has converged, and the passes
    a case needs follow its mass ratio m_l / (rho D0^3) more than anything else
    (how far the load decelerates from the first guess's no-deceleration picture):
    blocks of like cases need fewer passes (continuity mode over the paper's range:
    8.5 search and 2.5 fine passes a block against 11.3 and 3.0 in random order;
    prescribed_area: 6.6 search passes against 7.8). Each case's result is its own
    whatever its block, so the order changes nothing but the time; one pair's
    cases stay together, so that a block evaluates few pairs.
    """
    n = cases.n
    ratio = np.broadcast_to(
        np.asarray(
            cases.suspended_mass / (cases.air_density * cases.nominal_diameter**3),
            dtype=float,
        ),
        (n,),
    )
    return np.lexsort((ratio, np.broadcast_to(np.asarray(pair), (n,))))


def _coefficients(spline) -> np.ndarray:
    """A stacked piecewise polynomial's coefficients as (pair, interval, power)."""
    return _own(np.transpose(spline.c, (2, 1, 0)))


def solve_chunk(
    stack,
    pair,
    cases,
    steps,
    imposed,
    histories,
    tol,
    max_iterations,
    guess=None,
    duration=None,
    start=None,
):
    """A chunk solved by the kernel: as :meth:`~parashock.forward.chunk.Chunk.solve`.

    Parameters
    ----------
    stack : FunctionStack
        The batch's function pairs on one grid.
    pair : numpy.ndarray
        The pair of each case of the chunk.
    cases : Cases
        The chunk's cases.
    steps : tuple of int
        RK4 steps per table interval: the run's and the filling-time search's (0:
        none).
    imposed : numpy.ndarray or None
        Imposed t_f per case [s], or ``None`` (from continuity).
    histories : bool
        Return the node histories.
    tol, max_iterations : float, int
        Of the filling-time iteration.
    guess : numpy.ndarray, optional
        First t_f guesses [s] (NaN: none).
    duration : numpy.ndarray, optional
        Per case, the windowed run's length from its start [s] (inf: to
        ``options.end_time``).
    start : float, optional
        T at which a windowed run starts (0 or 1).

    Returns
    -------
    tuple
        ``(summary, histories, failures, evaluations)``, as ``Chunk.solve``'s.
    """
    steps, search = steps
    import numba

    from parashock.forward.kernel_block import solve_cases
    from parashock.forward.kernelcache import refresh

    refresh(solve_cases)  # the cache compiled from these sources, or none

    options = cases.options
    n = cases.n
    fill_start, volume_gain = filling_start(cases, stack.a0[pair], stack.a_max[pair])
    table = _case_table(cases, pair, fill_start, volume_gain)
    opt = _option_row(options)
    grid = _own(stack.grid)
    area = _coefficients(stack.area)
    rate = _coefficients(stack.area_rate)
    inflow = _coefficients(stack.inflow)
    h = float(np.min(np.diff(grid))) / steps
    windowed = duration is not None or start is not None
    first = 0.0 if start is None else float(start)
    knot_max = (grid.size + 1) * steps + 1
    if windowed:
        open_max = MAX_WINDOW_STEPS + 1
    else:
        open_max = max(1, math.ceil((options.end_time - 1.0) / h - 1e-9)) + 1
    kmax = max(knot_max, open_max)
    width = (grid.size * steps + 2 + open_max + 2) if histories else 0
    imposed_tf = np.full(n, np.nan) if imposed is None else _own(imposed)
    guesses = np.full(n, np.nan) if guess is None else _own(guess)
    durations = np.full(n, np.inf) if duration is None else _own(duration)
    # the kernel sees the cases in blocks of like ones (block_order); the results
    # are put back in the chunk's order below
    order = block_order(cases, pair)
    table = table[order]  # a new C-ordered array
    imposed_tf, guesses, durations = imposed_tf[order], guesses[order], durations[order]
    summary = np.full((n, 10), np.nan)
    codes = np.zeros(n, dtype=np.int64)
    values = np.full(n, np.nan)
    evaluations = np.zeros(n, dtype=np.int64)
    search_evaluations = np.zeros(n, dtype=np.int64)
    parts = [slice(0, n)]
    if histories:
        per_part = max(1, _HISTORY_BYTES // (8 * 8 * width))
        parts = [slice(k, min(k + per_part, n)) for k in range(0, n, per_part)]
    node_rows = []
    for part in parts:
        m = part.stop - part.start
        hist = np.full((m, 8, width), np.nan) if histories else np.empty((m, 8, 0))
        with _KERNEL_LOCK:
            solve_cases(
                table[part],
                opt,
                grid,
                area,
                rate,
                inflow,
                int(steps),
                int(search),
                h,
                float(tol),
                int(max_iterations),
                _own(imposed_tf[part]),
                _own(guesses[part]),
                windowed,
                first,
                _own(durations[part]),
                kmax,
                MAX_WINDOW_STEPS,
                summary[part],
                hist,
                codes[part],
                values[part],
                evaluations[part],
                search_evaluations[part],
                numba.get_num_threads(),
            )
        if histories:  # each part trimmed to the nodes its cases used
            used = int(np.max(np.sum(np.isfinite(hist[:, 0, :]), axis=1), initial=1))
            node_rows.append(hist[:, :, :used].copy())
    back = np.empty_like(order)
    back[order] = np.arange(n)
    summary, codes, values = summary[back], codes[back], values[back]
    evaluations, search_evaluations = evaluations[back], search_evaluations[back]
    failures = _failures(codes, values, max_iterations)
    bad = np.zeros(n, dtype=bool)
    bad[list(failures)] = True
    names = ("max_force", "peak_time", "filling_time", "velocity_at_fill")
    out = {k: summary[:, j] for j, k in enumerate(names)}
    out["opening_force_factor"] = summary[:, 0] / cases.reference_force()
    out["initial_phase_end"] = summary[:, 4]
    keys = SUMMARY_KEYS
    if windowed:
        keys = SUMMARY_KEYS + END_KEYS
        for j, k in enumerate(END_KEYS):
            out[k] = summary[:, 5 + j]
    result = {k: np.where(bad, np.nan, np.asarray(out[k], dtype=float)) for k in keys}
    hist_out = None
    if histories:
        width = max(r.shape[2] for r in node_rows)
        rows = np.concatenate(
            [
                np.pad(r, ((0, 0), (0, 0), (0, width - r.shape[2])), constant_values=np.nan)
                for r in node_rows
            ],
            axis=0,
        )
        rows = rows[back]
        rows[bad] = np.nan
        tf = result["filling_time"]
        hist_out = history_columns(*(rows[:, k, :] for k in range(8)), tf[:, None])
    return result, hist_out, failures, (evaluations, search_evaluations)


def _failures(codes, values, max_iterations) -> dict[int, str]:
    """The failed cases' reasons, worded as the numpy path's."""
    failures = {}
    for k in np.flatnonzero(codes):
        code, value = int(codes[k]), float(values[k])
        if code == 1:
            why = "the load stops before the canopy fills"
        elif code == 2:
            why = (
                f"no filling time found in {max_iterations} iterations (last t_f = "
                f"{value:.4g} s; a load this light for the canopy stops within one "
                "fixed step: use the reference solver)"
            )
        elif code == 3:
            why = f"the velocity fell to zero at T = {value:.4g}"
        elif code == 4:
            why = f"the state became non-finite at T = {value:.4g}"
        elif code == 5:
            why = f"T_0 = D0/(2 v_s t_f) reaches {value:.3g}: no inflation"
        else:
            why = "the force history is not finite"
        failures[int(k)] = why
    return failures
