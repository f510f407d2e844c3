"""Batch forward solver: many cases at once, integrated with numpy arrays.

The same equations as the reference solver (:mod:`parashock.physics.dynamics`),
integrated by the classical fourth-order Runge-Kutta method with fixed steps in T,
cases along one axis. The steps are aligned with the knots of the function table
(``steps_per_interval`` steps per table interval) and with the segment boundaries
T_0 and 1, so that the piecewise-cubic input functions are smooth inside every step
and the method keeps its order. The velocity is integrated by its horizontal and
vertical components, in which the equations of motion need no trigonometric
function (see :mod:`parashock.forward.integrator`), and the stages evaluate the
coefficients of :class:`~parashock.physics.dynamics.Motion`. In ``prescribed_area``
mode a(T), the masses and the inlet area depend on T only: on a grid shared by the
cases (a fixed T_0) their coefficients are evaluated once per chunk and serve every
pass of the filling-time iteration.

The filling time is found per case by a safeguarded secant iteration on the same
continuity condition as the reference solver: ``prescribed_area``,
t_f * integral S_in phi v dT = V(1) - V(0); ``continuity``, Dp(T = 1) = Dp_max, with
the continuity rate held at its Dp_max value beyond it so that the condition is
smooth in t_f (Dp grows strictly, so this is "Dp first reaches Dp_max at T = 1").
It runs in two phases: a search at one RK4 step a table interval (``search_steps``),
then the iteration at the full steps from the search's root
(:meth:`~parashock.forward.fillingtime.FillingTimeChunk.solve_filling_time`).
The force peak is refined between nodes on the cubic Hermite interpolant of the
states (:mod:`parashock.forward.peaks`).

The solver's parts: the stage terms (:mod:`~parashock.forward.stages`), the chunk
integrator (:mod:`~parashock.forward.integrator`), the filling-time iteration
(:mod:`~parashock.forward.fillingtime`) and the final pass of a chunk
(:mod:`~parashock.forward.chunk`); this module runs the chunks and gathers their
results (:func:`solve_batch`, :func:`solve_pairs`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, OptionsError, SolverError
from parashock.forward.chunk import END_KEYS, SUMMARY_KEYS, Chunk
from parashock.forward.compiled import resolve_engine, solve_chunk
from parashock.forward.results import BatchResult, extrapolation_note
from parashock.forward.stages import FunctionStack
from parashock.functions import InputFunctions
from parashock.options import ModelOptions
from parashock.physics.dynamics import Cases, case_label, imposed_filling_times

__all__ = ["solve_batch", "solve_pairs", "compile_kernel"]


def _as_list(functions, n):
    if isinstance(functions, InputFunctions):
        return [functions], np.zeros(n, dtype=int)
    functions = list(functions)
    if len(functions) == 1:
        return functions, np.zeros(n, dtype=int)
    if len(functions) != n:
        raise ConditionsError(
            f"expected one function pair or one per case ({n}), found {len(functions)}",
            field="functions",
        )
    # one column a distinct pair (solve_pairs gives each pair once a case)
    unique: dict[int, int] = {}
    pair_of_case = np.array([unique.setdefault(id(f), len(unique)) for f in functions])
    first = {index: f for f, index in zip(functions, pair_of_case, strict=True)}
    return [first[k] for k in range(len(unique))], pair_of_case


def _search_steps(search_steps, steps_per_interval) -> int:
    """The search's steps per interval; 0 for a one-phase iteration."""
    if isinstance(search_steps, bool) or not isinstance(search_steps, int | np.integer):
        raise OptionsError(
            f"search_steps: expected a whole number of steps, found {search_steps!r}"
        )
    if search_steps < 0:
        raise OptionsError(f"search_steps: expected 0 or more, found {search_steps}")
    return int(search_steps) if search_steps < steps_per_interval else 0


def solve_batch(
    functions,
    conditions: Sequence[Conditions],
    options: ModelOptions | None = None,
    *,
    filling_time=None,
    steps_per_interval: int = 4,
    search_steps: int = 1,
    histories: bool = True,
    errors: str = "raise",
    chunk_size: int = 2048,
    tol: float = 1e-10,
    max_iterations: int = 40,
    progress: bool = False,
    filling_time_guess=None,
    durations=None,
    start=None,
    engine: str | None = None,
) -> BatchResult:
    """Force-time histories of many cases at once (batch solver).

    Same model as :func:`parashock.forward.reference.solve` (Eqs. 2-5, 13-14,
    16-19, continuity), integrated by fixed-step RK4 with cases along one axis.

    Parameters
    ----------
    functions : InputFunctions or sequence of InputFunctions
        One pair for every case, or one pair per case (all on one grid of T).
    conditions : sequence of Conditions
        The cases.
    options : ModelOptions, optional
        Model options (shared by all cases).
    filling_time : None, "measured" or array_like, optional
        ``None``: t_f from continuity (default). ``"measured"``: each case's
        measured t_f. An array imposes t_f per case [s]. Only ``None`` in
        ``continuity`` mode.
    steps_per_interval : int, optional
        RK4 steps per interval of the function table (default 4: on the 0.01
        grid, over the paper's range of cases, F_max agrees with the reference
        solver to 5e-9, t_f to 6e-10 and the peak time to 2e-8 of t_f; 2 is ~16
        times less exact and twice as fast).
    search_steps : int, optional
        RK4 steps per table interval of the filling-time search (default 1): with
        fewer than ``steps_per_interval`` the iteration first finds the root at
        these steps, then finishes at the full steps from it in about two passes.
        Its t_f agrees with that of the one-phase iteration (``search_steps`` equal
        to ``steps_per_interval``, or 0) to ``tol``, not bit for bit.
    histories : bool, optional
        Return the histories at the solver's nodes (``False`` for summaries only).
    errors : {"raise", "report"}, optional
        ``"raise"`` (default): a failed case raises :class:`SolverError` naming the
        case and the reason. ``"report"``: failed cases get NaN summaries and are
        listed in ``BatchResult.failures``.
    chunk_size : int, optional
        Cases integrated together (memory bound).
    tol : float, optional
        Relative tolerance of the filling-time iteration.
    max_iterations : int, optional
        Most filling-time iterations.
    progress : bool, optional
        Show a progress bar over the chunks.
    filling_time_guess : array_like, optional
        A first guess of t_f per case (NaN: none), for t_f from continuity: from a
        solve of nearby cases, as in an iterative fit. From a close guess the
        iteration needs fewer passes; its result agrees with that of the default
        start to ``tol``, not bit for bit. [s]
    durations : array_like, optional
        Per case, the run's length from its start (inf: to ``options.end_time``):
        each case's run ends at T = start + duration / t_f, before or after T = 1
        (a reefed stage ends at its disreef). Segments a case does not reach do not
        count in its peak, and ``info["end_state"]`` holds, per case, the T where
        the run ends (``"T"``), the velocity [m/s], trajectory angle [rad] and
        projected area [m^2] there, and the projected area where it starts
        (``"start_projected_area"``). ``None`` (default): the plain run. [s]
    start : {0, 1}, optional
        The T at which the runs start: 0 (default) at the snatch; 1 follows the
        open canopy alone from the cases' initial state, with the imposed
        ``filling_time`` as the time scale (a windowed run, as with ``durations``;
        the peak time counts from the start). [-]
    engine : {"numba", "numpy"}, optional
        ``"numba"``: the compiled kernel (:mod:`parashock.forward.compiled`), the
        same algorithm step for step; ``"numpy"``: the numpy path, the reference
        the kernel is tested against (within 1e-7). Default: the process's
        (:func:`~parashock.forward.compiled.set_engine`, ``PARASHOCK_ENGINE``),
        else ``"numba"``.

    Returns
    -------
    BatchResult

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 2-6, 13-19.
    """
    options = options or ModelOptions()
    engine = resolve_engine(engine)
    conditions = [conditions] if isinstance(conditions, Conditions) else list(conditions)
    n = len(conditions)
    if n == 0:
        raise ConditionsError("expected at least one case, found none")
    if errors not in ("raise", "report"):
        raise OptionsError(f"errors: expected 'raise' or 'report', found {errors!r}")
    function_list, pair_of_case = _as_list(functions, n)
    stack = FunctionStack(function_list)
    imposed = imposed_filling_times(filling_time, conditions, options)
    guesses = None
    if filling_time_guess is not None:
        guesses = np.broadcast_to(np.asarray(filling_time_guess, dtype=float), (n,))
    if start is not None and start not in (0.0, 1.0):
        raise OptionsError(f"start: expected 0 or 1, found {start!r}")
    if start == 1.0 and filling_time is None:
        raise OptionsError(
            "start=1 follows the open canopy: expected an imposed filling_time"
        )
    run_start = start  # the loop below counts chunks by ``start``
    windowed = durations is not None or run_start is not None
    if windowed and durations is not None:
        durations = np.broadcast_to(np.asarray(durations, dtype=float), (n,))
    keys = SUMMARY_KEYS + END_KEYS if windowed else SUMMARY_KEYS
    summary = {k: np.full(n, np.nan) for k in keys}
    chunk_histories: list[dict] = []
    failures: dict[int, str] = {}
    evaluations = np.zeros(n, dtype=int)
    search_evaluations = np.zeros(n, dtype=int)
    steps = (steps_per_interval, _search_steps(search_steps, steps_per_interval))
    starts = range(0, n, chunk_size)
    if progress:
        from tqdm.auto import tqdm

        starts = tqdm(starts, desc="forward", unit="chunk")
    for start in starts:
        part = slice(start, min(start + chunk_size, n))
        cases = Cases.from_conditions(conditions[part], options)
        tf = None if imposed is None else imposed[part].copy()
        guess = None if guesses is None else guesses[part]
        window = (None if durations is None else durations[part], run_start)
        solving = (tf, histories, tol, max_iterations, guess, *window)
        if engine == "numba":
            values, hist, chunk_failures, evals = solve_chunk(
                stack, pair_of_case[part], cases, steps, *solving
            )
        else:
            chunk = Chunk(stack, pair_of_case[part], cases, *steps)
            values, hist, chunk_failures, evals = chunk.solve(*solving)
        evaluations[part], search_evaluations[part] = evals
        for key in keys:
            summary[key][part] = values[key]
        failures.update({start + k: why for k, why in chunk_failures.items()})
        if hist is not None:
            chunk_histories.append(hist)
    end_state = {k: summary.pop(k) for k in END_KEYS} if windowed else None
    extrapolated = _flag_results(summary, conditions, failures)
    if failures and errors == "raise":
        k = min(failures)
        raise SolverError(
            f"{len(failures)} of {n} cases failed; case {k} "
            f"({case_label(conditions[k])}): {failures[k]}"
        )
    info = {
        "solver": "batch RK4",
        "engine": engine,
        "steps_per_interval": steps_per_interval,
        "search_steps": steps[1],
        "filling_time_evaluations": evaluations,
        "filling_time_search_evaluations": search_evaluations,
    }
    if end_state is not None:
        bad = np.zeros(n, dtype=bool)
        bad[list(failures)] = True
        info["end_state"] = {
            name.removeprefix("end_"): np.where(bad, np.nan, value)
            for name, value in end_state.items()
        }
    return BatchResult(
        histories=_joined_histories(chunk_histories) if histories else None,
        failures=failures,
        extrapolated=extrapolated,
        options=options,
        info=info,
        **summary,
    )


def _flag_results(summary, conditions, failures) -> dict[int, str]:
    """Cases whose result is not a number the model stands behind.

    A result that is not finite and positive (F_max, t_f) becomes a failure with its
    reason; the others outside the model's range are marked
    (:func:`~parashock.forward.results.extrapolation_note`). Returns ``case ->
    note`` of the marked ones.
    """
    force, tf, peak = summary["max_force"], summary["filling_time"], summary["peak_time"]
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(force) & (force > 0) & np.isfinite(tf) & (tf > 0))
    for k in np.flatnonzero(bad):
        if int(k) not in failures:
            failures[int(k)] = (
                f"the result is not finite and positive (F_max = {force[k]:.4g} N, "
                f"t_f = {tf[k]:.4g} s)"
            )
    for key in summary:
        summary[key][bad] = np.nan
    notes: dict[int, str] = {}
    for k in np.flatnonzero(~bad):
        note = extrapolation_note(conditions[int(k)], peak[k], tf[k])
        if note:
            notes[int(k)] = note
    return notes


def _joined_histories(parts: list[dict]) -> dict[str, np.ndarray]:
    """The chunks' histories as one array per column, rows padded with NaN."""
    out = {}
    for key in parts[0]:
        width = max(p[key].shape[1] for p in parts)
        padded = [
            np.pad(p[key], ((0, 0), (0, width - p[key].shape[1])), constant_values=np.nan)
            for p in parts
        ]
        out[key] = np.concatenate(padded, axis=0)
    return out


def solve_pairs(pairs, conditions, options=None, **kwargs) -> BatchResult:
    """Every pair of input functions against every case, in one batch.

    Parameters
    ----------
    pairs : sequence of InputFunctions
        The pairs (a(T), phi(T)) to check.
    conditions : sequence of Conditions
        The cases each pair is solved for.
    options : ModelOptions, optional
        Modelling options (default ``ModelOptions()``).
    **kwargs
        Passed on to :func:`solve_batch` (``histories``, ``chunk_size``, ...).

    Returns
    -------
    BatchResult
        ``len(pairs) * len(conditions)`` cases in pair-major order (case
        ``p * len(conditions) + c`` is pair ``p`` on case ``c``), failures
        reported per case (``errors="report"``).
    """
    conditions = list(conditions)
    functions = [f for f in pairs for _ in conditions]
    return solve_batch(
        functions, conditions * len(pairs), options, errors="report", **kwargs
    )


def compile_kernel() -> None:
    """Compile the kernel now (or load it from numba's cache): one small solve.

    The kernel's first use compiles it (about a minute on one core) and caches it on
    disk (numba's cache, beside the package's modules); this does that ahead, as
    the test suite does once before its workers start and the benchmarks before
    their clocks.
    """
    from parashock.conditions import Conditions
    from parashock.functions import InputFunctions

    T = np.linspace(0.0, 1.0, 11)
    pair = InputFunctions(T, 0.05 + 0.95 * T**2, 1.0 - 0.8 * T)
    case = Conditions(
        nominal_diameter=8.5, suspended_mass=200.0, snatch_velocity=70.0, air_density=1.2
    )
    solve_batch(pair, [case], engine="numba", histories=True, errors="report")
