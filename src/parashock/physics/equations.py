"""The equations of the forward model, shared by the reference and the batch solver.

Everything here works on numpy arrays of cases (and on scalars), so that the
reference solver (one case, ``solve_ivp``) and the batch solver (many cases at once)
evaluate the very same equations.

Initial phase, 0 <= T < T_0 (Eqs. 13, 14)::

    dv/dt     = g cos(theta) - (rho v^2/2) [(C_D S)_l + (C_D S)_p] / (m_l + m_p)
    dtheta/dt = -g sin(theta) / v

Inflation, T_0 <= T (Eqs. 2, 3)::

    m_T dv/dt = (m_l + m_p) g cos(theta) - (rho v^2/2) [(C_D S)_l + C_Dp Sp]
                - (v/t_f) (dm_i/dT + dm_a/dT)
    dtheta/dt = -(m_l + m_p) g sin(theta) / (m_T v)

Riser force (Eq. 5, with the load's own drag): F = m_l (g cos(theta) - dv/dt) - D_l.

In ``continuity`` mode the projected diameter is a state (continuity, Eqs. 4, 6)::

    dDp/dt = S_in(Dp) phi(T) v / (dV/dDp)         while Dp < Dp_max

Owns the phases of the model, the included and apparent masses' terms, the
coefficients of the equation of motion (:class:`Motion`), the single-body model's
right-hand side and riser force (:func:`dynamics`) and the continuity rate of the
projected diameter; the per-case constants they take are
:class:`~parashock.physics.cases.Cases`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parashock.physics.cases import Cases
from parashock.physics.masses import added_masses

__all__ = [
    "INITIAL",
    "INFLATION",
    "OPEN",
    "Dynamics",
    "Motion",
    "motion",
    "dynamics",
    "mass_terms",
    "continuity_rate",
    "continuity_area",
]

INITIAL, INFLATION, OPEN = "initial", "inflation", "open"
"""The phases of the model, each a segment of the integration: the initial phase
(0 <= T < T_0, Eqs. 13-14), inflation (T_0 <= T <= 1, Eqs. 2-3) and the open canopy
(T > 1: a = 1, constant masses)."""


@dataclass
class Dynamics:
    """Right-hand side and derived quantities at one or many states."""

    dv_dt: np.ndarray
    dtheta_dt: np.ndarray
    force: np.ndarray
    included_mass: np.ndarray
    apparent_mass: np.ndarray
    projected_area: np.ndarray
    added_mass_rate: np.ndarray


def mass_terms(cases: Cases, T, area_ratio, area_rate, *, inflating, open_canopy=False):
    """Included and apparent masses and their T-rate, zero in the initial phase.

    The included mass is zero throughout with ``options.included_mass = False``.
    With ``open_canopy`` (T > 1) the masses keep their full-inflation values and
    their rate is zero.

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_i, m_a, dm_i/dT + dm_a/dT)`` in [kg].
    """
    m_i, m_a, dm_i, dm_a = added_masses(
        area_ratio,
        area_rate,
        cases.air_density,
        cases.max_volume,
        cases.options.apparent_mass,
        T,
    )
    zero = np.zeros_like(m_i)
    if not cases.options.included_mass:
        m_i, dm_i = zero, zero
    if isinstance(inflating, bool | np.bool_):  # one phase for all: no selection
        if not inflating:
            return zero, zero, zero
        return m_i, m_a, zero if open_canopy else dm_i + dm_a
    inflating = np.asarray(inflating, dtype=bool)
    rate = zero if open_canopy else np.where(inflating, dm_i + dm_a, zero)
    return np.where(inflating, m_i, zero), np.where(inflating, m_a, zero), rate


@dataclass
class Motion:
    """The equation of motion at given canopy terms, as three coefficients.

    With the total mass m_T = m_l + m_p + m_i + m_a, Eqs. 2-3 (and 13-14, where
    m_i = m_a = 0) read::

        dv/dt     = k_g cos(theta) - (k_d v + k_m) v
        dtheta/dt = -k_g sin(theta) / v

    The coefficients depend on the canopy (a, da/dT) and t_f, not on the state
    (v, theta): a solver that knows a(T) beforehand (``prescribed_area``) evaluates
    them once per pass for every stage of its integration.

    Attributes
    ----------
    weight : numpy.ndarray
        k_g = (m_l + m_p) g / m_T. [m/s^2]
    drag : numpy.ndarray
        k_d = rho [(C_D S)_l + C_Dp Sp] / (2 m_T), the canopy's drag area replaced
        by ``initial_drag_area`` in the initial phase when that option is set. [1/m]
    inflow : numpy.ndarray
        k_m = (dm_i/dT + dm_a/dT) / (t_f m_T), the momentum given to the air taken
        up. [1/s]
    total_mass : numpy.ndarray
        m_T. [kg]
    """

    weight: np.ndarray
    drag: np.ndarray
    inflow: np.ndarray
    total_mass: np.ndarray

    def acceleration(self, v, cos_theta):
        """dv/dt = k_g cos(theta) - (k_d v + k_m) v (Eqs. 2, 13). [m/s^2]"""
        return self.weight * cos_theta - (self.drag * v + self.inflow) * v

    def turn_rate(self, v, sin_theta):
        """dtheta/dt = -k_g sin(theta) / v (Eqs. 3, 14). [rad/s]"""
        return -self.weight * sin_theta / v


def motion(cases: Cases, area_ratio, masses, filling_time, *, inflating) -> Motion:
    """The coefficients of the equation of motion (Eqs. 2, 3, 13, 14).

    Parameters
    ----------
    cases : Cases
        Per-case constants (arrays broadcast against the canopy terms).
    area_ratio : array_like
        a. [-]
    masses : tuple
        ``(m_i, m_a, dm/dT)`` from :func:`mass_terms`. [kg]
    filling_time : array_like
        t_f. [s]
    inflating : bool or array_like of bool
        ``False`` in the initial phase, ``True`` from T_0 on.

    Returns
    -------
    Motion

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 2, 3, 13 and 14.
    """
    m_i, m_a, dm_dT = masses
    m_total = cases.system_mass + m_i + m_a
    canopy = cases.drag_coefficient * (area_ratio * cases.max_projected_area)
    initial_area = cases.options.initial_drag_area
    if initial_area is None:
        drag_area = canopy
    elif isinstance(inflating, bool | np.bool_):
        drag_area = canopy if inflating else initial_area
    else:
        drag_area = np.where(inflating, canopy, initial_area)
    half_rho = 0.5 * cases.air_density
    return Motion(
        weight=cases.system_mass * cases.gravity / m_total,
        drag=half_rho * (cases.load_drag_area + drag_area) / m_total,
        inflow=dm_dT / filling_time / m_total,
        total_mass=m_total,
    )


def dynamics(
    cases: Cases,
    T,
    v,
    theta,
    area_ratio,
    area_rate,
    filling_time,
    *,
    inflating,
    masses=None,
    open_canopy=False,
) -> Dynamics:
    """Accelerations and riser force of the single-body model (Eqs. 2, 3, 5, 13, 14).

    Parameters
    ----------
    cases : Cases
        Per-case constants (arrays broadcast against the states).
    T : array_like
        Dimensionless time. [-]
    v : array_like
        System velocity. [m/s]
    theta : array_like
        Trajectory angle from the vertical. [rad]
    area_ratio, area_rate : array_like
        a and da/dT. [-]
    filling_time : array_like
        t_f. [s]
    inflating : bool or array_like of bool
        ``False`` in the initial phase (Eqs. 13-14: no included or apparent mass),
        ``True`` from T_0 on (Eqs. 2-3).
    masses : tuple, optional
        ``(m_i, m_a, dm/dT)`` from :func:`mass_terms`, when already known.
    open_canopy : bool, optional
        T > 1: the canopy is open, the masses stay constant.

    Returns
    -------
    Dynamics
        dv/dt [m/s^2], dtheta/dt [rad/s], force F [N], m_i, m_a [kg], Sp [m^2], and
        dm_i/dt + dm_a/dt [kg/s].

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 2, 3, 5, 13 and 14.
    """
    if masses is None:
        masses = mass_terms(
            cases, T, area_ratio, area_rate, inflating=inflating, open_canopy=open_canopy
        )
    m_i, m_a, dm_dT = masses
    terms = motion(cases, area_ratio, masses, filling_time, inflating=inflating)
    cos_theta = np.cos(theta)
    dv_dt = terms.acceleration(v, cos_theta)
    if cases.all_fixed:
        dtheta_dt = np.zeros_like(dv_dt)
    else:
        dtheta_dt = terms.turn_rate(v, np.sin(theta))
        if not cases.all_free:
            dtheta_dt = np.where(cases.free, dtheta_dt, 0.0)
    drag_load = 0.5 * cases.air_density * v * v * cases.load_drag_area
    force = cases.suspended_mass * (cases.gravity * cos_theta - dv_dt) - drag_load
    sp = area_ratio * cases.max_projected_area
    return Dynamics(dv_dt, dtheta_dt, force, m_i, m_a, sp, dm_dT / filling_time)


def continuity_rate(cases: Cases, diameter, inflow_ratio, v, *, hold: bool = False):
    """dDp/dt from continuity, S_in(Dp) phi v / (dV/dDp) (Eqs. 4, 6, 11).

    Parameters
    ----------
    cases : Cases
        Per-case constants.
    diameter : array_like
        Projected diameter Dp; the canopy model is evaluated at min(Dp, Dp_max). [m]
    inflow_ratio : array_like
        phi(T). [-]
    v : array_like
        System velocity. [m/s]
    hold : bool, optional
        ``False`` (the model): the rate is zero once Dp >= Dp_max, the canopy
        stays open. ``True``: keep the rate at Dp_max beyond it, a continuous
        continuation used to locate the time Dp first reaches Dp_max.

    Returns
    -------
    tuple of numpy.ndarray
        ``(Dp used [m], dDp/dt [m/s])``.

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 4, 6 and 11.
    """
    dp_max = cases.geometry.max_projected_diameter
    dp = np.minimum(diameter, dp_max)
    inlet_area, dvolume = cases.geometry.inflow_terms(dp)
    rate = inlet_area * inflow_ratio * v / dvolume
    if not hold:
        rate = np.where(diameter >= dp_max, 0.0, rate)
    return dp, rate


def continuity_area(cases: Cases, diameter, inflow_ratio, v, filling_time):
    """Area ratio and rates of a continuity-driven canopy (Eqs. 4, 6, 11).

    The continuity rate is held at its Dp_max value beyond Dp_max (``hold``), as
    while t_f is iterated: see :func:`continuity_rate`.

    Parameters
    ----------
    cases : Cases
        Per-case constants.
    diameter : array_like
        The state Dp. [m]
    inflow_ratio : array_like
        phi(T). [-]
    v : array_like
        Velocity driving the inflow (the system's, or the canopy's). [m/s]
    filling_time : array_like
        t_f. [s]

    Returns
    -------
    tuple of numpy.ndarray
        ``(a [-], da/dT [-], dDp/dT [m])``.
    """
    dp_max = cases.geometry.max_projected_diameter
    dp, rate = continuity_rate(cases, diameter, inflow_ratio, v, hold=True)
    area_rate = 2 * dp / dp_max**2 * rate * filling_time
    return (dp / dp_max) ** 2, area_rate, rate * filling_time
