"""System velocity from the measured force: the impulse equation (Eq. 7).

The paper's form (``paper_eq7``)::

    v(T) = v_s - (t_f / m_l) integral_0^T F dT                        (Eq. 7)

with the force fit's exact antiderivative. The default keeps the terms the forward
model has, so that extraction and forward model are inverses: the load's equation
of motion m_l dv/dt = m_l g cos(theta) - F - D_l, integrated together with the
trajectory angle (Eq. 14 below T_0, Eq. 3 above it, with m_T from the measured area
function). For a large canopy deployed horizontally with a fill of several seconds,
gravity adds over 100 ft/s, which the paper's form misses.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from parashock.conditions import Conditions
from parashock.exceptions import ExtractionError, OptionsError
from parashock.options import VELOCITY_METHODS, ModelOptions
from parashock.physics.dynamics import Cases, initial_phase_end, mass_terms

__all__ = ["VelocityHistory", "impulse_velocity", "reference_load_velocity"]


@dataclass
class VelocityHistory:
    """System velocity and trajectory angle on a grid of T.

    Attributes
    ----------
    T : numpy.ndarray
        Dimensionless time. [-]
    velocity : numpy.ndarray
        v(T). [m/s]
    trajectory_angle : numpy.ndarray
        theta(T) (constant for ``paper_eq7``). [rad]
    method : str
        ``"load_equation"`` or ``"paper_eq7"``.
    """

    T: np.ndarray
    velocity: np.ndarray
    trajectory_angle: np.ndarray
    method: str


def impulse_velocity(
    T,
    force_fit,
    conditions: Conditions,
    *,
    filling_time: float | None = None,
    method: str = "load_equation",
    area=None,
    options: ModelOptions | None = None,
    step: float | None = None,
    rtol: float | None = None,
) -> VelocityHistory:
    """System velocity from the fitted force, Eq. 7 or the load's equation of motion.

    Parameters
    ----------
    T : array_like
        Grid of dimensionless time, increasing from 0. [-]
    force_fit : callable
        F(T) [N]; for ``paper_eq7`` it must have ``impulse(T)`` (the exact
        integral from 0), as :class:`~parashock.extraction.forcefit.ForceFit` has.
    conditions : Conditions
        The test conditions (v_s, m_l, m_p, theta_0, load drag area...).
    filling_time : float, optional
        t_f (default: the conditions' measured value). [s]
    method : {"load_equation", "paper_eq7"}, optional
        The default integrates m_l dv/dt = m_l g cos(theta) - F - D_l with theta
        (Eqs. 3 and 14); ``paper_eq7`` is v = v_s - (t_f/m_l) int F dT.
    area : tuple of callables, optional
        ``(a(T), da/dT(T))``, the measured area function, for m_T in Eq. 3. Without
        it the trajectory angle follows Eq. 14 throughout.
    options : ModelOptions, optional
        Gravity, apparent-mass model and T_0 rule.
    step : float, optional
        Longest T-step of the load equation's RK4 integration (default
        :data:`LOAD_STEP`). [-]
    rtol : float, optional
        Deprecated and ignored: the tolerance of the adaptive integration the RK4
        steps replaced (:func:`reference_load_velocity` has it).

    Returns
    -------
    VelocityHistory

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eq. 7.
    """
    options = options or ModelOptions()
    grid = np.asarray(T, dtype=float)
    if not (grid.ndim == 1 and grid.size and grid[0] == 0 and np.all(np.diff(grid) >= 0)):
        raise OptionsError("T: expected a grid of dimensionless time increasing from 0")
    if rtol is not None:
        warnings.warn(
            "impulse_velocity: rtol is ignored (the load's equation takes fixed RK4 "
            "steps, set by step)",
            DeprecationWarning,
            stacklevel=2,
        )
    step = LOAD_STEP if step is None else step
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise OptionsError(f"step: expected a positive T-step, found {step!r}")
    tf = conditions.filling_time if filling_time is None else filling_time
    if tf is None:
        raise ExtractionError("the velocity from the impulse needs the filling time t_f")
    if method == "paper_eq7":
        return _paper_eq7_velocity(grid, force_fit, conditions, tf)
    if method != "load_equation":
        raise OptionsError(f"method: expected one of {VELOCITY_METHODS}, found {method!r}")
    return _integrate_load_equation(grid, force_fit, conditions, tf, area, options, step)


def _paper_eq7_velocity(grid, force_fit, conditions, tf) -> VelocityHistory:
    """Eq. 7: v = v_s - (t_f/m_l) int_0^T F dT, the fit's exact antiderivative."""
    v = conditions.snatch_velocity - tf / conditions.suspended_mass * force_fit.impulse(
        grid
    )
    theta = np.full(grid.shape, conditions.trajectory_angle)
    return VelocityHistory(grid, v, theta, "paper_eq7")


LOAD_STEP = 1.0 / 8192
"""Longest T-step of the fixed RK4 integration of the load's equation. [-]

The terms that depend on T alone (the force fit, the area function and the canopy
masses) are evaluated at every step's start, middle and end at once; the steps end
on every grid point and at T_0 and T = 1, where the trajectory-angle equation
changes. Against ``solve_ivp`` (DOP853 at rtol 1e-13) the velocity agrees to 1.3e-10
relative on the shipped records (tests/test_velocity.py: within 1e-9); the error
falls as step^4 (2.9e-8 at 1/2048, 4.2e-6 at 1/512)."""


STALL_FRACTION = 1e-6
"""The load counts as stopped below this fraction of v_s. [-]"""


@dataclass(frozen=True)
class _Load:
    """The load's constants for its equation of motion (both integrations)."""

    cases: Cases
    gravity: float  # g [m/s^2]
    initial_phase_end: float  # T_0 [-]
    system_mass: float  # m_sys [kg]
    free: bool

    @classmethod
    def of(cls, conditions, tf, options) -> _Load:
        cases = Cases.from_conditions([conditions], options)
        return cls(
            cases,
            float(cases.gravity[0]),
            float(initial_phase_end(cases, tf)[0]),
            float(cases.system_mass[0]),
            conditions.trajectory == "free",
        )


def _values(function, T) -> np.ndarray:
    """``function(T)`` as floats of T's shape (a function may return a scalar)."""
    return np.broadcast_to(np.asarray(function(T), dtype=float), T.shape)


def _turning(load: _Load, T, phase: int, area) -> np.ndarray:
    """f(T) of dtheta/dT = -t_f g f sin(theta) / v in a phase of the fill.

    f = 0 for a fixed trajectory; 1 below T_0 (phase 0, Eq. 14; throughout without
    the area function); m_sys / m_T above it, with m_T from the measured area up to
    T = 1 (phase 1, Eq. 3) and from the open canopy (a = 1) after (phase 2).
    """
    if not load.free:
        return np.zeros(T.shape)
    if area is None or phase == 0:
        return np.ones(T.shape)
    if phase == 1:
        a, rate = np.clip(_values(area[0], T), 0, 1), _values(area[1], T)
    else:
        a, rate = np.ones(T.shape), np.zeros(T.shape)
    m_i, m_a, _ = mass_terms(load.cases, T, a, rate, inflating=True)
    return load.system_mass / (load.system_mass + m_i + m_a)


def _integrate_load_equation(grid, force_fit, conditions, tf, area, options, step):
    """The load's equation m_l dv/dt = m_l g cos(theta) - F - D_l by RK4 steps.

    In T, with y = (v, theta)::

        dv/dT     = t_f (g cos(theta) - F(T)/m_l - (rho C_D S_l / 2 m_l) v^2)
        dtheta/dT = -t_f g f(T) sin(theta) / v                    (f: _turning)

    The steps, of at most ``step`` in T, end on every grid point and on T_0 and
    T = 1; each takes its phase from its middle (one-sided at those breaks).
    """
    load = _Load.of(conditions, tf, options)
    t0 = load.initial_phase_end
    end = float(grid[-1])
    nodes = np.unique(np.concatenate([grid, [b for b in (t0, 1.0) if 0 < b < end]]))
    counts = np.maximum(np.ceil(np.diff(nodes) / step).astype(int), 1)
    ends = np.concatenate([[0], np.cumsum(counts)])  # each node's step index
    h = np.repeat(np.diff(nodes) / counts, counts)
    within = np.arange(h.size) - np.repeat(ends[:-1], counts)  # index in its interval
    lo = np.repeat(nodes[:-1], counts) + h * within
    mid, hi = lo + h / 2, lo + h
    hi[ends[1:] - 1] = nodes[1:]  # each interval ends on its node exactly
    phase = np.where(mid < t0, 0, np.where(mid <= 1.0, 1, 2))
    at = np.stack([lo, mid, hi], axis=1)
    m_l = conditions.suspended_mass
    force = tf * _values(force_fit, at.ravel()).reshape(at.shape) / m_l
    turning = np.empty(at.shape)
    for p in (0, 1, 2):
        rows = phase == p
        if rows.any():
            f = _turning(load, at[rows].ravel(), p, area).reshape(-1, 3)
            turning[rows] = tf * load.gravity * f
    from parashock.extraction.loadmotion import load_steps

    v, theta, stalled = load_steps(
        float(conditions.snatch_velocity),
        float(conditions.trajectory_angle),
        h,
        force,
        turning,
        tf * load.gravity,
        tf * 0.5 * conditions.air_density * conditions.load_drag_area / m_l,
        STALL_FRACTION * conditions.snatch_velocity,
    )
    if stalled >= 0:
        where = float(hi[stalled])
        if not (np.isfinite(force[stalled]).all() and np.isfinite(turning[stalled]).all()):
            raise ExtractionError(
                f"the load's equation is not finite at T = {where:.3g}: the force fit or "
                "the area function is not finite there"
            )
        raise ExtractionError(_stall_message(where, force_fit, conditions, tf))
    on = ends[np.searchsorted(nodes, grid)]
    return VelocityHistory(grid, v[on], theta[on], "load_equation")


def reference_load_velocity(
    T,
    force_fit,
    conditions: Conditions,
    *,
    filling_time: float,
    area=None,
    options: ModelOptions | None = None,
    rtol: float = 1e-13,
) -> VelocityHistory:
    """The load equation's velocity by ``solve_ivp`` (DOP853), point by point.

    The reference that :func:`impulse_velocity`'s fixed RK4 steps are tested and
    benchmarked against: the same equation (Eqs. 3 and 14) with its right-hand side
    evaluated at one T at a time, integrated adaptively over [0, T_0], [T_0, 1] and
    [1, T_end] to ``rtol``. Parameters as :func:`impulse_velocity`'s.
    """
    options = options or ModelOptions()
    grid = np.asarray(T, dtype=float)
    c, tf = conditions, filling_time
    load = _Load.of(c, tf, options)
    g, t0 = load.gravity, load.initial_phase_end

    m_sys = load.system_mass
    q = 0.5 * c.air_density * c.load_drag_area

    # the right-hand side at one T at a time, written out on its own (not from the
    # RK4 path's vectorised terms), so that the two are independent
    def rhs(t, y, above):
        v, theta = y
        dv = g * np.cos(theta) - (float(force_fit(t)) + q * v * v) / c.suspended_mass
        factor = 1.0 if load.free else 0.0
        if above and factor and area is not None:
            a, rate = (min(float(area[0](t)), 1.0), float(area[1](t))) if t <= 1 else (1, 0)
            m_i, m_a, _ = mass_terms(load.cases, t, max(a, 0.0), rate, inflating=True)
            factor = m_sys / (m_sys + float(m_i[0]) + float(m_a[0]))
        return [tf * dv, -tf * factor * g * np.sin(theta) / v]

    def stalled(t, y, above):
        return y[0] - STALL_FRACTION * c.snatch_velocity

    stalled.terminal = True
    out = np.empty((2, grid.size))
    y = [c.snatch_velocity, c.trajectory_angle]
    end = float(grid[-1])
    breaks = sorted({0.0, *(b for b in (t0, 1.0) if 0 < b < end), end})
    for lo, hi in zip(breaks[:-1], breaks[1:], strict=True):
        sol = solve_ivp(
            rhs,
            (lo, hi),
            y,
            method="DOP853",
            rtol=rtol,
            atol=[rtol * c.snatch_velocity, rtol],
            dense_output=True,
            events=stalled,
            args=(lo >= t0,),
        )
        if sol.status == -1 or sol.t_events[0].size:
            where = sol.t_events[0][0] if sol.t_events[0].size else hi
            raise ExtractionError(_stall_message(where, force_fit, c, tf))
        inside = (grid >= lo) & (grid <= hi)
        if inside.any():
            out[:, inside] = sol.sol(grid[inside])
        y = sol.y[:, -1]
    return VelocityHistory(grid, out[0], out[1], "load_equation")


def _stall_message(where, force_fit, conditions, tf) -> str:
    """Why the load stops: the measured impulse against the load's momentum."""
    momentum = conditions.suspended_mass * conditions.snatch_velocity
    text = (
        f"the velocity from the impulse falls to zero at T = {where:.3g}: the force "
        "record, filling time and load mass do not agree"
    )
    if hasattr(force_fit, "impulse"):
        impulse = tf * float(force_fit.impulse(1.0))
        text += (
            f" (impulse of the force to t_f: {impulse:.4g} N s; load momentum "
            f"m_l v_s: {momentum:.4g} N s)"
        )
    return text
