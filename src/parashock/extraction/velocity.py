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

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from parashock.conditions import Conditions
from parashock.exceptions import ExtractionError, OptionsError
from parashock.options import VELOCITY_METHODS, ModelOptions
from parashock.physics.dynamics import Cases, initial_phase_end, mass_terms

__all__ = ["VelocityHistory", "impulse_velocity"]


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
    rtol: float = 1e-11,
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
    rtol : float, optional
        Relative tolerance of the integration.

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
    tf = conditions.filling_time if filling_time is None else filling_time
    if tf is None:
        raise ExtractionError("the velocity from the impulse needs the filling time t_f")
    if method == "paper_eq7":
        return _paper_eq7_velocity(grid, force_fit, conditions, tf)
    if method != "load_equation":
        raise OptionsError(f"method: expected one of {VELOCITY_METHODS}, found {method!r}")
    rhs = _load_equation(force_fit, conditions, tf, area, options)
    return _integrate_load_equation(rhs, grid, force_fit, conditions, tf, options, rtol)


def _paper_eq7_velocity(grid, force_fit, conditions, tf) -> VelocityHistory:
    """Eq. 7: v = v_s - (t_f/m_l) int_0^T F dT, the fit's exact antiderivative."""
    v = conditions.snatch_velocity - tf / conditions.suspended_mass * force_fit.impulse(
        grid
    )
    theta = np.full(grid.shape, conditions.trajectory_angle)
    return VelocityHistory(grid, v, theta, "paper_eq7")


def _load_equation(force_fit, conditions, tf, area, options):
    """dy/dT of (v, theta) for the load: m_l dv/dt = m_l g cos(theta) - F - D_l.

    The trajectory angle follows Eq. 14 below T_0 (or throughout without the area
    function) and Eq. 3 above it, with m_T from the measured area.
    """
    cases = Cases.from_conditions([conditions], options)
    g = float(cases.gravity[0])
    t0 = float(initial_phase_end(cases, tf)[0])
    m_l = conditions.suspended_mass
    m_sys = float(cases.system_mass[0])
    q_load = 0.5 * conditions.air_density * conditions.load_drag_area
    free = conditions.trajectory == "free"

    def rhs(t, y):
        v, theta = y
        dv = g * np.cos(theta) - (force_fit(t) + q_load * v * v) / m_l
        if not free:
            dtheta = 0.0
        elif area is None or t < t0:
            dtheta = -g * np.sin(theta) / v
        else:
            a = min(float(area[0](t)), 1.0) if t <= 1 else 1.0
            rate = float(area[1](t)) if t <= 1 else 0.0
            m_i, m_a, _ = mass_terms(cases, t, max(a, 0.0), rate, inflating=True)
            m_total = m_sys + float(m_i[0]) + float(m_a[0])
            dtheta = -m_sys * g * np.sin(theta) / (m_total * v)
        return [tf * float(dv), tf * float(dtheta)]

    rhs.initial_phase_end = t0
    return rhs


def _integrate_load_equation(rhs, grid, force_fit, conditions, tf, options, rtol):
    """Integrate the load's equation piecewise over [0, T_0], [T_0, 1], [1, T_end]."""

    def stalled(t, y):
        return y[0] - 1e-6 * conditions.snatch_velocity

    stalled.terminal = True
    span = (0.0, float(grid[-1]))
    inner = (b for b in (rhs.initial_phase_end, 1.0) if 0 < b < span[1])
    breaks = sorted({0.0, *inner, span[1]})
    v_out = np.empty(grid.shape)
    th_out = np.empty(grid.shape)
    y = [conditions.snatch_velocity, conditions.trajectory_angle]
    for lo, hi in zip(breaks[:-1], breaks[1:], strict=True):
        sol = solve_ivp(
            rhs,
            (lo, hi),
            y,
            method="DOP853",
            rtol=rtol,
            atol=[rtol * conditions.snatch_velocity, rtol],
            dense_output=True,
            events=stalled,
        )
        if sol.status == -1 or sol.t_events[0].size:
            where = sol.t_events[0][0] if sol.t_events[0].size else hi
            raise ExtractionError(_stall_message(where, force_fit, conditions, tf))
        inside = (grid >= lo) & (grid <= hi)
        states = sol.sol(grid[inside])
        v_out[inside], th_out[inside] = states[0], states[1]
        y = sol.y[:, -1]
    return VelocityHistory(grid, v_out, th_out, "load_equation")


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
