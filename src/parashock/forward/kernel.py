"""The batch solver's compiled kernel: one case's nodes, integration and filling time.

A numba port (``@njit(cache=True)``) of the numpy path's algorithm, step for step,
for one case at a time: the same knot-aligned nodes
(:mod:`parashock.forward.integrator`), the same classical RK4 in T with the velocity
by its components, the same safeguarded secant iteration of the filling time
(:mod:`parashock.forward.fillingtime`). The final pass with its windows and its peak
is :mod:`parashock.forward.kernel_run`'s; blocks of cases that share their nodes
run in lanes (:mod:`parashock.forward.kernel_lanes`); the driver over a chunk is
:mod:`parashock.forward.kernel_block`. What the kernel saves is not steps but
overhead: each case runs as compiled code with its terms in registers, where the
numpy path streams (stages, cases) arrays through memory for every operation. Each
case is solved on its own, so its result never depends on the other cases of its
chunk, on the chunk size or on the threads.

The kernel's physics is :mod:`parashock.forward.kernel_terms`; the glue that packs a
chunk into its tables and unpacks the results is :mod:`parashock.forward.compiled`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from parashock.forward.fillingtime import ROOT_RESIDUAL, SEARCH_TOLERANCE
from parashock.forward.kernel_terms import (
    INFLATION,
    INITIAL,
    OPEN,
    continuity_rates,
    gravity_shares,
    inflow_ratio,
    inlet_area,
    known_terms,
    tables,
)

__all__ = [
    "knot_nodes",
    "open_nodes",
    "integrate",
    "initial_phase_end",
    "residual",
    "first_guess",
    "filling_time",
    "start_point",
    "newton_point",
    "second_point",
    "secant_step",
]

_STALL = 1e3  # as parashock.forward.fillingtime's
_NO_FORCE = np.finfo(np.float64).min
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0
_MAX_T0 = 0.95  # parashock.physics.filling.MAX_INITIAL_PHASE_END
_KNACKE = 8.0  # parashock.physics.filling.KNACKE_FILLING_DISTANCE

# case table columns used here (kernel_terms.CASE_COLUMNS)
_VS, _D0, _TH0, _FREE, _DPMAX, _FILL0, _GAIN = 3, 4, 7, 8, 12, 15, 16


@njit(cache=True, error_model="numpy")
def knot_nodes(lo, hi, grid, steps, out):
    """Nodes of [lo, hi] aligned with the table's knots, ``steps`` per interval.

    As the numpy path's ``_refine``: the points lo, the knots strictly inside, hi,
    each interval split in equal steps. Writes ``out`` and returns the count.
    """
    k = 0
    prev = lo
    for i in range(grid.size + 1):
        if i < grid.size:
            g = grid[i]
            if not (g > lo + 1e-12 and g < hi - 1e-12):
                continue
            point = g
        else:
            point = hi
        width = point - prev
        for s in range(steps):
            out[k] = prev + width * (s / steps)
            k += 1
        prev = point
    out[k] = hi
    return k + 1


@njit(cache=True, error_model="numpy")
def open_nodes(lo, hi, h, capped, max_steps, out):
    """Uniform nodes of [lo, hi] at most h apart (the open canopy's); the count.

    ``capped`` (a windowed run): at most ``max_steps`` steps, placed as the numpy
    path's per-case nodes; else as its ``linspace``.
    """
    count = max(1, math.ceil((hi - lo) / h - 1e-9))
    if capped:
        count = min(count, max_steps)
        for j in range(count + 1):
            out[j] = lo + (hi - lo) * (j / count)
    else:
        step = (hi - lo) / count
        for j in range(count):
            out[j] = j * step + lo
        out[count] = hi
    return count + 1


@njit(cache=True, error_model="numpy")
def _speed(u, w, free, sin0, cos0):
    if free:
        return math.sqrt(u * u + w * w)
    return u * sin0 + w * cos0


@njit(cache=True, error_model="numpy")
def integrate(kind, nodes, count, y0, tf, case, opt, tab, store):
    """RK4 in T over the nodes, the velocity by its components (as the numpy path).

    ``tab`` is ``(grid, area, rate, inflow)``; ``y0`` the state (v, theta, fill).
    Writes the node states into ``store`` (3, K) when it is large enough, and returns
    ``(v, theta, fill, T at which the case stopped or inf)``.
    """
    grid, area, rate, inflow = tab
    v0, theta0, fill0 = y0[0], y0[1], y0[2]
    free = case[_FREE] > 0.5
    sin0 = math.sin(theta0)
    cos0 = math.cos(theta0)
    known = kind == OPEN or opt[0] < 0.5
    inflating = kind != INITIAL
    su, sw = gravity_shares(case)
    u = v0 * sin0
    w = v0 * cos0
    fill = fill0
    v = v0
    floor = 1e-6 * case[_VS]
    stalled = math.inf
    keep = store.shape[1] >= count
    if keep:
        store[0, 0] = v0
        store[1, 0] = theta0
        store[2, 0] = fill0
    # the stage terms at the step's start (the previous step's end)
    ta = nodes[0]
    if known:
        g_a, kd_a, km_a, fl_a = known_terms(
            kind, ta, tf, case, opt, grid, area, rate, inflow
        )
    else:
        phi_a = inflow_ratio(ta, case, grid, inflow)
    for j in range(count - 1):
        tb = nodes[j + 1]
        h = tb - ta
        half = 0.5 * h
        tm = 0.5 * (ta + tb)
        if known:
            g_m, kd_m, km_m, fl_m = known_terms(
                kind, tm, tf, case, opt, grid, area, rate, inflow
            )
            g_b, kd_b, km_b, fl_b = known_terms(
                kind, tb, tf, case, opt, grid, area, rate, inflow
            )
            s = _speed(u, w, free, sin0, cos0)
            k = kd_a * s + km_a
            du1, dw1, df1 = g_a * su - k * u, g_a * sw - k * w, fl_a * s
            u2, w2 = u + half * du1, w + half * dw1
            s = _speed(u2, w2, free, sin0, cos0)
            k = kd_m * s + km_m
            du2, dw2, df2 = g_m * su - k * u2, g_m * sw - k * w2, fl_m * s
            u3, w3 = u + half * du2, w + half * dw2
            s = _speed(u3, w3, free, sin0, cos0)
            k = kd_m * s + km_m
            du3, dw3, df3 = g_m * su - k * u3, g_m * sw - k * w3, fl_m * s
            u4, w4 = u + h * du3, w + h * dw3
            s = _speed(u4, w4, free, sin0, cos0)
            k = kd_b * s + km_b
            du4, dw4, df4 = g_b * su - k * u4, g_b * sw - k * w4, fl_b * s
            g_a, kd_a, km_a, fl_a = g_b, kd_b, km_b, fl_b
        else:
            phi_m = inflow_ratio(tm, case, grid, inflow)
            phi_b = inflow_ratio(tb, case, grid, inflow)
            s = _speed(u, w, free, sin0, cos0)
            g, kd, km, df1 = continuity_rates(inflating, ta, phi_a, s, fill, tf, case, opt)
            k = kd * s + km
            du1, dw1 = g * su - k * u, g * sw - k * w
            u2, w2, f2 = u + half * du1, w + half * dw1, fill + half * df1
            s = _speed(u2, w2, free, sin0, cos0)
            g, kd, km, df2 = continuity_rates(inflating, tm, phi_m, s, f2, tf, case, opt)
            k = kd * s + km
            du2, dw2 = g * su - k * u2, g * sw - k * w2
            u3, w3, f3 = u + half * du2, w + half * dw2, fill + half * df2
            s = _speed(u3, w3, free, sin0, cos0)
            g, kd, km, df3 = continuity_rates(inflating, tm, phi_m, s, f3, tf, case, opt)
            k = kd * s + km
            du3, dw3 = g * su - k * u3, g * sw - k * w3
            u4, w4, f4 = u + h * du3, w + h * dw3, fill + h * df3
            s = _speed(u4, w4, free, sin0, cos0)
            g, kd, km, df4 = continuity_rates(inflating, tb, phi_b, s, f4, tf, case, opt)
            k = kd * s + km
            du4, dw4 = g * su - k * u4, g * sw - k * w4
            phi_a = phi_b
        sixth = h / 6
        u = u + sixth * (du1 + 2 * (du2 + du3) + du4)
        w = w + sixth * (dw1 + 2 * (dw2 + dw3) + dw4)
        fill = fill + sixth * (df1 + 2 * (df2 + df3) + df4)
        v = _speed(u, w, free, sin0, cos0)
        if not (v > floor) or (free and u < 0):
            if stalled == math.inf:
                stalled = tb
            u = floor * sin0
            w = floor * cos0
            v = floor
            if not math.isfinite(fill):
                fill = fill0
        if keep:
            store[0, j + 1] = v
            store[1, j + 1] = math.atan2(u, w) if free else theta0
            store[2, j + 1] = fill
        ta = tb
    theta = math.atan2(u, w) if free else theta0
    return v, theta, fill, stalled


@njit(cache=True, error_model="numpy")
def initial_phase_end(tf, case, opt):
    """T_0: fixed, or D0 / (2 v_s t_f) capped at 0.95 (``transit``)."""
    if opt[5] < 0.5:
        return opt[6]
    t0 = case[_D0] / (2 * case[_VS] * tf)
    return t0 if t0 < _MAX_T0 else _MAX_T0


@njit(cache=True, error_model="numpy")
def residual(tf, case, opt, tab, steps, nodes, store):
    """The continuity condition at t_f, and whether the load stops before filling.

    ``prescribed_area``: t_f q(1) / (V(1) - V(0)) - 1; ``continuity``: Dp(1)/Dp_max - 1
    (the rate held beyond Dp_max). A stalled pass gives the sentinel 1e3.
    """
    t0 = initial_phase_end(tf, case, opt)
    y = np.empty(3)
    y[0] = case[_VS]
    y[1] = case[_TH0]
    y[2] = case[_FILL0]
    stalled = math.inf
    for kind, lo, hi in ((INITIAL, 0.0, t0), (INFLATION, t0, 1.0)):
        if hi <= lo:
            continue
        count = knot_nodes(lo, hi, tab[0], steps, nodes)
        v, theta, fill, s = integrate(kind, nodes, count, y, tf, case, opt, tab, store)
        y[0], y[1], y[2] = v, theta, fill
        stalled = min(stalled, s)
    if opt[0] > 0.5:
        r = y[2] / case[_DPMAX] - 1.0
        full = r >= 0
    else:
        r = tf * y[2] / case[_GAIN] - 1.0
        full = True
    stall = math.isfinite(stalled)
    if stall:
        return _STALL, not full
    return r, False


@njit(cache=True, error_model="numpy")
def first_guess(case, opt, tab, steps, nodes):
    """prescribed_area: dV / (v_s int S_in phi dT); continuity: 8 D0 / v_s. [s]"""
    if opt[0] > 0.5:
        return _KNACKE * case[_D0] / case[_VS]
    grid, area, rate, inflow = tab
    count = knot_nodes(0.0, 1.0, grid, steps, nodes)
    total = 0.0
    prev = 0.0
    for j in range(count):
        a, _, phi = tables(nodes[j], case, grid, area, rate, inflow)
        dp = case[_DPMAX] * math.sqrt(a)
        value = inlet_area(dp, case, opt) * phi
        if j > 0:
            total += (nodes[j] - nodes[j - 1]) * (value + prev) / 2.0
        prev = value
    return case[_GAIN] / (case[_VS] * total)


@njit(cache=True, error_model="numpy", inline="always")
def second_point(x0, r0, case, opt):
    """The secant's second t_f and the first bracket, from the residual r0 at x0.

    A one-step model of the condition: continuity, Dp growing exponentially;
    prescribed_area, the fixed point t_f = dV / int S_in phi v dT (exact if v did
    not depend on t_f); half the first t_f after a stalled pass. Returns
    ``(x1, lo, hi)``. [s]
    """
    if opt[0] > 0.5:
        growth = math.log(case[_DPMAX] / case[_FILL0])
        x1 = x0 / (1.0 + math.log1p(max(r0, -0.9)) / growth)
    else:
        x1 = x0 / (1.0 + max(r0, -0.5))
    if r0 >= _STALL:
        x1 = x0 / 2
    return x1, x0 if r0 < 0 else 0.0, x0 if r0 > 0 else math.inf


@njit(cache=True, error_model="numpy", inline="always")
def secant_step(xa, ra, xb, rb, lo, hi, tol):
    """One step of the safeguarded secant iteration (the numpy path's).

    The bracket [lo, hi] narrowed by the residual rb at xb, the next point (secant
    inside the bracket, else its geometric middle, else halving or doubling), and
    whether the iteration has converged: a residual at round-off, a step below
    ``tol`` relative, or a bracket narrower than that, the last two only with the
    residual below ``ROOT_RESIDUAL``. The converged t_f is xb, the point just
    evaluated (within ``tol`` of the root: the step to the next point, or the
    bracket it ends, is that small), so that the run at t_f is the pass already
    made. Returns ``(converged, t_f, next, lo, hi)``. [s]
    """
    if rb < 0:
        lo = max(lo, xb)
    if rb > 0:
        hi = min(hi, xb)
    secant = xb - rb * (xb - xa) / (rb - ra) if rb != ra else math.nan
    inside = math.isfinite(secant) and lo < secant < hi and rb < _STALL
    bracketed = math.isfinite(hi) and lo > 0
    if inside:
        xn = secant
    elif bracketed:
        xn = math.sqrt(lo * hi)
    else:
        xn = xb / 2 if rb > 0 else xb * 2
    if abs(rb) <= 1e-14:
        return True, xb, xn, lo, hi
    if not abs(rb) <= ROOT_RESIDUAL:
        return False, math.nan, xn, lo, hi  # a jump (a stall), not a root
    if abs(xn - xb) <= tol * xb:
        return True, xb, xn, lo, hi
    if bracketed and hi - lo <= tol * xb:
        return True, xb, xn, lo, hi
    return False, math.nan, xn, lo, hi


@njit(cache=True, error_model="numpy")
def start_point(case, opt, tab, steps, guess, nodes):
    """A case's first t_f: its guess where it has one, else the first guess. [s]"""
    if math.isfinite(guess) and guess > 0:
        return guess
    return first_guess(case, opt, tab, steps, nodes)


@njit(cache=True, error_model="numpy")
def newton_point(x0, r0, slope):
    """The fine iteration's second t_f from the search's slope (NaN: none). [s]"""
    x1 = x0 - r0 / slope
    usable = math.isfinite(x1) and 0.5 * x0 < x1 < 2 * x0 and r0 < _STALL
    return x1 if usable else math.nan


@njit(cache=True, error_model="numpy")
def _secant(x0, r0, x1, case, opt, tab, steps, tol, max_iterations, nodes, store):
    """The safeguarded secant iteration from (x0, r0); ``x1`` NaN: the model's.

    Returns ``(t_f, failure code, last t_f, evaluations, last secant slope)``.
    """
    model, lo, hi = second_point(x0, r0, case, opt)
    xa, ra, xb = x0, r0, x1 if x1 == x1 else model
    evaluations = 1
    for _ in range(max_iterations):
        rb, hopeless = residual(xb, case, opt, tab, steps, nodes, store)
        evaluations += 1
        if hopeless:
            return math.nan, 1, xb, evaluations, math.nan
        converged, tf, xn, lo, hi = secant_step(xa, ra, xb, rb, lo, hi, tol)
        if converged:
            return tf, 0, xb, evaluations, (rb - ra) / (xb - xa)
        xa, ra, xb = xb, rb, xn
    return math.nan, 2, xb, evaluations, math.nan


@njit(cache=True, error_model="numpy")
def filling_time(case, opt, tab, steps, search, tol, max_iterations, guess, nodes, store):
    """t_f by the numpy path's safeguarded secant iteration, for one case.

    With ``0 < search < steps`` a search at ``search`` steps an interval comes
    first (``FillingTimeChunk.solve_filling_time``). Returns ``(t_f, failure
    code, last t_f, evaluations, search evaluations)``.
    """
    searched = math.nan
    slope = math.nan
    search_evaluations = 0
    if 0 < search < steps:
        x0 = start_point(case, opt, tab, search, guess, nodes)
        r0, hopeless = residual(x0, case, opt, tab, search, nodes, store)
        search_evaluations = 1
        if not hopeless:
            found, code, _, search_evaluations, slope = _secant(
                x0, r0, math.nan, case, opt, tab, search,
                max(tol, SEARCH_TOLERANCE), max_iterations, nodes, store,
            )  # fmt: skip
            if code == 0:
                searched = found
    ok = math.isfinite(searched) and math.isfinite(slope) and slope != 0
    x0 = searched if ok else start_point(case, opt, tab, steps, guess, nodes)
    r0, hopeless = residual(x0, case, opt, tab, steps, nodes, store)
    if hopeless:
        return math.nan, 1, x0, 1, search_evaluations
    x1 = newton_point(x0, r0, slope) if ok else math.nan
    tf, code, last, evaluations, _ = _secant(
        x0, r0, x1, case, opt, tab, steps, tol, max_iterations, nodes, store
    )
    return tf, code, last, evaluations, search_evaluations
