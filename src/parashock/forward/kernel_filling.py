"""The compiled kernel's lanes' filling-time iteration: a block's passes together.

The residual passes of a block's lanes (:func:`residual_segments` lays out their
nodes, tables and known terms), their first guesses, and the safeguarded secant of
every lane a pass at a time, searched at coarse steps first
(:func:`block_filling_times`), as the scalar kernel's
:func:`~parashock.forward.kernel.filling_time` does for one case. The driver is
:mod:`parashock.forward.kernel_block`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from parashock.forward.fillingtime import SEARCH_TOLERANCE
from parashock.forward.kernel import knot_nodes, newton_point, secant_step, second_point
from parashock.forward.kernel_lanes import known_lane_terms, lane_integrate, lane_tables
from parashock.forward.kernel_terms import INFLATION, INITIAL, inlet_area

__all__ = ["KINDS", "block_filling_times", "residual_segments"]

_STALL = 1e3  # as parashock.forward.fillingtime's
KINDS = np.arange(3)
"""The phases as run-time integers: a phase passed as a literal would compile the
function once a phase (numba specialises on literal arguments)."""
_KNACKE = 8.0  # parashock.physics.filling.KNACKE_FILLING_DISTANCE
_VS, _D0, _TH0, _DPMAX, _FILL0, _GAIN = 3, 4, 7, 12, 15, 16


@njit(cache=True, error_model="numpy")
def _residuals(x, active, cases, opt, segs, stalled, y, r, hopeless):
    """The continuity condition of every active lane at t_f = x (a lane pass).

    ``segs`` is ``(nodes_0, count_0, terms_0, tabs_0, nodes_1, ...)`` of the initial
    and the inflation segment; ``r`` and ``hopeless`` are written per lane.
    """
    lanes = cases.shape[0]
    n0, c0, m0, t0_, n1, c1, m1, t1_, lo0, hi0, lo1, hi1 = segs
    empty = np.empty((4, 0, lanes))
    for lane in range(lanes):
        y[0, lane] = cases[lane, _VS]
        y[1, lane] = cases[lane, _TH0]
        y[2, lane] = cases[lane, _FILL0]
        stalled[lane] = math.inf
    if hi0 > lo0:
        lane_integrate(KINDS[INITIAL], n0, c0, m0, t0_, cases, opt, x, y, stalled, empty)
    if hi1 > lo1:
        lane_integrate(KINDS[INFLATION], n1, c1, m1, t1_, cases, opt, x, y, stalled, empty)
    for lane in range(lanes):
        if opt[0] > 0.5:
            value = y[2, lane] / cases[lane, _DPMAX] - 1.0
            full = value >= 0
        else:
            value = x[lane] * y[2, lane] / cases[lane, _GAIN] - 1.0
            full = True
        if math.isfinite(stalled[lane]):
            r[lane] = _STALL
            hopeless[lane] = not full
        else:
            r[lane] = value
            hopeless[lane] = False


@njit(cache=True, error_model="numpy")
def _first_guesses(cases, opt, tab, steps, nodes, tabs, out):
    """Each lane's first t_f: dV / (v_s int S_in phi dT), or 8 D0 / v_s. [s]"""
    lanes = cases.shape[0]
    if opt[0] > 0.5:
        for lane in range(lanes):
            out[lane] = _KNACKE * cases[lane, _D0] / cases[lane, _VS]
        return
    grid, area, rate, inflow = tab
    count = knot_nodes(0.0, 1.0, grid, steps, nodes)
    lane_tables(nodes, count, cases, grid, area, rate, inflow, tabs)
    total = np.zeros(lanes)
    prev = np.zeros(lanes)
    for j in range(count):
        width = nodes[j] - nodes[j - 1] if j > 0 else 0.0
        for lane in range(lanes):
            case = cases[lane]
            a = tabs[0, 2 * j, lane]
            value = (
                inlet_area(case[_DPMAX] * math.sqrt(a), case, opt) * tabs[2, 2 * j, lane]
            )
            total[lane] += width * (value + prev[lane]) / 2.0
            prev[lane] = value
    for lane in range(lanes):
        out[lane] = cases[lane, _GAIN] / (cases[lane, _VS] * total[lane])


@njit(cache=True, error_model="numpy")
def _lane_starts(cases, opt, tab, steps, guess, nodes, tabs, out):
    """Each lane's first t_f: its guess where it has one, else the first guess. [s]"""
    _first_guesses(cases, opt, tab, steps, nodes, tabs, out)
    for lane in range(cases.shape[0]):
        if math.isfinite(guess[lane]) and guess[lane] > 0:
            out[lane] = guess[lane]


@njit(cache=True, error_model="numpy")
def _first_residuals(x0, cases, opt, segs):
    """Every lane's residual at x0 and whether its load stops before filling."""
    lanes = cases.shape[0]
    r0 = np.empty(lanes)
    hopeless = np.zeros(lanes, dtype=np.bool_)
    active = np.ones(lanes, dtype=np.bool_)
    _residuals(
        x0, active, cases, opt, segs, np.empty(lanes), np.empty((3, lanes)), r0, hopeless
    )
    return r0, hopeless


@njit(cache=True, error_model="numpy")
def _lane_secant(
    x0, r0, hopeless, x1, cases, opt, segs, tol, max_iterations, tf, codes, values,
    evaluations, slope,
):  # fmt: skip
    """Every lane's safeguarded secant iteration from (x0, r0), a pass at a time.

    ``hopeless``: the lanes whose load stops before filling at x0; ``x1`` the second
    points (NaN: the model's). Writes each lane's t_f (or its failure code and
    value), its evaluations and its last secant slope.
    """
    lanes = cases.shape[0]
    y = np.empty((3, lanes))
    stalled = np.empty(lanes)
    active = np.ones(lanes, dtype=np.bool_)
    xa = x0.copy()
    ra = r0.copy()
    xb = np.empty(lanes)
    lo = np.empty(lanes)
    hi = np.empty(lanes)
    for lane in range(lanes):
        evaluations[lane] = 1
        if hopeless[lane]:
            active[lane] = False
            tf[lane], codes[lane], values[lane] = math.nan, 1, x0[lane]
            continue
        model, lo[lane], hi[lane] = second_point(x0[lane], r0[lane], cases[lane], opt)
        xb[lane] = x1[lane] if x1[lane] == x1[lane] else model
    rb = np.empty(lanes)
    for _ in range(max_iterations):
        if not active.any():
            break
        _residuals(xb, active, cases, opt, segs, stalled, y, rb, hopeless)
        for lane in range(lanes):
            if not active[lane]:
                continue
            evaluations[lane] += 1
            b, r = xb[lane], rb[lane]
            if hopeless[lane]:
                active[lane] = False
                tf[lane], codes[lane], values[lane] = math.nan, 1, b
                continue
            converged, t, xn, lo[lane], hi[lane] = secant_step(
                xa[lane], ra[lane], b, r, lo[lane], hi[lane], tol
            )
            if converged:
                active[lane] = False
                tf[lane] = t
                slope[lane] = (r - ra[lane]) / (b - xa[lane])
            else:
                xa[lane], ra[lane], xb[lane] = b, r, xn
    for lane in range(lanes):
        if active[lane]:
            tf[lane], codes[lane], values[lane] = math.nan, 2, xb[lane]


@njit(cache=True, error_model="numpy")
def block_filling_times(
    cases,
    opt,
    segs,
    search_segs,
    tab,
    steps,
    search,
    tol,
    max_iterations,
    guess,
    tf,
    codes,
    values,
    evaluations,
    search_evaluations,
    nodes,
    tabs,
):
    """t_f of every lane by the scalar kernel's iteration, the lanes a pass at a time.

    With ``0 < search < steps`` a search at ``search`` steps an interval
    (``search_segs``) comes first, as :func:`~parashock.forward.kernel.filling_time`'s.
    ``nodes`` (K,) and ``tabs`` (3, 2K, lanes) are scratch for the first guesses.
    """
    lanes = cases.shape[0]
    searched = np.full(lanes, math.nan)
    slope = np.full(lanes, math.nan)
    x0 = np.empty(lanes)
    if 0 < search < steps:
        _lane_starts(cases, opt, tab, search, guess, nodes, tabs, x0)
        found = np.full(lanes, math.nan)
        found_codes = np.zeros(lanes, dtype=np.int64)
        found_values = np.full(lanes, math.nan)
        r0, hopeless = _first_residuals(x0, cases, opt, search_segs)
        _lane_secant(
            x0,
            r0,
            hopeless,
            np.full(lanes, math.nan),
            cases,
            opt,
            search_segs,
            max(tol, SEARCH_TOLERANCE),
            max_iterations,
            found,
            found_codes,
            found_values,
            search_evaluations,
            slope,
        )
        for lane in range(lanes):
            if found_codes[lane] == 0:
                searched[lane] = found[lane]
    ok = np.zeros(lanes, dtype=np.bool_)
    for lane in range(lanes):
        s = slope[lane]
        ok[lane] = math.isfinite(searched[lane]) and math.isfinite(s) and s != 0
    if not ok.all():
        _lane_starts(cases, opt, tab, steps, guess, nodes, tabs, x0)
    for lane in range(lanes):
        if ok[lane]:
            x0[lane] = searched[lane]
    # the fine iteration's second points: a Newton step on the search's slope
    r0, hopeless = _first_residuals(x0, cases, opt, segs)
    x1 = np.full(lanes, math.nan)
    for lane in range(lanes):
        if ok[lane] and not hopeless[lane]:
            x1[lane] = newton_point(x0[lane], r0[lane], slope[lane])
    _lane_secant(
        x0, r0, hopeless, x1, cases, opt, segs, tol, max_iterations, tf, codes,
        values, evaluations, np.empty(lanes),
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def residual_segments(cases, opt, tab, steps, n0, n1, tabs0, tabs1, m0, m1):
    """The nodes, tables and known terms of a block's two filling segments.

    Written into the workspace's ``n0``, ``n1`` (K,), ``tabs0``, ``tabs1`` (3, 2K,
    LANES) and ``m0``, ``m1`` (4, 2K, LANES; known canopies only). Returns the
    ``segs`` of :func:`_residuals`: ``(nodes_0, count_0, terms_0, tabs_0, nodes_1,
    ..., 0, T_0, T_0, 1)``.
    """
    grid, area, rate, inflow = tab
    t0 = opt[6]
    c0 = knot_nodes(0.0, t0, grid, steps, n0)
    c1 = knot_nodes(t0, 1.0, grid, steps, n1)
    lane_tables(n0, c0, cases, grid, area, rate, inflow, tabs0)
    lane_tables(n1, c1, cases, grid, area, rate, inflow, tabs1)
    if opt[0] < 0.5:
        known_lane_terms(KINDS[INITIAL], n0, c0, tabs0, cases, opt, m0)
        known_lane_terms(KINDS[INFLATION], n1, c1, tabs1, cases, opt, m1)
    return (n0, c0, m0, tabs0, n1, c1, m1, tabs1, 0.0, t0, t0, 1.0)
