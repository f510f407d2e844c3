"""The compiled kernel's driver: the cases of a chunk in blocks, the blocks on threads.

Under a fixed T_0 in a plain run the cases share their nodes (whatever their
pairs), and a block of up to :data:`~parashock.forward.kernel_lanes.LANES`
consecutive cases is solved in lanes (:mod:`parashock.forward.kernel_lanes`): its
filling-time iteration advances every unfinished case of the block a pass at a
time, each case by the scalar kernel's safeguarded secant, and its final pass
integrates the block together before each case's peak and history are taken on
their own (:func:`~parashock.forward.kernel_run.finish_segment`). A chunk with a
``transit`` T_0 or a windowed run is solved case by case by the scalar kernel.
Either way each case's arithmetic is its own, so its result does not depend on the
block, the chunk or the threads. The blocks are dealt to one slot a thread, each
with its workspace (:func:`new_workspace`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from parashock.forward.fillingtime import SEARCH_TOLERANCE
from parashock.forward.kernel import (
    filling_time,
    knot_nodes,
    newton_point,
    open_nodes,
    secant_step,
    second_point,
)
from parashock.forward.kernel_lanes import (
    LANES,
    known_lane_terms,
    lane_integrate,
    lane_node_dynamics,
    lane_tables,
)
from parashock.forward.kernel_run import (
    final_run,
    finish_segment,
    new_accumulator,
    write_summary,
)
from parashock.forward.kernel_terms import INFLATION, INITIAL, OPEN, inlet_area

__all__ = ["solve_cases"]

_STALL = 1e3  # as parashock.forward.fillingtime's
_KINDS = np.arange(3)
"""The phases as run-time integers: a phase passed as a literal would compile the
function once a phase (numba specialises on literal arguments)."""
_KNACKE = 8.0  # parashock.physics.filling.KNACKE_FILLING_DISTANCE
_VS, _D0, _TH0, _DPMAX, _FILL0, _GAIN, _PAIR = 3, 4, 7, 12, 15, 16, 17


@njit(cache=True, error_model="numpy")
def shares_nodes(cases, opt, windowed):
    """Whether a block's cases share their nodes: a fixed T_0 and a plain run.

    (Their pairs may differ: each lane has its own tables, a pair evaluated once.)
    """
    return not (windowed or opt[5] > 0.5)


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
        lane_integrate(_KINDS[INITIAL], n0, c0, m0, t0_, cases, opt, x, y, stalled, empty)
    if hi1 > lo1:
        lane_integrate(_KINDS[INFLATION], n1, c1, m1, t1_, cases, opt, x, y, stalled, empty)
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
def _block_filling_times(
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
def _residual_segments(cases, opt, tab, steps, n0, n1, tabs0, tabs1, m0, m1):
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
        known_lane_terms(_KINDS[INITIAL], n0, c0, tabs0, cases, opt, m0)
        known_lane_terms(_KINDS[INFLATION], n1, c1, tabs1, cases, opt, m1)
    return (n0, c0, m0, tabs0, n1, c1, m1, tabs1, 0.0, t0, t0, 1.0)


@njit(cache=True, error_model="numpy")
def _solve_block(
    cases,
    opt,
    tab,
    steps,
    search,
    h,
    tol,
    max_iterations,
    imposed,
    guess,
    kmax,
    summary,
    hist,
    codes,
    values,
    evaluations,
    search_evaluations,
    space,
):
    """One block of cases that share their nodes, in lanes.

    ``space`` is the workspace of :func:`new_workspace` (one a thread, reused by its
    blocks: a block allocates no large array of its own).
    """
    lanes = cases.shape[0]
    grid, area, rate, inflow = tab
    t0 = opt[6]
    continuity = opt[0] > 0.5
    ns, ts, ms, store, work, open_tabs, open_terms = space
    segs = _residual_segments(
        cases, opt, tab, steps, ns[0], ns[1], ts[0], ts[1], ms[0], ms[1]
    )
    n0, c0, m0, tabs0, n1, c1, m1, tabs1 = segs[:8]
    n2 = ns[2]
    if opt[8] > 1.0:
        c2 = open_nodes(1.0, opt[8], h, False, 0, n2)
    else:
        c2 = knot_nodes(1.0, opt[8], grid, steps, n2)
    tabs2 = open_tabs
    m2 = open_terms
    known_lane_terms(_KINDS[OPEN], n2, c2, tabs2, cases, opt, m2)
    tf = imposed.copy()
    solving = False
    for lane in range(lanes):
        if tf[lane] != tf[lane]:
            solving = True
    if solving:
        search_segs = segs
        if 0 < search < steps:
            search_segs = _residual_segments(
                cases, opt, tab, search, ns[3], ns[4], ts[2], ts[3], ms[2], ms[3]
            )
        _block_filling_times(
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
            ns[5],
            ts[4],
        )
    # the final pass: every lane together (a failed lane's result is not used)
    run = np.empty(lanes)
    for lane in range(lanes):
        run[lane] = tf[lane] if codes[lane] == 0 else 1.0
    y = np.empty((3, lanes))
    stalled = np.full(lanes, math.inf)
    for lane in range(lanes):
        y[0, lane] = cases[lane, _VS]
        y[1, lane] = cases[lane, _TH0]
        y[2, lane] = cases[lane, _FILL0]
    segments = (
        (INITIAL, n0, c0, m0, tabs0),
        (INFLATION, n1, c1, m1, tabs1),
        (OPEN, n2, c2, m2, tabs2),
    )
    states = np.empty((3, kmax))
    own = np.empty((8, kmax))
    accs = np.empty((lanes, 8))
    rows = np.zeros(lanes, dtype=np.int64)
    with_history = hist.shape[2] > 0
    for lane in range(lanes):
        accs[lane] = new_accumulator(0.0)
    v_fill = y[0].copy()
    for kind, nodes, count, terms, tabs in segments:
        if kind == OPEN and continuity:
            for lane in range(lanes):
                y[2, lane] = cases[lane, _DPMAX]
        theta0 = y[1].copy()
        lane_integrate(kind, nodes, count, terms, tabs, cases, opt, run, y, stalled, store)
        lane_node_dynamics(
            kind, nodes, count, store, terms, tabs, cases, opt, run, theta0, work
        )
        if kind == INFLATION:
            v_fill = y[0].copy()
        for lane in range(lanes):
            if codes[lane] != 0:
                continue
            acc = accs[lane]
            free = cases[lane, 8] > 0.5
            # the states (v, theta, fill) where they are used: at every node for the
            # history, else around the largest node (the peak's refinement)
            lo, hi = 0, count
            if not with_history:
                k = 0
                for j in range(1, count):
                    if work[3, j, lane] > work[3, k, lane]:
                        k = j
                lo, hi = max(k - 1, 0), min(k + 2, count)
                for j in range(count):
                    states[1, j] = 0.0
            for j in range(count):
                states[0, j] = store[0, j, lane]
                states[2, j] = store[3, j, lane]
                for q in range(8):
                    own[q, j] = work[q, j, lane]
            for j in range(lo, hi):
                u = store[1, j, lane]
                w = store[2, j, lane]
                states[1, j] = math.atan2(u, w) if free else theta0[lane]
            for j in range(count):
                if not (
                    math.isfinite(store[1, j, lane]) and math.isfinite(store[2, j, lane])
                ):
                    states[1, j] = math.nan  # theta of a non-finite velocity
            rows[lane] = finish_segment(
                kind,
                nodes,
                count,
                states,
                own,
                run[lane],
                cases[lane],
                opt,
                tab,
                acc,
                hist[lane],
                rows[lane],
            )
    for lane in range(lanes):
        if codes[lane] != 0:
            continue
        code, value = write_summary(
            accs[lane],
            y[:, lane].copy(),
            v_fill[lane],
            t0,
            tf[lane],
            False,
            0.0,
            stalled[lane],
            opt,
            summary[lane],
        )
        codes[lane] = code
        values[lane] = value


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def solve_cases(
    cases,
    opt,
    grid,
    area,
    rate,
    inflow,
    steps,
    search,
    h,
    tol,
    max_iterations,
    imposed,
    guess,
    windowed,
    first,
    duration,
    kmax,
    max_steps,
    summary,
    hist,
    codes,
    values,
    evaluations,
    search_evaluations,
    threads,
):
    """Solve every case of a chunk: its filling time (or the imposed one), its run.

    Parameters are the packed tables of :mod:`parashock.forward.compiled`; the
    results are written into ``summary`` (n, 10), ``hist`` (n, 8, W) (W = 0: none),
    ``codes``, ``values``, ``evaluations`` and ``search_evaluations`` (n,).
    ``threads``: the threads the blocks are dealt to (numba's, from outside: the
    call that reads them is not cacheable).
    """
    tab = (grid, area, rate, inflow)
    n = cases.shape[0]
    blocks = (n + LANES - 1) // LANES
    # the blocks are dealt to as many slots as threads, each with its workspace
    slots = max(min(threads, blocks), 0)
    in_lanes = shares_nodes(cases, opt, windowed)
    knots = (grid.shape[0] + 1) * steps + 1  # most nodes of a segment up to T = 1
    spaces = new_workspace(slots, knots if in_lanes else 0, kmax if in_lanes else 0)
    for slot in prange(slots):
        space = (
            spaces[0][slot],
            spaces[1][slot],
            spaces[2][slot],
            spaces[3][slot],
            spaces[4][slot],
            spaces[5][slot],
            spaces[6][slot],
        )
        for b in range(slot, blocks, slots):
            lo = b * LANES
            hi = min(lo + LANES, n)
            if in_lanes:
                _solve_block(
                    cases[lo:hi],
                    opt,
                    tab,
                    steps,
                    search,
                    h,
                    tol,
                    max_iterations,
                    imposed[lo:hi],
                    guess[lo:hi],
                    kmax,
                    summary[lo:hi],
                    hist[lo:hi],
                    codes[lo:hi],
                    values[lo:hi],
                    evaluations[lo:hi],
                    search_evaluations[lo:hi],
                    space,
                )
            else:
                _solve_scalar(
                    cases, opt, tab, steps, search, h, tol, max_iterations, imposed,
                    guess, windowed, first, duration, kmax, max_steps, summary, hist,
                    codes, values, evaluations, search_evaluations, lo, hi,
                )  # fmt: skip


@njit(cache=True, error_model="numpy")
def new_workspace(slots, knots, kmax):
    """Scratch for the blocks of ``slots`` threads.

    Per slot: nodes (6, K) of the filling segments at the run's steps, the open
    canopy's, the search's and the first guesses'; lane tables (5, 3, 2N, LANES) of
    the filling segments, the search's and the first guesses', and known terms
    (4, 4, 2N, LANES) of the first four, N = ``knots`` (a segment up to T = 1);
    node states (4, K, LANES) and dynamics (8, K, LANES) and the open canopy's
    tables and terms, K = ``kmax`` (a long ``end_time`` takes many). Reused by
    every block of its slot, so that blocks allocate no large array: one allocated
    and freed a block returns its pages to the system each time, and touching them
    again (page faults, zeroing) cost a third of a prescribed-area solve.
    """
    return (
        np.empty((slots, 6, kmax)),
        np.empty((slots, 5, 3, 2 * knots, LANES)),
        np.empty((slots, 4, 4, 2 * knots, LANES)),
        np.empty((slots, 4, kmax, LANES)),
        np.empty((slots, 8, kmax, LANES)),
        np.empty((slots, 3, 2 * kmax, LANES)),
        np.empty((slots, 4, 2 * kmax, LANES)),
    )


@njit(cache=True, error_model="numpy")
def _solve_scalar(
    cases, opt, tab, steps, search, h, tol, max_iterations, imposed, guess, windowed,
    first, duration, kmax, max_steps, summary, hist, codes, values, evaluations,
    search_evaluations, lo, hi,
):  # fmt: skip
    """The cases lo to hi of a chunk, one at a time (the scalar kernel)."""
    for i in range(lo, hi):
        case = cases[i]
        nodes = np.empty(kmax)
        scratch = np.empty((3, 0))
        tf = imposed[i]
        if tf != tf:
            tf, code, value, count, searches = filling_time(
                case, opt, tab, steps, search, tol, max_iterations, guess[i],
                nodes, scratch,
            )  # fmt: skip
            evaluations[i] = count
            search_evaluations[i] = searches
            if code != 0:
                codes[i] = code
                values[i] = value
                continue
        stop = opt[8]
        if windowed and math.isfinite(duration[i]):
            stop = first + duration[i] / tf
        code, value = final_run(
            tf,
            case,
            opt,
            tab,
            steps,
            h,
            windowed,
            first,
            stop,
            summary[i],
            hist[i],
            kmax,
            max_steps,
        )
        codes[i] = code
        values[i] = value
