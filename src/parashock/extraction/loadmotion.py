"""The load's equation of motion in fixed RK4 steps, compiled (numba).

:func:`parashock.extraction.velocity.impulse_velocity` evaluates the terms that
depend on T alone at every step's start, middle and end; this loop adds the state's
own terms. One record's integration takes some thousand steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["load_steps"]


@njit(cache=True, error_model="numpy")
def _rates(v, theta, gravity, force, drag, turning):
    """(dv/dT, dtheta/dT) of the load's equation with its T-terms given."""
    return (
        gravity * math.cos(theta) - force - drag * v * v,
        -turning * math.sin(theta) / v,
    )


@njit(cache=True, error_model="numpy")
def load_steps(v0, theta0, h, force, turning, gravity, drag, stall):
    """Classic RK4 over the steps ``h`` of the load's equation (module docstring).

    Parameters
    ----------
    v0, theta0 : float
        v [m/s] and theta [rad] at the first step's start.
    h : numpy.ndarray
        The steps in T. [-]
    force, turning : numpy.ndarray
        (steps, 3): t_f F/m_l [m/s] and t_f g f [m/s] at each step's start, middle
        and end.
    gravity, drag : float
        t_f g [m/s] and t_f rho C_D S_l / (2 m_l) [-].
    stall : float
        The speed below which the load counts as stopped. [m/s]

    Returns
    -------
    tuple
        v and theta at the steps' ends (the start first), and the index of the step
        the load stops in (-1 when it does not).
    """
    n = h.size
    v = np.empty(n + 1)
    theta = np.empty(n + 1)
    v[0], theta[0] = v0, theta0
    for k in range(n):
        dt, f, w = h[k], force[k], turning[k]
        a_v, a_t = _rates(v[k], theta[k], gravity, f[0], drag, w[0])
        b_v, b_t = _rates(
            v[k] + 0.5 * dt * a_v, theta[k] + 0.5 * dt * a_t, gravity, f[1], drag, w[1]
        )
        c_v, c_t = _rates(
            v[k] + 0.5 * dt * b_v, theta[k] + 0.5 * dt * b_t, gravity, f[1], drag, w[1]
        )
        d_v, d_t = _rates(v[k] + dt * c_v, theta[k] + dt * c_t, gravity, f[2], drag, w[2])
        v[k + 1] = v[k] + dt / 6 * (a_v + 2 * b_v + 2 * c_v + d_v)
        theta[k + 1] = theta[k] + dt / 6 * (a_t + 2 * b_t + 2 * c_t + d_t)
        if not v[k + 1] > stall or not math.isfinite(theta[k + 1]):
            return v, theta, k
    return v, theta, -1
