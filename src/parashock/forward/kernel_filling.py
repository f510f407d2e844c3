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
def _gathered(table, stages, idx):
    """The lanes ``idx`` of a lane table (q, S, lanes), its first ``stages`` stages."""
    out = np.empty((table.shape[0], stages, idx.size))
    for q in range(table.shape[0]):
        for s in range(stages):
            for k in range(idx.size):
                out[q, s, k] = table[q, s, idx[k]]
    return out


@njit(cache=True, error_model="numpy")
def _pass(x, cases, opt, segs, stalled, y, r, hopeless, kept):
    """The continuity condition of every lane at t_f = x (one lane pass).

    ``segs`` is ``(nodes_0, count_0, terms_0, tabs_0, nodes_1, ...)`` of the initial
    and the inflation segment; ``r`` and ``hopeless`` are written per lane. ``kept``
    is ``(states_0, states_1, ends)``: the node states (4, K, lanes) of each segment
    and the states (v, theta, fill) at their ends (2, 3, lanes), written when
    ``ends`` has lanes (the fine passes, whose last is the run's).
    """
    lanes = cases.shape[0]
    n0, c0, m0, t0_, n1, c1, m1, t1_, lo0, hi0, lo1, hi1 = segs
    s0, s1, ends = kept
    saving = ends.shape[2] > 0
    for lane in range(lanes):
        y[0, lane] = cases[lane, _VS]
        y[1, lane] = cases[lane, _TH0]
        y[2, lane] = cases[lane, _FILL0]
        stalled[lane] = math.inf
    if hi0 > lo0:
        lane_integrate(KINDS[INITIAL], n0, c0, m0, t0_, cases, opt, x, y, stalled, s0)
    if saving:
        for lane in range(lanes):
            for q in range(3):
                ends[0, q, lane] = y[q, lane]
    if hi1 > lo1:
        lane_integrate(KINDS[INFLATION], n1, c1, m1, t1_, cases, opt, x, y, stalled, s1)
    if saving:
        for lane in range(lanes):
            for q in range(3):
                ends[1, q, lane] = y[q, lane]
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
def _residuals(x, active, cases, opt, segs, stalled, y, r, hopeless, kept):
    """The continuity condition of the active lanes at t_f = x (a lane pass).

    Once some lanes have finished, the active ones are gathered into a block of
    their own and integrated alone: a block's iteration takes as many passes as its
    slowest lane, and integrating the finished lanes along (three in ten of a
    search's lane passes over the paper's range) would be work thrown away. A
    lane's arithmetic is its own wherever it sits in the block, so the gathering
    changes no result. ``r`` and ``hopeless`` are written for the active lanes, and
    ``kept`` (:func:`_pass`) for them when it is kept.
    """
    lanes = cases.shape[0]
    idx = np.nonzero(active)[0]
    n = idx.size
    if n == lanes:
        _pass(x, cases, opt, segs, stalled, y, r, hopeless, kept)
        return
    if n == 0:
        return
    n0, c0, m0, t0_, n1, c1, m1, t1_, lo0, hi0, lo1, hi1 = segs
    known = opt[0] < 0.5
    s0 = min(2 * c0, t0_.shape[1])
    s1 = min(2 * c1, t1_.shape[1])
    sub = (
        n0,
        c0,
        _gathered(m0, s0 if known else 0, idx),
        _gathered(t0_, s0, idx),
        n1,
        c1,
        _gathered(m1, s1 if known else 0, idx),
        _gathered(t1_, s1, idx),
        lo0,
        hi0,
        lo1,
        hi1,
    )
    rs = np.empty(n)
    hs = np.empty(n, dtype=np.bool_)
    k0, k1, ends = kept
    saving = ends.shape[2] > 0
    own = (
        np.empty((4, c0 if saving else 0, n)),
        np.empty((4, c1 if saving else 0, n)),
        np.empty((2, 3, n if saving else 0)),
    )
    _pass(x[idx], cases[idx], opt, sub, np.empty(n), np.empty((3, n)), rs, hs, own)
    for k in range(n):
        lane = idx[k]
        r[lane] = rs[k]
        hopeless[lane] = hs[k]
        if saving:
            for q in range(4):
                for j in range(c0):
                    k0[q, j, lane] = own[0][q, j, k]
                for j in range(c1):
                    k1[q, j, lane] = own[1][q, j, k]
            for q in range(3):
                ends[0, q, lane] = own[2][0, q, k]
                ends[1, q, lane] = own[2][1, q, k]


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
def _first_residuals(x0, cases, opt, segs, kept):
    """Every lane's residual at x0 and whether its load stops before filling."""
    lanes = cases.shape[0]
    r0 = np.empty(lanes)
    hopeless = np.zeros(lanes, dtype=np.bool_)
    active = np.ones(lanes, dtype=np.bool_)
    stalled = np.empty(lanes)
    y = np.empty((3, lanes))
    _residuals(x0, active, cases, opt, segs, stalled, y, r0, hopeless, kept)
    return r0, hopeless


@njit(cache=True, error_model="numpy")
def _lane_secant(
    x0, r0, hopeless, x1, cases, opt, segs, tol, max_iterations, tf, codes, values,
    evaluations, slope, kept, reuse,
):  # fmt: skip
    """Every lane's safeguarded secant iteration from (x0, r0), a pass at a time.

    ``hopeless``: the lanes whose load stops before filling at x0; ``x1`` the second
    points (NaN: the model's). Writes each lane's t_f (or its failure code and
    value), its evaluations and its last secant slope; ``reuse`` marks the lanes
    that converged, whose ``kept`` states (:func:`_pass`) are then those at t_f.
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
        _residuals(xb, active, cases, opt, segs, stalled, y, rb, hopeless, kept)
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
                reuse[lane] = True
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
    kept,
    reuse,
):
    """t_f of every lane by the scalar kernel's iteration, the lanes a pass at a time.

    With ``0 < search < steps`` a search at ``search`` steps an interval
    (``search_segs``) comes first, as :func:`~parashock.forward.kernel.filling_time`'s.
    ``nodes`` (K,) and ``tabs`` (3, 2K, lanes) are scratch for the first guesses.
    The fine passes write ``kept`` (:func:`_pass`); ``reuse`` marks the lanes whose
    kept states are those at their t_f.
    """
    lanes = cases.shape[0]
    unkept = (np.empty((4, 0, lanes)), np.empty((4, 0, lanes)), np.empty((2, 3, 0)))
    for lane in range(lanes):
        reuse[lane] = False
    searched = np.full(lanes, math.nan)
    slope = np.full(lanes, math.nan)
    x0 = np.empty(lanes)
    if 0 < search < steps:
        _lane_starts(cases, opt, tab, search, guess, nodes, tabs, x0)
        found = np.full(lanes, math.nan)
        found_codes = np.zeros(lanes, dtype=np.int64)
        found_values = np.full(lanes, math.nan)
        r0, hopeless = _first_residuals(x0, cases, opt, search_segs, unkept)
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
            unkept,
            np.zeros(lanes, dtype=np.bool_),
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
    r0, hopeless = _first_residuals(x0, cases, opt, segs, kept)
    x1 = np.full(lanes, math.nan)
    for lane in range(lanes):
        if ok[lane] and not hopeless[lane]:
            x1[lane] = newton_point(x0[lane], r0[lane], slope[lane])
    _lane_secant(
        x0, r0, hopeless, x1, cases, opt, segs, tol, max_iterations, tf, codes,
        values, evaluations, np.empty(lanes), kept, reuse,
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
