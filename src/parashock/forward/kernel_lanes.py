"""The compiled kernel's lanes: a block of cases that share their nodes, in lockstep.

Cases under a fixed T_0 (the default) share the nodes of every segment of a plain
run. A block of up to :data:`LANES` such cases is integrated together, every loop
over the block's lanes free of branches, so that the compiler turns it into vector
instructions (several cases per instruction) instead of one case's chain of
dependent operations: the input functions are evaluated once a block and pair at
the RK4 stage times, the known canopy's terms (``prescribed_area``, the open
canopy) once a case for every pass of the filling-time iteration, and the state
terms of a continuity-driven canopy a stage at a time for all lanes. The physics is
:mod:`parashock.forward.kernel_terms`' (inlined), term for term that of the scalar
kernel and of the numpy path; a case's result never depends on the other cases of
its block.

The node states are kept as (v, u, w, fill), the velocity's components u = v
sin(theta) and w = v cos(theta) in which the integration runs; theta = atan2(u, w)
is taken only where it is needed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from parashock.forward.kernel_terms import (
    INITIAL,
    OPEN,
    continuity_area,
    cubic,
    gravity_shares,
    inlet_area,
    interval,
    masses,
    motion,
    quadratic,
)

__all__ = [
    "LANES",
    "lane_tables",
    "known_lane_terms",
    "lane_integrate",
    "lane_node_dynamics",
]

LANES = 32
"""Cases a block integrates together (enough for the compiler's vector loops). [-]"""

_ML, _RHO, _VS, _CDSL, _FREE, _G, _SPMAX, _DPMAX, _MOUTH, _PAIR = (
    0,
    2,
    3,
    6,
    8,
    9,
    11,
    12,
    14,
    17,
)

_JIT = {"cache": True, "error_model": "numpy"}


@njit(**_JIT)
def lane_tables(nodes, count, cases, grid, area, rate, inflow, out):
    """(a, da/dT, phi) of each lane's pair at the RK4 stage times, into ``out``.

    ``out`` is (3, stages, lanes); stage 2j is node j, stage 2j + 1 the midpoint of
    nodes j and j + 1. A pair is evaluated once a stage, for its first lane; the
    other lanes of the pair copy it.
    """
    lanes = cases.shape[0]
    source = np.empty(lanes, dtype=np.int64)
    for lane in range(lanes):
        pair = int(cases[lane, _PAIR])
        source[lane] = lane
        for other in range(lane):
            if int(cases[other, _PAIR]) == pair:
                source[lane] = other
                break
    for p in range(2 * count - 1):
        j = p // 2
        T = nodes[j] if p % 2 == 0 else 0.5 * (nodes[j] + nodes[j + 1])
        i = interval(grid, T)
        dx = T - grid[i]
        for lane in range(lanes):
            first = source[lane]
            if first < lane:
                out[0, p, lane] = out[0, p, first]
                out[1, p, lane] = out[1, p, first]
                out[2, p, lane] = out[2, p, first]
                continue
            pair = int(cases[lane, _PAIR])
            out[0, p, lane] = cubic(area, pair, i, dx)
            out[1, p, lane] = quadratic(rate, pair, i, dx)
            out[2, p, lane] = cubic(inflow, pair, i, dx)


@njit(**_JIT)
def known_lane_terms(kind, nodes, count, tabs, cases, opt, out):
    """The unscaled terms (k_g, k_d, k_m, flow) of every lane at every stage time.

    On a known canopy (``prescribed_area``, the open canopy) the coefficients of
    the equation of motion do not depend on the state, so they are evaluated once
    for every pass, with t_f = 1 (``k_m`` is then the T-rate, free of t_f; k_g and
    k_d are scaled by t_f where they are used). ``out`` is (4, stages, lanes).
    """
    lanes = cases.shape[0]
    inflating = kind != INITIAL
    is_open = kind == OPEN
    if is_open:
        # the open canopy's terms do not change with T: computed once a lane
        for lane in range(lanes):
            case = cases[lane]
            m_i, m_a, dm = masses(1.0, 0.0, 1.0, case, opt, True, True)
            weight, drag, inertia = motion(1.0, m_i, m_a, dm, 1.0, case, opt, True)
            out[0, 0, lane] = weight
            out[1, 0, lane] = drag
            out[2, 0, lane] = inertia
            out[3, 0, lane] = 0.0
        for p in range(1, 2 * count - 1):
            for k in range(4):
                for lane in range(lanes):
                    out[k, p, lane] = out[k, 0, lane]
        return
    for p in range(2 * count - 1):
        j = p // 2
        T = nodes[j] if p % 2 == 0 else 0.5 * (nodes[j] + nodes[j + 1])
        for lane in range(lanes):
            case = cases[lane]
            a = 1.0 if is_open else tabs[0, p, lane]
            da = 0.0 if is_open else tabs[1, p, lane]
            m_i, m_a, dm = masses(
                a, da, 1.0 if is_open else T, case, opt, inflating, is_open
            )
            weight, drag, inertia = motion(a, m_i, m_a, dm, 1.0, case, opt, inflating)
            dp = case[_DPMAX] * math.sqrt(a)
            flow = 0.0 if is_open else inlet_area(dp, case, opt) * tabs[2, p, lane]
            out[0, p, lane] = weight
            out[1, p, lane] = drag
            out[2, p, lane] = inertia
            out[3, p, lane] = flow


# rows of a lane pass's parameters (par) and state (st) in lane_integrate
_SIN0, _COS0, _ALONG_U, _ALONG_W, _FREE_ROW, _FLOOR, _TF, _FILL_START = range(8)
_U, _W, _FILL, _SPEED, _STALLED = range(5)


@njit(**_JIT)
def lane_integrate(kind, nodes, count, terms, tabs, cases, opt, tf, y, stalled, store):
    """RK4 in T over shared nodes for every lane (the scalar kernel's steps).

    ``terms`` are :func:`known_lane_terms`' (a known canopy) or unused (continuity,
    whose terms follow the state; ``tabs`` then give phi). ``y`` (3, lanes) holds
    (v, theta, fill) and is advanced in place; ``stalled`` gets the first T at
    which a lane stopped; ``store`` (4, K, lanes), when large enough, the node
    states (v, u, w, fill). Every lane is integrated, a failed one too (its
    result is not used).

    The steps read their lanes' parameters and states as rows of two small tables
    (``par``, ``st``), not as separate arrays or views: each array handed to a step
    or taken as a view is reference-counted (an atomic operation), which cost a
    seventh of a continuity-mode solve.
    """
    lanes = cases.shape[0]
    keep = store.shape[1] >= count
    par = np.empty((8, lanes))
    st = np.empty((5, lanes))
    for lane in range(lanes):
        sin0 = math.sin(y[1, lane])
        cos0 = math.cos(y[1, lane])
        along_u, along_w = gravity_shares(cases[lane])
        par[_SIN0, lane] = sin0
        par[_COS0, lane] = cos0
        par[_ALONG_U, lane] = along_u
        par[_ALONG_W, lane] = along_w
        par[_FREE_ROW, lane] = 1.0 if cases[lane, _FREE] > 0.5 else 0.0
        par[_FLOOR, lane] = 1e-6 * cases[lane, _VS]
        par[_TF, lane] = tf[lane]
        par[_FILL_START, lane] = y[2, lane]
        st[_U, lane] = y[0, lane] * sin0
        st[_W, lane] = y[0, lane] * cos0
        st[_FILL, lane] = y[2, lane]
        st[_SPEED, lane] = y[0, lane]
        st[_STALLED, lane] = stalled[lane]
        if keep:
            store[0, 0, lane] = y[0, lane]
            store[1, 0, lane] = st[_U, lane]
            store[2, 0, lane] = st[_W, lane]
            store[3, 0, lane] = y[2, lane]
    known = kind == OPEN or opt[0] < 0.5
    inflating = kind != INITIAL
    reefed = False  # a lane with a ring (its mouth diameter finite)
    for lane in range(lanes):
        if cases[lane, _MOUTH] < math.inf:
            reefed = True
    scratch = np.empty((6, lanes))
    for j in range(count - 1):
        if known:
            _known_step(j, nodes, terms, par, st)
        elif reefed:
            _continuity_step(inflating, j, nodes, tabs, cases, opt, par, st, scratch, True)
        else:
            _continuity_step(inflating, j, nodes, tabs, cases, opt, par, st, scratch, False)
        if keep:
            for lane in range(lanes):
                store[0, j + 1, lane] = st[_SPEED, lane]
                store[1, j + 1, lane] = st[_U, lane]
                store[2, j + 1, lane] = st[_W, lane]
                store[3, j + 1, lane] = st[_FILL, lane]
    for lane in range(lanes):
        u = st[_U, lane]
        w = st[_W, lane]
        y[0, lane] = st[_SPEED, lane]
        y[1, lane] = math.atan2(u, w) if par[_FREE_ROW, lane] > 0.5 else y[1, lane]
        y[2, lane] = st[_FILL, lane]
        stalled[lane] = st[_STALLED, lane]


@njit(cache=True, error_model="numpy", inline="always")
def _held(v, ul, wl, fl, floor, sin0, cos0, free, fill0):
    """A lane's state after its step, held at the floor where it stopped.

    Returns ``(stopped, u, w, v, fill)``; a stopped lane keeps its direction at the
    floor speed, and its start fill where its fill is not finite.
    """
    bad = (not (v > floor)) | (free & (ul < 0))
    return (
        bad,
        floor * sin0 if bad else ul,
        floor * cos0 if bad else wl,
        floor if bad else v,
        fill0 if (bad & (not math.isfinite(fl))) else fl,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _end_step(tb, sixth, par, st, lane, su, sw, sf):
    """A lane's RK4 update from its weighted rate sums, held where it stopped."""
    fr = par[_FREE_ROW, lane] > 0.5
    sa = par[_SIN0, lane]
    ca = par[_COS0, lane]
    u = st[_U, lane] + sixth * su
    w = st[_W, lane] + sixth * sw
    fill = st[_FILL, lane] + sixth * sf
    v = math.sqrt(u * u + w * w) if fr else u * sa + w * ca
    bad, st[_U, lane], st[_W, lane], st[_SPEED, lane], st[_FILL, lane] = _held(
        v, u, w, fill, par[_FLOOR, lane], sa, ca, fr, par[_FILL_START, lane]
    )
    was = st[_STALLED, lane]
    st[_STALLED, lane] = tb if (bad & (was == math.inf)) else was


@njit(cache=True, error_model="numpy", inline="always")
def _known_step(j, nodes, terms, par, st):
    """One RK4 step of every lane on a known canopy (branch-free over the lanes)."""
    ta = nodes[j]
    tb = nodes[j + 1]
    h = tb - ta
    half = 0.5 * h
    sixth = h / 6
    pa = 2 * j
    for lane in range(st.shape[1]):
        ul = st[_U, lane]
        wl = st[_W, lane]
        t = par[_TF, lane]
        fr = par[_FREE_ROW, lane] > 0.5
        sa = par[_SIN0, lane]
        ca = par[_COS0, lane]
        xu = par[_ALONG_U, lane]
        xw = par[_ALONG_W, lane]
        v1 = math.sqrt(ul * ul + wl * wl) if fr else ul * sa + wl * ca
        g = terms[0, pa, lane] * t
        k = terms[1, pa, lane] * t * v1 + terms[2, pa, lane]
        du1 = g * xu - k * ul
        dw1 = g * xw - k * wl
        df1 = terms[3, pa, lane] * v1
        u2 = ul + half * du1
        w2 = wl + half * dw1
        v2 = math.sqrt(u2 * u2 + w2 * w2) if fr else u2 * sa + w2 * ca
        g = terms[0, pa + 1, lane] * t
        kd = terms[1, pa + 1, lane] * t
        km = terms[2, pa + 1, lane]
        f2 = terms[3, pa + 1, lane]
        k = kd * v2 + km
        du2 = g * xu - k * u2
        dw2 = g * xw - k * w2
        df2 = f2 * v2
        u3 = ul + half * du2
        w3 = wl + half * dw2
        v3 = math.sqrt(u3 * u3 + w3 * w3) if fr else u3 * sa + w3 * ca
        k = kd * v3 + km
        du3 = g * xu - k * u3
        dw3 = g * xw - k * w3
        df3 = f2 * v3
        u4 = ul + h * du3
        w4 = wl + h * dw3
        v4 = math.sqrt(u4 * u4 + w4 * w4) if fr else u4 * sa + w4 * ca
        g = terms[0, pa + 2, lane] * t
        k = terms[1, pa + 2, lane] * t * v4 + terms[2, pa + 2, lane]
        du4 = g * xu - k * u4
        dw4 = g * xw - k * w4
        df4 = terms[3, pa + 2, lane] * v4
        su = du1 + 2 * (du2 + du3) + du4
        sw = dw1 + 2 * (dw2 + dw3) + dw4
        sf = df1 + 2 * (df2 + df3) + df4
        _end_step(tb, sixth, par, st, lane, su, sw, sf)


@njit(cache=True, error_model="numpy", inline="always")
def _continuity_stage(inflating, T, tabs, p, scale, cases, opt, par, st, rates, reefed):
    """One RK4 stage of every lane: its rates at the state + scale times rates.

    ``rates`` rows 0-2 hold the previous stage's (du, dw, dDp) and get this one's;
    phi is ``tabs[2, p]``; ``reefed`` False: no lane has a ring.
    """
    for lane in range(st.shape[1]):
        ul = st[_U, lane] + scale * rates[0, lane]
        wl = st[_W, lane] + scale * rates[1, lane]
        fl = st[_FILL, lane] + scale * rates[2, lane]
        # the rates of Eqs. 2-4, 6 (the parts of kernel_terms.continuity_rates,
        # inlined here: so the loop compiles to vector instructions)
        case = cases[lane]
        t = par[_TF, lane]
        v = (
            math.sqrt(ul * ul + wl * wl)
            if par[_FREE_ROW, lane] > 0.5
            else ul * par[_SIN0, lane] + wl * par[_COS0, lane]
        )
        a, da, dfill = continuity_area(fl, tabs[2, p, lane], v, t, case, opt, reefed)
        m_i, m_a, dm = masses(a, da, T, case, opt, inflating, False)
        g, kd, km = motion(a, m_i, m_a, dm, 1.0, case, opt, inflating)  # km: T-rate
        k = t * kd * v + km
        rates[0, lane] = t * g * par[_ALONG_U, lane] - k * ul
        rates[1, lane] = t * g * par[_ALONG_W, lane] - k * wl
        rates[2, lane] = dfill


@njit(cache=True, error_model="numpy", inline="always")
def _continuity_step(inflating, j, nodes, tabs, cases, opt, par, st, scratch, reefed):
    """One RK4 step of every lane on a continuity-driven canopy (Dp a state).

    A stage at a time over the lanes; ``scratch`` (6, lanes) holds a stage's rates
    (rows 0-2) and their weighted sums (rows 3-5); ``reefed`` False: no lane has a
    ring (a constant at the call, so that the stages leave the ring's terms out).
    """
    ta = nodes[j]
    tb = nodes[j + 1]
    h = tb - ta
    half = 0.5 * h
    tm = 0.5 * (ta + tb)
    lanes = st.shape[1]
    for lane in range(lanes):
        scratch[0, lane] = 0.0
        scratch[1, lane] = 0.0
        scratch[2, lane] = 0.0
    # the four stages in one loop, so that the stage is compiled once, not three
    # times (the kernel's compilation 83 -> 61 s); the sums are k1 + 2 k2 + 2 k3 + k4
    # in that order, as written out
    for s in range(4):
        T = ta if s == 0 else (tb if s == 3 else tm)
        scale = 0.0 if s == 0 else (h if s == 3 else half)
        _continuity_stage(
            inflating, T, tabs, 2 * j + (s + 1) // 2, scale, cases, opt, par, st,
            scratch, reefed,
        )  # fmt: skip
        if s == 0:
            for lane in range(lanes):
                scratch[3, lane] = scratch[0, lane]
                scratch[4, lane] = scratch[1, lane]
                scratch[5, lane] = scratch[2, lane]
            continue
        weight = 1.0 if s == 3 else 2.0
        for lane in range(lanes):
            scratch[3, lane] += weight * scratch[0, lane]
            scratch[4, lane] += weight * scratch[1, lane]
            scratch[5, lane] += weight * scratch[2, lane]
    sixth = h / 6
    for lane in range(lanes):
        _end_step(
            tb, sixth, par, st, lane, scratch[3, lane], scratch[4, lane], scratch[5, lane]
        )


@njit(**_JIT)
def lane_node_dynamics(
    kind, nodes, count, store, terms, tabs, cases, opt, tf, theta0, work
):
    """Every lane's model at every node into ``work`` (8, K, lanes).

    The quantities of :func:`~parashock.forward.kernel_terms.dynamics` (Eqs. 2, 3,
    5, 13, 14: the T-rates of (v, theta, fill), the force, Sp, a, m_i, m_a) from the
    node states (v, u, w, fill) of :func:`lane_integrate`, with cos(theta) = w / s
    and sin(theta) = u / s, s = sqrt(u^2 + w^2), on a free trajectory (theta0, the
    segment's start angle, on a fixed one). On a known canopy the coefficients come from
    :func:`known_lane_terms` (there k_m is the T-rate: the mass-flux term is
    k_m / t_f); on a continuity-driven one they follow the state.
    """
    lanes = cases.shape[0]
    cos0 = tf * 0.0
    sin0 = tf * 0.0
    free = np.zeros(lanes, dtype=np.bool_)
    for lane in range(lanes):
        cos0[lane] = math.cos(theta0[lane])
        sin0[lane] = math.sin(theta0[lane])
        free[lane] = cases[lane, _FREE] > 0.5
    if kind == OPEN or opt[0] < 0.5:
        _known_node_dynamics(
            kind, nodes, count, store, terms, tabs, cases, opt, tf, cos0, sin0, free, work
        )
        return
    inflating = kind != INITIAL
    for j in range(count):
        p = 2 * j
        T = nodes[j]
        for lane in range(lanes):
            case = cases[lane]
            t = tf[lane]
            v = store[0, j, lane]
            u = store[1, j, lane]
            w = store[2, j, lane]
            fill = store[3, j, lane]
            fr = free[lane]
            # written out here and in _known_node_dynamics: a shared helper
            # returning the four values kept the loop from vector instructions
            # (prescribed_area 21,500 -> 16,800 cases/s)
            norm = math.sqrt(u * u + w * w)
            cos_theta = w / norm if fr else cos0[lane]
            sin_theta = u / norm if fr else sin0[lane]
            a, da, dfill = continuity_area(fill, tabs[2, p, lane], v, t, case, opt, True)
            m_i, m_a, dm = masses(a, da, T, case, opt, inflating, False)
            weight, drag, inertia = motion(a, m_i, m_a, dm, t, case, opt, inflating)
            _node_row(
                j,
                lane,
                case,
                t,
                v,
                a,
                m_i,
                m_a,
                weight,
                drag,
                inertia,
                dfill,
                cos_theta,
                sin_theta,
                fr,
                work,
            )


@njit(cache=True, error_model="numpy", inline="always")
def _node_row(
    j,
    lane,
    case,
    t,
    v,
    a,
    m_i,
    m_a,
    weight,
    drag,
    inertia,
    dfill,
    cos_theta,
    sin_theta,
    fr,
    work,
):
    """Write one node's dynamics (Eqs. 2, 3, 5) into ``work[:, j, lane]``."""
    dv_dt = weight * cos_theta - (drag * v + inertia) * v
    dtheta_dt = -weight * sin_theta / v
    work[0, j, lane] = t * dv_dt
    work[1, j, lane] = t * dtheta_dt if fr else 0.0
    work[2, j, lane] = dfill
    work[3, j, lane] = (
        case[_ML] * (case[_G] * cos_theta - dv_dt) - 0.5 * case[_RHO] * v * v * case[_CDSL]
    )
    work[4, j, lane] = a * case[_SPMAX]
    work[5, j, lane] = a
    work[6, j, lane] = m_i
    work[7, j, lane] = m_a


@njit(**_JIT)
def _known_node_dynamics(
    kind, nodes, count, store, terms, tabs, cases, opt, tf, cos0, sin0, free, work
):
    """:func:`lane_node_dynamics` on a known canopy: the terms are the cached ones."""
    inflating = kind != INITIAL
    is_open = kind == OPEN
    for j in range(count):
        p = 2 * j
        T = nodes[j]
        for lane in range(cases.shape[0]):
            case = cases[lane]
            t = tf[lane]
            v = store[0, j, lane]
            u = store[1, j, lane]
            w = store[2, j, lane]
            fr = free[lane]
            norm = math.sqrt(u * u + w * w)
            cos_theta = w / norm if fr else cos0[lane]
            sin_theta = u / norm if fr else sin0[lane]
            a = 1.0 if is_open else tabs[0, p, lane]
            da = 0.0 if is_open else tabs[1, p, lane]
            m_i, m_a, _ = masses(a, da, T, case, opt, inflating, is_open)
            weight = terms[0, p, lane]
            _node_row(
                j,
                lane,
                case,
                t,
                v,
                a,
                m_i,
                m_a,
                weight,
                terms[1, p, lane],
                terms[2, p, lane] / t,
                terms[3, p, lane] * v,
                cos_theta,
                sin_theta,
                fr,
                work,
            )
