"""The net inflow function from the canopy's rate of growth (Eqs. 6, 11, 12).

Continuity, dV/dt = S_in v_in* (Eq. 6), gives the net inflow velocity (inflow through
the skirt minus outflow through the porous cloth and the vent)::

    v_in*   = (V_max / (t_f S0)) (S0 / S_in) d(V/V_max)/dT                (Eq. 11)
    v_in*/v = (V_max / (v_s t_f S0)) (S_in/S0)^-1 (v/v_s)^-1 d(V/V_max)/dT (Eq. 12)

Near T = 0 the inlet area vanishes and phi is ill-conditioned; at T = 0 the air
streams in undecelerated, phi = 1. :func:`blend_initial` replaces phi below T_b by
the quadratic from phi(0) = 1 that meets the extracted curve in value and slope at
T_b, as the paper draws its dashed curve (Fig. 5).
"""

from __future__ import annotations

import numpy as np

__all__ = ["inflow_velocity", "inflow_ratio", "blend_initial"]


def inflow_velocity(volume_rate, inlet_area_ratio, max_volume, nominal_area, filling_time):
    """Net inflow velocity v_in*, Eq. 11.

    Parameters
    ----------
    volume_rate : array_like
        d(V/V_max)/dT. [-]
    inlet_area_ratio : array_like
        S_in / S0. [-]
    max_volume : float
        V_max. [m^3]
    nominal_area : float
        S0. [m^2]
    filling_time : float
        t_f. [s]

    Returns
    -------
    numpy.ndarray
        v_in* (NaN where S_in = 0). [m/s]
    """
    s_in = np.asarray(inlet_area_ratio, dtype=float)
    rate = np.asarray(volume_rate, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = max_volume / (filling_time * nominal_area) * rate / s_in
    return np.where(s_in > 0, v, np.nan)


def inflow_ratio(
    volume_rate,
    inlet_area_ratio,
    velocity_ratio,
    max_volume,
    nominal_area,
    snatch_velocity,
    filling_time,
):
    """Inflow function phi = v_in*/v, Eq. 12.

    Parameters
    ----------
    volume_rate : array_like
        d(V/V_max)/dT. [-]
    inlet_area_ratio : array_like
        S_in / S0. [-]
    velocity_ratio : array_like
        v / v_s. [-]
    max_volume : float
        V_max. [m^3]
    nominal_area : float
        S0. [m^2]
    snatch_velocity : float
        v_s. [m/s]
    filling_time : float
        t_f. [s]

    Returns
    -------
    numpy.ndarray
        phi (NaN where S_in = 0). [-]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 11-12.
    """
    v_in = inflow_velocity(
        volume_rate, inlet_area_ratio, max_volume, nominal_area, filling_time
    )
    return v_in / (snatch_velocity * np.asarray(velocity_ratio, dtype=float))


def blend_initial(T, phi, T_b: float, slope: float, value: float, phi0: float = 1.0):
    """Replace phi below T_b by the quadratic from phi(0) = phi0 meeting the curve at T_b.

    The quadratic q(T) = phi0 + b T + c T^2 has q(T_b) = ``value`` and
    q'(T_b) = ``slope``, the extracted curve's value and slope at T_b.

    Parameters
    ----------
    T : array_like
        Grid. [-]
    phi : array_like
        Extracted inflow function on the grid. [-]
    T_b : float
        End of the blend. [-]
    slope, value : float
        Slope and value of the extracted curve at T_b.
    phi0 : float, optional
        phi(0), 1 for undecelerated inflow. [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(phi blended, mask of the replaced points)``.
    """
    t = np.asarray(T, dtype=float)
    out = np.array(phi, dtype=float)
    if T_b <= 0:
        return out, np.zeros(t.shape, dtype=bool)
    c = (phi0 + slope * T_b - value) / T_b**2
    b = slope - 2 * c * T_b
    mask = t < T_b
    out[mask] = phi0 + b * t[mask] + c * t[mask] ** 2
    return out, mask
