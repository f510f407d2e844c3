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
with its workspace (:func:`new_workspace`). The lanes' filling-time iteration is
:mod:`parashock.forward.kernel_filling`'s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from parashock.forward.kernel import filling_time, knot_nodes, open_nodes
from parashock.forward.kernel_filling import (
    KINDS,
    block_filling_times,
    residual_segments,
)
from parashock.forward.kernel_lanes import (
    LANES,
    known_lane_terms,
    lane_integrate,
    lane_node_dynamics,
)
from parashock.forward.kernel_run import (
    final_run,
    finish_segment,
    new_accumulator,
    write_summary,
)
from parashock.forward.kernel_terms import INFLATION, INITIAL, OPEN

__all__ = ["solve_cases"]

_VS, _TH0, _DPMAX, _FILL0 = 3, 7, 12, 15


@njit(cache=True, error_model="numpy")
def shares_nodes(cases, opt, windowed):
    """Whether a block's cases share their nodes: a fixed T_0 and a plain run.

    (Their pairs may differ: each lane has its own tables, a pair evaluated once.)
    """
    return not (windowed or opt[5] > 0.5)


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
    ns, ts, ms, store, work, open_tabs, open_terms, kept0, kept1, ends = space
    kept = (kept0, kept1, ends)
    segs = residual_segments(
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
    known_lane_terms(KINDS[OPEN], n2, c2, tabs2, cases, opt, m2)
    tf = imposed.copy()
    reuse = np.empty(lanes, dtype=np.bool_)  # block_filling_times's, when solving
    solving = False
    for lane in range(lanes):
        if tf[lane] != tf[lane]:
            solving = True
    if solving:
        search_segs = segs
        if 0 < search < steps:
            search_segs = residual_segments(
                cases, opt, tab, search, ns[3], ns[4], ts[2], ts[3], ms[2], ms[3]
            )
        block_filling_times(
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
            kept,
            reuse,
        )
    # the final pass: every lane together (a failed lane's result is not used);
    # its filling segments are the last fine passes' where every lane converged
    # (t_f is the point of its last pass: the same integration, kept)
    reused = solving
    for lane in range(lanes):
        if codes[lane] == 0 and not reuse[lane]:
            reused = False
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
        seg = store
        if reused and ((kind == INITIAL and t0 > 0.0) or (kind == INFLATION and t0 < 1.0)):
            seg = kept0 if kind == INITIAL else kept1
            for lane in range(lanes):
                for q in range(3):
                    y[q, lane] = ends[kind, q, lane]
        else:
            lane_integrate(
                kind, nodes, count, terms, tabs, cases, opt, run, y, stalled, seg
            )
        lane_node_dynamics(
            kind, nodes, count, seg, terms, tabs, cases, opt, run, theta0, work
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
            used = 8 if with_history else 5  # a, m_i and m_a only for the history
            for j in range(count):
                states[0, j] = seg[0, j, lane]
                states[2, j] = seg[3, j, lane]
                for q in range(used):
                    own[q, j] = work[q, j, lane]
            for j in range(lo, hi):
                u = seg[1, j, lane]
                w = seg[2, j, lane]
                states[1, j] = math.atan2(u, w) if free else theta0[lane]
            for j in range(count):
                if not (math.isfinite(seg[1, j, lane]) and math.isfinite(seg[2, j, lane])):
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
            spaces[7][slot],
            spaces[8][slot],
            spaces[9][slot],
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
    tables and terms, K = ``kmax`` (a long ``end_time`` takes many); the fine
    passes' node states (2 x (4, N, LANES)) and segment ends (2, 3, LANES), which
    the final pass takes over (:func:`~parashock.forward.kernel_filling._pass`). Reused by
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
        np.empty((slots, 4, knots, LANES)),
        np.empty((slots, 4, knots, LANES)),
        np.empty((slots, 2, 3, LANES)),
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
