"""The compiled kernel's final pass and its driver over the cases of a chunk.

The final pass integrates each case's segments at its filling time (clipped to its
window in a windowed run), evaluates the model at every node, finds the force peak of
each segment (the largest node, refined by a golden-section search on the cubic
Hermite interpolant of the states when it is interior) exactly as
:func:`parashock.forward.peaks.segment_peaks` does, and writes the summary and,
when asked, the node histories. :func:`finish_segment` serves the scalar pass
(:func:`final_run`) and the lanes' (:mod:`parashock.forward.kernel_block`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from parashock.forward.kernel import (
    initial_phase_end,
    integrate,
    knot_nodes,
    open_nodes,
)
from parashock.forward.kernel_terms import INFLATION, INITIAL, OPEN, dynamics
from parashock.forward.peaks import BATCH_PEAK_ITERATIONS

__all__ = [
    "final_run",
    "finish_segment",
    "node_dynamics",
    "new_accumulator",
    "write_summary",
]

_NO_FORCE = np.finfo(np.float64).min
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0
_MAX_T0 = 0.95  # parashock.physics.filling.MAX_INITIAL_PHASE_END

_VS, _TH0, _DPMAX, _FILL0 = 3, 7, 12, 15


@njit(cache=True, error_model="numpy")
def _hermite_force(kind, T, k, nodes, states, slopes, tf, case, opt, tab):
    """Force at T inside node interval k, on the cubic Hermite state interpolant."""
    t_lo = nodes[k]
    h = nodes[k + 1] - t_lo
    s = (T - t_lo) / h
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s * s * (3 - 2 * s)
    h11 = s * s * (s - 1)
    y0 = h00 * states[0, k] + h10 * h * slopes[0, k]
    y0 += h01 * states[0, k + 1] + h11 * h * slopes[0, k + 1]
    y1 = h00 * states[1, k] + h10 * h * slopes[1, k]
    y1 += h01 * states[1, k + 1] + h11 * h * slopes[1, k + 1]
    y2 = h00 * states[2, k] + h10 * h * slopes[2, k]
    y2 += h01 * states[2, k + 1] + h11 * h * slopes[2, k + 1]
    grid, area, rate, inflow = tab
    return dynamics(kind, T, y0, y1, y2, tf, case, opt, grid, area, rate, inflow)[3]


@njit(cache=True, error_model="numpy", inline="always")
def _parabola_vertex(a, c, d, b, fa, fc, fd, fb):
    """:func:`parashock.forward.peaks.parabola_step`'s vertex, for one case."""
    left = fc > fd
    x1, x2, x3 = (a, c, d) if left else (c, d, b)
    f1, f2, f3 = (fa, fc, fd) if left else (fc, fd, fb)
    p = (x2 - x1) ** 2 * (f2 - f3) - (x2 - x3) ** 2 * (f2 - f1)
    q = (x2 - x1) * (f2 - f3) - (x2 - x3) * (f2 - f1)
    vertex = x2 - 0.5 * p / q
    inside = math.isfinite(vertex) and x1 < vertex < x3
    return vertex if inside else 0.5 * (a + b)


@njit(cache=True, error_model="numpy")
def _segment_peak(kind, nodes, count, states, slopes, forces, tf, case, opt, tab):
    """(T at the peak, F_max, all forces finite) of one segment."""
    finite = True
    for j in range(count):
        if not math.isfinite(forces[j]):
            finite = False
    k = 0
    if finite:
        for j in range(1, count):
            if forces[j] > forces[k]:
                k = j
    t_peak = nodes[k]
    f_peak = forces[k]
    interior = finite and 0 < k < count - 1
    if interior:
        interior = nodes[k + 1] > nodes[k] and nodes[k] > nodes[k - 1]
    if interior:
        mid = nodes[k]
        a = nodes[k - 1]
        b = nodes[k + 1]
        fa = math.nan  # the ends' values, once they are former points
        fb = math.nan
        c = b - _INV_PHI * (b - a)
        d = a + _INV_PHI * (b - a)
        fc = _hermite_force(
            kind, c, k - 1 if c < mid else k, nodes, states, slopes, tf, case, opt, tab
        )
        fd = _hermite_force(
            kind, d, k - 1 if d < mid else k, nodes, states, slopes, tf, case, opt, tab
        )
        for _ in range(BATCH_PEAK_ITERATIONS):
            left = fc > fd
            if left:
                fb = fd
                b = d
                x = b - _INV_PHI * (b - a)
            else:
                fa = fc
                a = c
                x = a + _INV_PHI * (b - a)
            fx = _hermite_force(
                kind, x, k - 1 if x < mid else k, nodes, states, slopes, tf, case, opt, tab
            )
            if left:
                c, d, fc, fd = x, c, fx, fc
            else:
                c, d, fc, fd = d, x, fd, fx
        x = _parabola_vertex(a, c, d, b, fa, fc, fd, fb)
        fx = _hermite_force(
            kind, x, k - 1 if x < mid else k, nodes, states, slopes, tf, case, opt, tab
        )
        best = c if fc > fd else d
        f_best = fc if fc > fd else fd
        if not fx >= f_best:
            x, fx = best, f_best
        if fx >= f_peak:
            t_peak = x
            f_peak = fx
    return t_peak, f_peak, finite


@njit(cache=True, error_model="numpy")
def node_dynamics(kind, nodes, count, states, work, tf, case, opt, tab):
    """The model at every node of a segment, into ``work`` (8, K).

    The T-rates of the states, the force, Sp, a, m_i and m_a
    (:func:`~parashock.forward.kernel_terms.dynamics`).
    """
    grid, area, rate, inflow = tab
    for j in range(count):
        out = dynamics(
            kind,
            nodes[j],
            states[0, j],
            states[1, j],
            states[2, j],
            tf,
            case,
            opt,
            grid,
            area,
            rate,
            inflow,
        )
        for k in range(8):
            work[k, j] = out[k]


@njit(cache=True, error_model="numpy")
def finish_segment(kind, nodes, count, states, work, tf, case, opt, tab, acc, hist, row):
    """One integrated segment's peak and history rows, from its node dynamics.

    ``states`` (3, K) are the node states, ``work`` (8, K) their dynamics
    (:func:`node_dynamics`). ``acc`` holds what the run gathers over its segments:
    [T at the peak, F_max, a segment seen, a force not finite, first T of a
    non-finite state, the start's Sp, the end's T, the end's Sp]. Returns the next
    free row of ``hist`` (8, W).
    """
    if acc[4] != acc[4]:
        for j in range(count):
            if not (
                math.isfinite(states[0, j])
                and math.isfinite(states[1, j])
                and math.isfinite(states[2, j])
            ):
                acc[4] = nodes[j]
                break
    slopes = work[:3]
    forces = work[3]
    t_peak, f_peak, finite = _segment_peak(
        kind, nodes, count, states, slopes, forces, tf, case, opt, tab
    )
    if acc[2] < 0.5 or f_peak > acc[1]:
        acc[0] = t_peak
        acc[1] = f_peak
    acc[2] = 1.0
    if not finite:
        acc[3] = 1.0
    if acc[5] != acc[5]:
        acc[5] = work[4, 0]
    acc[6] = nodes[count - 1]
    acc[7] = work[4, count - 1]
    if hist.shape[1] > 0:
        for j in range(count):
            if j > 0 and not nodes[j] > nodes[j - 1]:
                continue  # a zero-length step's node: padding in the numpy path
            hist[0, row] = nodes[j]
            hist[1, row] = states[0, j]
            hist[2, row] = states[1, j]
            for k in range(4):
                hist[3 + k, row] = work[4 + k, j]
            hist[7, row] = forces[j]
            row += 1
    return row


@njit(cache=True, error_model="numpy")
def new_accumulator(first_low):
    """The accumulator of :func:`finish_segment` before the first segment."""
    acc = np.full(8, np.nan)
    acc[0] = first_low
    acc[1] = _NO_FORCE
    acc[2] = 0.0
    acc[3] = 0.0
    return acc


@njit(cache=True, error_model="numpy")
def write_summary(acc, y, v_fill, t0, tf, windowed, first, stalled, opt, summary):
    """The summary row of one case from its run; returns ``(failure code, value)``.

    Codes: 3 stalled (at T), 4 non-finite state (at T), 5 the ``transit`` T_0 at
    its cap (T_0), 6 a non-finite force; 0 none (as the numpy path's precedence).
    """
    best_t, best_f = acc[0], acc[1]
    if acc[3] > 0.5:
        best_t = math.nan
        best_f = math.nan
    summary[0] = best_f
    summary[1] = (best_t - first) * tf if windowed else best_t * tf
    summary[2] = tf
    summary[3] = v_fill
    summary[4] = t0
    summary[5] = acc[6]
    summary[6] = y[0]
    summary[7] = y[1]
    summary[8] = acc[7]
    summary[9] = acc[5]
    code = 0
    value = math.nan
    if math.isfinite(stalled):
        code, value = 3, stalled
    elif acc[4] == acc[4]:
        code, value = 4, acc[4]
    if opt[5] > 0.5 and t0 >= _MAX_T0:
        code, value = 5, t0
    if code == 0 and not math.isfinite(best_f):
        code = 6
    return code, value


@njit(cache=True, error_model="numpy")
def final_run(
    tf, case, opt, tab, steps, h, windowed, first, stop, summary, hist, kmax, max_steps
):
    """The final pass of one case at t_f (scalar); writes ``summary`` (and ``hist``).

    Returns ``(failure code, its value)`` (:func:`write_summary`).
    """
    continuity = opt[0] > 0.5
    t0 = initial_phase_end(tf, case, opt)
    end = opt[8]
    lows = np.array([0.0, t0, 1.0])
    highs = np.array([t0, 1.0, end])
    if windowed:
        last = max(stop, first)
        for s in range(3):
            lows[s] = min(max(lows[s], first), last)
            highs[s] = last if s == OPEN else min(max(highs[s], first), last)
    nodes = np.empty(kmax)
    states = np.empty((3, kmax))
    work = np.empty((8, kmax))
    y = np.empty(3)
    y[0] = case[_VS]
    y[1] = case[_TH0]
    y[2] = case[_FILL0]
    stalled = math.inf
    acc = new_accumulator(lows[0])
    v_fill = math.nan
    row = 0
    for kind in (INITIAL, INFLATION, OPEN):
        lo = lows[kind]
        hi = highs[kind]
        if kind == OPEN and continuity:
            y[2] = case[_DPMAX]
        if windowed and hi <= lo:
            if kind == INFLATION:
                v_fill = y[0]
            continue
        if hi > 1.0:
            count = open_nodes(lo, hi, h, windowed, max_steps, nodes)
        else:
            count = knot_nodes(lo, hi, tab[0], steps, nodes)
        _, _, _, s = integrate(kind, nodes, count, y, tf, case, opt, tab, states)
        stalled = min(stalled, s)
        node_dynamics(kind, nodes, count, states, work, tf, case, opt, tab)
        row = finish_segment(
            kind, nodes, count, states, work, tf, case, opt, tab, acc, hist, row
        )
        y[0], y[1], y[2] = states[0, count - 1], states[1, count - 1], states[2, count - 1]
        if kind == INFLATION:
            v_fill = y[0]
    return write_summary(acc, y, v_fill, t0, tf, windowed, first, stalled, opt, summary)
