"""The compiled kernel's physics: the model's terms for one case at one time.

Scalar ports, compiled by numba (``@njit(cache=True)``), of the terms the numpy path
evaluates on arrays of cases (:mod:`parashock.physics`): the input functions'
piecewise cubics, the canopy geometry (Eqs. 8-10, 20-21, and the reefed mouth held by
its ring), the included and apparent masses (Eqs. 16-19), the coefficients of the
equation of motion (Eqs. 2, 3, 13, 14), the continuity rate of the projected diameter
(Eqs. 4, 6, 11) and the riser force (Eq. 5). The formulas are those of the numpy
path term for term, so that the two engines agree to round-off; the tests hold them
to it. The integration over these terms is :mod:`parashock.forward.kernel`'s.

A case is one row of the case table :data:`CASE_COLUMNS`; the options shared by a
batch are one row :data:`OPTION_COLUMNS`.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = [
    "CASE_COLUMNS",
    "OPTION_COLUMNS",
    "APPARENT_MASS_CODES",
    "INITIAL",
    "INFLATION",
    "OPEN",
]

CASE_COLUMNS = (
    "suspended_mass",  # m_l [kg]
    "system_mass",  # m_l + m_p [kg]
    "air_density",  # rho [kg/m^3]
    "snatch_velocity",  # v_s [m/s]
    "nominal_diameter",  # D0 [m]
    "drag_coefficient",  # C_Dp [-]
    "load_drag_area",  # (C_D S)_l [m^2]
    "trajectory_angle",  # theta_0 [rad]
    "free",  # 1: free trajectory, 0: fixed
    "gravity",  # g [m/s^2]
    "line_length",  # Ls [m]
    "max_projected_area",  # Sp_max [m^2]
    "max_projected_diameter",  # Dp_max [m]
    "max_volume",  # V_max [m^3]
    "mouth_diameter",  # D_r [m], inf without a reefing line
    "fill_start",  # Dp(0) [m] (continuity) or 0
    "volume_gain",  # V(1) - V(0) [m^3] (prescribed_area)
    "pair",  # index of the case's function pair
)
"""The columns of the kernel's case table, in order (SI)."""

(
    _ML,
    _MSYS,
    _RHO,
    _VS,
    _D0,
    _CD,
    _CDSL,
    _TH0,
    _FREE,
    _G,
    _LS,
    _SPMAX,
    _DPMAX,
    _VMAX,
    _MOUTH,
    _FILL0,
    _GAIN,
    _PAIR,
) = range(len(CASE_COLUMNS))

OPTION_COLUMNS = (
    "continuity",  # 1: continuity mode, 0: prescribed_area
    "volume_coefficient",  # k_v of the cap
    "arc_coefficient",  # k_a of the cap
    "apparent_mass",  # APPARENT_MASS_CODES
    "included_mass",  # 1 or 0
    "transit",  # 1: T_0 = D0 / (2 v_s t_f), 0: fixed
    "initial_phase_end",  # the fixed T_0
    "initial_drag_area",  # [m^2], NaN: the canopy's own
    "end_time",  # T at which the open canopy's run ends
)
"""The columns of the kernel's option row, in order."""

_CONT, _KV, _KA, _APPARENT, _INCLUDED, _TRANSIT, _T0, _INITAREA, _END = range(
    len(OPTION_COLUMNS)
)

APPARENT_MASS_CODES = {"instantaneous": 0, "full": 1, "linear": 2, "none": 3}
"""The apparent-mass models (:mod:`parashock.physics.masses`) by kernel code."""

INITIAL, INFLATION, OPEN = 0, 1, 2
"""The phases of the model (:data:`parashock.physics.equations.INITIAL` ...)."""

_ROUND_OFF = 1e-12  # as parashock.physics.geometry's


@njit(cache=True, error_model="numpy")
def interval(grid, T):
    """Index i of the grid interval holding T (right-continuous, clipped)."""
    lo = 0
    hi = grid.size
    while lo < hi:
        mid = (lo + hi) // 2
        if grid[mid] <= T:
            lo = mid + 1
        else:
            hi = mid
    i = lo - 1
    if i < 0:
        i = 0
    if i > grid.size - 2:
        i = grid.size - 2
    return i


@njit(cache=True, error_model="numpy")
def cubic(c, p, i, dx):
    """Piece i of pair p of a piecewise cubic, coefficients c[p, i, :], at dx."""
    return ((c[p, i, 0] * dx + c[p, i, 1]) * dx + c[p, i, 2]) * dx + c[p, i, 3]


@njit(cache=True, error_model="numpy")
def quadratic(c, p, i, dx):
    """Piece i of pair p of a piecewise quadratic (a cubic's derivative) at dx."""
    return (c[p, i, 0] * dx + c[p, i, 1]) * dx + c[p, i, 2]


@njit(cache=True, error_model="numpy", inline="always")
def height(squared, scale):
    """sqrt(squared); 0 for round-off below zero, NaN outside the model's domain."""
    h = math.sqrt(squared if squared > 0.0 else 0.0)
    outside = (squared < -_ROUND_OFF * scale * scale) | (squared != squared)
    return math.nan if outside else h


@njit(cache=True, error_model="numpy", inline="always")
def inlet_area(dp, case, opt):
    """S_in at the projected diameter dp (Eqs. 10, 21; at most the ring's). [m^2]"""
    ls = case[_LS]
    s = ls + case[_D0] / 2 - opt[_KA] * dp
    d = ls * dp / s
    d = case[_MOUTH] if d > case[_MOUTH] else d
    return math.pi * d * d / 4


@njit(cache=True, error_model="numpy", inline="always")
def inflow_terms(dp, case, opt, reefed):
    """(S_in [m^2], dV/dDp [m^2]) at dp: Eq. 20 differentiated, or the held mouth's.

    ``reefed`` False: the case has no ring (its mouth diameter is inf) and the held
    mouth's terms are not computed (a constant at the call: in the lanes they were
    computed for every lane and discarded, a tenth of a continuity-mode solve).
    """
    ls = case[_LS]
    d0 = case[_D0]
    k_a = opt[_KA]
    k_v = opt[_KV]
    s = ls + d0 / 2 - k_a * dp
    inverse = 1.0 / s  # one division for d and its slope
    d = ls * dp * inverse
    h_outer = height(s * s - dp * dp / 4, s)
    h_inner = height(ls * ls - d * d / 4, ls)
    dd = ls * (ls + d0 / 2) * (inverse * inverse)
    dh_outer = (-k_a * s - dp / 4) / h_outer
    dh_outer = dh_outer if h_outer > 0 else -math.inf
    dh_inner = (-d / 4) * dd / h_inner
    dh_inner = dh_inner if h_inner > 0 else -math.inf
    dp2 = dp * dp
    dvolume = (
        math.pi
        / 12
        * (
            3 * k_v * dp2
            + 2 * dp * h_outer
            + dp2 * dh_outer
            - 2 * d * dd * h_inner
            - d * d * dh_inner
        )
    )
    if not reefed:
        return math.pi / 4 * (d * d), dvolume
    # the reefing line's ring holds the mouth (computed always, taken where it binds)
    ring = case[_MOUTH]
    cloth = d0 / 2 - k_a * dp
    spread = (dp - ring) / 2
    h = height(cloth * cloth - spread * spread, cloth)
    dh = (-k_a * cloth - spread / 2) / h
    dh = dh if h > 0 else -math.inf
    rim = dp * dp + dp * ring + ring * ring
    held = d > ring
    held_dvolume = math.pi / 12 * (3 * k_v * dp * dp + dh * rim + h * (2 * dp + ring))
    dvolume = held_dvolume if held else dvolume
    d = ring if held else d
    return math.pi / 4 * (d * d), dvolume


@njit(cache=True, error_model="numpy", inline="always")
def masses(a, rate, T, case, opt, inflating, open_canopy):
    """(m_i, m_a, dm_i/dT + dm_a/dT) [kg] (Eqs. 16-19; zero in the initial phase).

    Written without branches (every model computed, the option's taken), so that
    the lanes' loops compile to vector instructions.
    """
    scale = case[_RHO] * case[_VMAX]
    root = math.sqrt(a)
    m_i = scale * a * root
    dm_i = 1.5 * scale * root * rate
    model = opt[_APPARENT]
    t = T if T <= 1.0 else 1.0
    k = 0.25 * 12 / 8 * scale
    m_a = 0.375 * scale * a * a * root  # "instantaneous" (Eq. 19)
    dm_a = 0.375 * 2.5 * scale * a * root * rate
    m_a = 0.375 * scale * a if model == 1.0 else m_a  # "full"
    dm_a = 0.375 * scale * rate if model == 1.0 else dm_a
    m_a = k * t * a * root if model == 2.0 else m_a  # "linear" (Eq. 17)
    growing = a * root if T <= 1.0 else 0.0
    dm_a = k * (growing + t * 1.5 * root * rate) if model == 2.0 else dm_a
    m_a = 0.0 if model == 3.0 else m_a  # "none"
    dm_a = 0.0 if model == 3.0 else dm_a
    included = opt[_INCLUDED] > 0.5
    m_i = m_i if included else 0.0
    dm_i = dm_i if included else 0.0
    dm = 0.0 if open_canopy else dm_i + dm_a
    return (m_i if inflating else 0.0, m_a if inflating else 0.0, dm if inflating else 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def motion(a, m_i, m_a, dm, tf, case, opt, inflating):
    """(k_g [m/s^2], k_d [1/m], k_m [1/s]) of the equation of motion (Eqs. 2, 13).

    k_m = (dm_i/dT + dm_a/dT) / (t_f m_T); called with t_f = 1 it is the T-rate
    (dm/dT) / m_T [-], free of t_f.
    """
    m_total = case[_MSYS] + m_i + m_a
    drag_area = case[_CD] * (a * case[_SPMAX])
    initial_area = opt[_INITAREA]
    initial = (not inflating) & (initial_area == initial_area)
    drag_area = initial_area if initial else drag_area
    inverse = 1.0 / m_total
    weight = case[_MSYS] * case[_G] * inverse
    drag = 0.5 * case[_RHO] * (case[_CDSL] + drag_area) * inverse
    return weight, drag, dm * inverse / tf


@njit(cache=True, error_model="numpy")
def gravity_shares(case):
    """Gravity's shares along (u, w): (0, 1) free, cos(theta_0) (sin, cos) fixed."""
    if case[_FREE] > 0.5:
        return 0.0, 1.0
    sin0 = math.sin(case[_TH0])
    cos0 = math.cos(case[_TH0])
    return sin0 * cos0, cos0 * cos0


@njit(cache=True, error_model="numpy")
def tables(T, case, grid, area, rate, inflow):
    """(a, da/dT, phi) of the case's pair at T (the area table's and its own slope)."""
    p = int(case[_PAIR])
    i = interval(grid, T)
    dx = T - grid[i]
    return cubic(area, p, i, dx), quadratic(rate, p, i, dx), cubic(inflow, p, i, dx)


@njit(cache=True, error_model="numpy")
def inflow_ratio(T, case, grid, inflow):
    """phi(T) of the case's pair."""
    p = int(case[_PAIR])
    i = interval(grid, T)
    return cubic(inflow, p, i, T - grid[i])


@njit(cache=True, error_model="numpy", inline="always")
def continuity_area(fill, phi, v, tf, case, opt, reefed):
    """(a, da/dT, dDp/dT) of a continuity-driven canopy at the state Dp (Eqs. 4, 6, 11).

    The rate is held at its Dp_max value beyond Dp_max, as the numpy path's.
    ``reefed``: as :func:`inflow_terms`'.
    """
    dp_max = case[_DPMAX]
    dp = dp_max if fill > dp_max else fill
    inlet, dvolume = inflow_terms(dp, case, opt, reefed)
    rate = inlet * phi * v / dvolume
    inverse = 1.0 / dp_max
    ratio = dp * inverse
    return ratio * ratio, 2 * ratio * inverse * rate * tf, rate * tf


@njit(cache=True, error_model="numpy")
def known_terms(kind, T, tf, case, opt, grid, area, rate, inflow):
    """The t_f-scaled stage terms of a canopy known at T (prescribed_area; open).

    Returns ``(k_g t_f [m/s], k_d t_f [s/m], k_m [-], flow [m^2])`` with the rates
    ``du/dT = k_g t_f s_u - (k_d t_f v + k_m) u``, ``dw/dT`` alike (gravity's shares
    s_u, s_w of :func:`gravity_shares`) and ``d(fill)/dT = flow v``, as the numpy
    path's ``known_area_terms`` scaled by t_f (k_m is the T-rate).
    """
    if kind == OPEN:
        m_i, m_a, dm = masses(1.0, 0.0, 1.0, case, opt, True, True)
        weight, drag, inertia = motion(1.0, m_i, m_a, dm, 1.0, case, opt, True)
        flow = 0.0
    else:
        a, da, phi = tables(T, case, grid, area, rate, inflow)
        inflating = kind != INITIAL
        dp = case[_DPMAX] * math.sqrt(a)
        m_i, m_a, dm = masses(a, da, T, case, opt, inflating, False)
        weight, drag, inertia = motion(a, m_i, m_a, dm, 1.0, case, opt, inflating)
        flow = inlet_area(dp, case, opt) * phi
    return weight * tf, drag * tf, inertia, flow


@njit(cache=True, error_model="numpy")
def continuity_rates(inflating, T, phi, v, fill, tf, case, opt):
    """The t_f-scaled stage terms of a continuity-driven canopy at (T, v, Dp).

    ``inflating``: from T_0 on (the masses start there).

    Returns ``(k_g t_f [m/s], k_d t_f [s/m], k_m t_f [-], dDp/dT [m])`` (the rates
    as in :func:`known_terms`).
    """
    a, da, dfill = continuity_area(fill, phi, v, tf, case, opt, True)
    m_i, m_a, dm = masses(a, da, T, case, opt, inflating, False)
    weight, drag, inertia = motion(a, m_i, m_a, dm, tf, case, opt, inflating)
    return tf * weight, tf * drag, tf * inertia, dfill


@njit(cache=True, error_model="numpy")
def dynamics(kind, T, v, theta, fill, tf, case, opt, grid, area, rate, inflow):
    """The model at one state: its T-rates, force and masses (Eqs. 2, 3, 5, 13, 14).

    Returns ``(dv/dT [m/s], dtheta/dT [rad], dfill/dT, F [N], Sp [m^2], a [-],
    m_i [kg], m_a [kg])``; dfill/dT is dDp/dT [m] or S_in phi v [m^3/s].
    """
    if kind == OPEN:
        a = 1.0
        m_i, m_a, dm = masses(1.0, 0.0, T, case, opt, True, True)
        dfill = 0.0
        inflating = True
    elif opt[_CONT] > 0.5:
        phi = inflow_ratio(T, case, grid, inflow)
        a, da, dfill = continuity_area(fill, phi, v, tf, case, opt, True)
        inflating = kind != INITIAL
        m_i, m_a, dm = masses(a, da, T, case, opt, inflating, False)
    else:
        a, da, phi = tables(T, case, grid, area, rate, inflow)
        inflating = kind != INITIAL
        m_i, m_a, dm = masses(a, da, T, case, opt, inflating, False)
        dp = case[_DPMAX] * math.sqrt(a)
        dfill = inlet_area(dp, case, opt) * phi * v
    weight, drag, inertia = motion(a, m_i, m_a, dm, tf, case, opt, inflating)
    cos_theta = math.cos(theta)
    dv_dt = weight * cos_theta - (drag * v + inertia) * v
    dtheta_dt = -weight * math.sin(theta) / v if case[_FREE] > 0.5 else 0.0
    drag_load = 0.5 * case[_RHO] * v * v * case[_CDSL]
    force = case[_ML] * (case[_G] * cos_theta - dv_dt) - drag_load
    return (
        tf * dv_dt,
        tf * dtheta_dt,
        dfill,
        force,
        a * case[_SPMAX],
        a,
        m_i,
        m_a,
    )
