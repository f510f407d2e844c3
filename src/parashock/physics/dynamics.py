"""The physics of the forward model, shared by the reference and the batch solver.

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
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, GeometryDomainError
from parashock.options import ModelOptions
from parashock.physics.geometry import CanopyGeometry, get_cap
from parashock.physics.masses import added_masses
from parashock.units import STANDARD_GRAVITY

__all__ = [
    "INITIAL",
    "INFLATION",
    "OPEN",
    "Cases",
    "Dynamics",
    "Motion",
    "motion",
    "dynamics",
    "mass_terms",
    "continuity_rate",
    "initial_phase_end",
    "imposed_filling_times",
    "measured_filling_times",
    "continuity_area",
    "filling_start",
    "knacke_filling_time",
    "case_label",
    "MAX_INITIAL_PHASE_END",
    "KNACKE_FILLING_DISTANCE",
]

INITIAL, INFLATION, OPEN = "initial", "inflation", "open"
"""The phases of the model, each a segment of the integration: the initial phase
(0 <= T < T_0, Eqs. 13-14), inflation (T_0 <= T <= 1, Eqs. 2-3) and the open canopy
(T > 1: a = 1, constant masses)."""

MAX_INITIAL_PHASE_END = 0.95
"""Cap of the ``transit`` T_0 while t_f is iterated (see :func:`initial_phase_end`)."""

KNACKE_FILLING_DISTANCE = 8.0
"""Knacke's filling distance n = t_f v_s / D0 of solid flat circular canopies. [-]"""


def knacke_filling_time(nominal_diameter, snatch_velocity):
    """A first estimate of the filling time, t_f = n D0 / v_s with Knacke's n = 8.

    Parameters
    ----------
    nominal_diameter : float or array_like
        D0. [m]
    snatch_velocity : float or array_like
        v_s. [m/s]

    Returns
    -------
    float or numpy.ndarray
        t_f. [s]
    """
    return KNACKE_FILLING_DISTANCE * np.asarray(nominal_diameter) / snatch_velocity


def case_label(conditions: Conditions) -> str:
    """``"D0 = 8.534 m, m_l = 199.1 kg, v_s = 68.58 m/s"``: a case named in messages."""
    c = conditions
    return (
        f"D0 = {c.nominal_diameter:.4g} m, m_l = {c.suspended_mass:.4g} kg, "
        f"v_s = {c.snatch_velocity:.4g} m/s"
    )


def measured_filling_times(conditions) -> np.ndarray:
    """The cases' measured filling times, NaN where a case has none. [s]"""
    return np.array(
        [np.nan if c.filling_time is None else c.filling_time for c in conditions],
        dtype=float,
    )


@dataclass
class Cases:
    """Per-case constants of the forward model, as arrays of shape ``(n,)``.

    Built from a list of :class:`~parashock.conditions.Conditions` and the model
    options; every attribute is SI.
    """

    n: int
    suspended_mass: np.ndarray
    parachute_mass: np.ndarray
    air_density: np.ndarray
    snatch_velocity: np.ndarray
    nominal_diameter: np.ndarray
    drag_coefficient: np.ndarray
    load_drag_area: np.ndarray
    trajectory_angle: np.ndarray
    free: np.ndarray
    gravity: np.ndarray
    geometry: CanopyGeometry
    measured_filling_time: np.ndarray
    options: ModelOptions

    @classmethod
    def from_conditions(cls, conditions, options: ModelOptions) -> Cases:
        """Gather the constants of many cases (a list of Conditions)."""
        if isinstance(conditions, Conditions):
            conditions = [conditions]
        conditions = list(conditions)
        if not conditions:
            raise ConditionsError("expected at least one case, found none")
        for i, c in enumerate(conditions):
            if not isinstance(c, Conditions):
                raise ConditionsError(
                    f"expected Conditions, found {type(c).__name__}", field=f"case {i}"
                )

        def arr(name):
            return np.array([getattr(c, name) for c in conditions], dtype=float)

        cap = get_cap(options.cap)
        full = np.array(
            [
                cap.full_area_ratio
                if c.full_open_area_ratio is None
                else c.full_open_area_ratio
                for c in conditions
            ],
            dtype=float,
        )
        try:
            geometry = CanopyGeometry(
                arr("nominal_diameter"), arr("line_length"), cap=cap, full_area_ratio=full
            )
        except GeometryDomainError as exc:
            raise ConditionsError(exc.message, field="full_open_area") from None
        return cls(
            n=len(conditions),
            suspended_mass=arr("suspended_mass"),
            parachute_mass=arr("parachute_mass"),
            air_density=arr("air_density"),
            snatch_velocity=arr("snatch_velocity"),
            nominal_diameter=arr("nominal_diameter"),
            drag_coefficient=arr("drag_coefficient"),
            load_drag_area=arr("load_drag_area"),
            trajectory_angle=arr("trajectory_angle"),
            free=np.array([c.trajectory == "free" for c in conditions]),
            gravity=np.full(len(conditions), STANDARD_GRAVITY if options.gravity else 0.0),
            geometry=geometry,
            measured_filling_time=measured_filling_times(conditions),
            options=options,
        )

    def take(self, index) -> Cases:
        """The subset of cases at ``index`` (an integer array or a boolean mask)."""
        index = np.asarray(index)
        if index.dtype == bool:
            index = np.flatnonzero(index)
        geometry = CanopyGeometry(
            self.geometry.nominal_diameter[index],
            self.geometry.line_length[index],
            cap=self.geometry.cap,
            full_area_ratio=np.broadcast_to(
                self.geometry.full_area_ratio, self.geometry.nominal_diameter.shape
            )[index],
        )
        values = {
            name: getattr(self, name)[index]
            for name in (
                "suspended_mass",
                "parachute_mass",
                "air_density",
                "snatch_velocity",
                "nominal_diameter",
                "drag_coefficient",
                "load_drag_area",
                "trajectory_angle",
                "free",
                "gravity",
                "measured_filling_time",
            )
        }
        return Cases(n=len(index), geometry=geometry, options=self.options, **values)

    @cached_property
    def all_free(self) -> bool:
        """Whether every case has a free trajectory."""
        return bool(np.all(self.free))

    @cached_property
    def all_fixed(self) -> bool:
        """Whether every case has a fixed (guided) trajectory."""
        return not bool(np.any(self.free))

    @cached_property
    def system_mass(self) -> np.ndarray:
        """m_l + m_p. [kg]"""
        return self.suspended_mass + self.parachute_mass

    @cached_property
    def max_projected_area(self) -> np.ndarray:
        """Sp_max. [m^2]"""
        return self.geometry.max_projected_area

    @cached_property
    def max_volume(self) -> np.ndarray:
        """V_max. [m^3]"""
        return self.geometry.max_volume

    def reference_force(self) -> np.ndarray:
        """0.5 rho v_s^2 C_Dp Sp_max, the steady drag at snatch velocity. [N]"""
        return (
            0.5
            * self.air_density
            * self.snatch_velocity**2
            * self.drag_coefficient
            * self.max_projected_area
        )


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


def filling_start(cases: Cases, initial_area, max_area):
    """The state the filling starts from, and the volume it must fill.

    ``continuity``: the projected diameter Dp(0) (the option ``initial_diameter``,
    or Dp_max sqrt(a(0))), which must lie in (0, Dp_max). ``prescribed_area``: the
    continuity integral starts at 0; the area function must stay in the canopy
    model's domain, and the volume gained is V(Dp_max) - V(Dp(0)).

    Parameters
    ----------
    cases : Cases
        Per-case constants.
    initial_area : array_like
        a(0) per case. [-]
    max_area : array_like
        Largest a(T) of the table per case. [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(z0, volume_gain)``: Dp(0) [m] or zeros, and the volume [m^3] (``None``
        in ``continuity`` mode).
    """
    geometry = cases.geometry
    dp_max = geometry.max_projected_diameter
    if cases.options.mode == "continuity":
        if cases.options.initial_diameter is not None:
            dp0 = np.full(cases.n, float(cases.options.initial_diameter))
        else:
            dp0 = geometry.projected_diameter(initial_area) * np.ones(cases.n)
        outside = ~((dp0 > 0) & (dp0 < dp_max))
        if np.any(outside):
            k = int(np.flatnonzero(outside)[0])
            which = f"case {k}: " if cases.n > 1 else ""
            raise ConditionsError(
                f"{which}expected 0 < Dp(0) < Dp_max = {dp_max[k]:.6g} m, found "
                f"{dp0[k]:.6g} m",
                field="initial_diameter",
            )
        return dp0, None
    geometry.check(geometry.projected_diameter(max_area))
    start = geometry.volume(geometry.projected_diameter(initial_area))
    gain = geometry.volume(dp_max) - start
    return np.zeros(cases.n), gain


def initial_phase_end(cases: Cases, filling_time) -> np.ndarray:
    """T_0, the end of the initial phase: fixed, or D0 / (2 v_s t_f) (``transit``).

    The ``transit`` value is capped at :data:`MAX_INITIAL_PHASE_END` so that the
    inflation phase never vanishes while t_f is being iterated; solvers refuse a
    converged case whose T_0 reaches the cap.
    """
    options = cases.options
    if options.initial_phase == "fixed":
        return np.full(cases.n, options.initial_phase_end)
    t0 = cases.nominal_diameter / (2 * cases.snatch_velocity * np.asarray(filling_time))
    return np.minimum(t0, MAX_INITIAL_PHASE_END)


def imposed_filling_times(filling_time, conditions, options: ModelOptions):
    """The filling times a caller imposes, per case, or ``None`` for continuity's.

    Parameters
    ----------
    filling_time : None, "measured" or float or array_like
        ``None``: t_f from continuity. ``"measured"``: each case's own. Numbers:
        imposed [s] (not in ``continuity`` mode, where t_f is the time Dp reaches
        Dp_max).
    conditions : sequence of Conditions
        The cases.
    options : ModelOptions
        The model options (their mode).

    Returns
    -------
    numpy.ndarray or None
        Imposed t_f per case. [s]
    """
    if filling_time is None:
        return None
    if options.mode == "continuity":
        raise ConditionsError(
            "continuity mode determines t_f itself (the time Dp reaches Dp_max); "
            "expected filling_time=None",
            field="filling_time",
        )
    n = len(conditions)
    if isinstance(filling_time, str):
        if filling_time != "measured":
            raise ConditionsError(
                f"expected None, 'measured' or numbers, found {filling_time!r}",
                field="filling_time",
            )
        imposed = measured_filling_times(conditions)
        missing = np.flatnonzero(~np.isfinite(imposed))
        if missing.size:
            raise ConditionsError(
                f"case {missing[0]}: expected a measured filling time, found none",
                field="filling_time",
            )
        return imposed
    imposed = np.broadcast_to(np.asarray(filling_time, dtype=float), (n,)).copy()
    if not np.all(imposed > 0):
        raise ConditionsError(
            f"expected filling times > 0 s, found {imposed.min():g} s", field="filling_time"
        )
    return imposed
