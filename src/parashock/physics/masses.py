"""Included and apparent air masses of the inflating canopy (Eqs. 15-19).

With the area ratio a = Sp / Sp_max = (Dp / Dp_max)^2:

    m_i = rho V_max (Dp/Dp_max)^3 = rho V_max a^(3/2)                  (Eq. 16)
    m_a = (3/8) m_i (Dp/Dp_max)^2  = (3/8) rho V_max a^(5/2)            (Eq. 19)

Eq. 19 with the instantaneous m_i is the default (``"instantaneous"``); the
full-inflation reading ``m_a = (3/8) rho V_max a`` (``"full"``) and Eq. 17,
``m_a = 0.25 T pi rho (Dp/2)^3`` (``"linear"``), are selectable, and ``"none"``
(no apparent mass, as in Pflanz's method). Beyond T = 1 the canopy is fully open:
a = 1 and the masses stay constant.
"""

from __future__ import annotations

import numpy as np

from parashock.exceptions import OptionsError

__all__ = [
    "APPARENT_MASS_MODELS",
    "APPARENT_MASS_FUNCTIONS",
    "included_mass",
    "included_mass_eq16",
    "apparent_mass",
    "apparent_mass_eq17",
    "apparent_mass_eq19_full",
    "apparent_mass_eq19_instantaneous",
    "apparent_mass_none",
    "added_masses",
]


def included_mass(area_ratio, air_density, max_volume):
    """Included (stagnant) air mass, Eq. 16 (Eq. 15 at a = 1).

    Parameters
    ----------
    area_ratio : float or array_like
        a = Sp / Sp_max. [-]
    air_density : float or array_like
        rho. [kg/m^3]
    max_volume : float or array_like
        V_max = pi Dp_max^3 / 12. [m^3]

    Returns
    -------
    float or numpy.ndarray
        m_i. [kg]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 15-16.
    """
    a = np.asarray(area_ratio, dtype=float)
    return air_density * max_volume * a**1.5


def apparent_mass(
    area_ratio,
    air_density,
    max_volume,
    model: str = "instantaneous",
    dimensionless_time=None,
):
    """Apparent (added) mass of the external flow, Eq. 19 (default), Eq. 18 or Eq. 17.

    Parameters
    ----------
    area_ratio : float or array_like
        a = Sp / Sp_max. [-]
    air_density : float or array_like
        rho. [kg/m^3]
    max_volume : float or array_like
        V_max. [m^3]
    model : {"instantaneous", "full", "linear"}, optional
        ``"instantaneous"``: (3/8) m_i (Dp/Dp_max)^2 with m_i of Eq. 16;
        ``"full"``: (3/8) rho V_max a; ``"linear"``: Eq. 17, 0.25 T pi rho (Dp/2)^3.
    dimensionless_time : float or array_like, optional
        T = t / t_f, needed by ``"linear"`` (taken as at most 1). [-]

    Returns
    -------
    float or numpy.ndarray
        m_a. [kg]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 17-19.
    """
    return added_masses(
        area_ratio, 0.0, air_density, max_volume, model, dimensionless_time
    )[1]


def included_mass_eq16(area_ratio, area_rate, air_density, max_volume):
    """Included air mass and its T-rate, Eq. 16: m_i = rho V_max a^(3/2).

    Parameters
    ----------
    area_ratio, area_rate : array_like
        a and da/dT. [-]
    air_density, max_volume : array_like
        rho [kg/m^3] and V_max [m^3].

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_i, dm_i/dT)``. [kg]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eq. 16.
    """
    scale = air_density * max_volume
    root = np.sqrt(area_ratio)
    return scale * area_ratio * root, 1.5 * scale * root * area_rate


def apparent_mass_eq19_instantaneous(area_ratio, area_rate, scale, dimensionless_time):
    """Apparent mass of Eq. 19 with the instantaneous m_i of Eq. 16 (the default).

    m_a = (3/8) m_i (Dp/Dp_max)^2 = (3/8) rho V_max a^(5/2).

    Parameters
    ----------
    area_ratio, area_rate : array_like
        a and da/dT. [-]
    scale : array_like
        rho V_max. [kg]
    dimensionless_time : array_like or None
        T (not used). [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_a, dm_a/dT)``. [kg]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eq. 19.
    """
    root = np.sqrt(area_ratio)
    m_a = 0.375 * scale * area_ratio * area_ratio * root
    return m_a, 0.375 * 2.5 * scale * area_ratio * root * area_rate


def apparent_mass_eq19_full(area_ratio, area_rate, scale, dimensionless_time):
    """Apparent mass of Eq. 19 with the full-inflation m_i = rho V_max.

    m_a = (3/8) rho V_max (Dp/Dp_max)^2 = (3/8) rho V_max a.

    Parameters
    ----------
    area_ratio, area_rate : array_like
        a and da/dT. [-]
    scale : array_like
        rho V_max. [kg]
    dimensionless_time : array_like or None
        T (not used). [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_a, dm_a/dT)``. [kg]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eq. 19.
    """
    return 0.375 * scale * area_ratio, 0.375 * scale * area_rate


def apparent_mass_eq17(area_ratio, area_rate, scale, dimensionless_time):
    """Apparent mass growing linearly in time, Eq. 17: m_a = 0.25 T pi rho (Dp/2)^3.

    With Dp^3 = Dp_max^3 a^(3/2) and pi Dp_max^3 = 12 V_max, m_a = (3/8) T rho V_max
    a^(3/2). T is held at 1 beyond T = 1, where the open canopy's rate is zero (at
    T = 1 itself the left limit).

    Parameters
    ----------
    area_ratio, area_rate : array_like
        a and da/dT. [-]
    scale : array_like
        rho V_max. [kg]
    dimensionless_time : array_like
        T. [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_a, dm_a/dT)``. [kg]

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eq. 17.
    """
    if dimensionless_time is None:
        raise OptionsError("the 'linear' apparent mass (Eq. 17) needs the time T")
    t = np.asarray(dimensionless_time, dtype=float)
    growing = t <= 1.0
    t = np.minimum(t, 1.0)
    root = np.sqrt(area_ratio)
    k = 0.25 * 12 / 8 * scale
    m_a = k * t * area_ratio * root
    dm_a = k * (np.where(growing, area_ratio * root, 0.0) + t * 1.5 * root * area_rate)
    return m_a, dm_a


def apparent_mass_none(area_ratio, area_rate, scale, dimensionless_time):
    """No apparent mass, m_a = 0: the classic methods' assumption (Pflanz).

    Parameters
    ----------
    area_ratio, area_rate : array_like
        a and da/dT. [-]
    scale : array_like
        rho V_max. [kg]
    dimensionless_time : array_like or None
        T (not used). [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(0, 0)``. [kg]
    """
    zero = np.zeros(np.broadcast(area_ratio, scale).shape)
    return zero, zero


APPARENT_MASS_FUNCTIONS = {
    "instantaneous": apparent_mass_eq19_instantaneous,
    "full": apparent_mass_eq19_full,
    "linear": apparent_mass_eq17,
    "none": apparent_mass_none,
}
"""The apparent-mass models by name: ``f(a, da/dT, rho V_max, T) -> (m_a, dm_a/dT)``."""

APPARENT_MASS_MODELS = tuple(APPARENT_MASS_FUNCTIONS)
"""Names of the apparent-mass models (``ModelOptions.apparent_mass``)."""


def added_masses(
    area_ratio,
    area_rate,
    air_density,
    max_volume,
    model: str = "instantaneous",
    dimensionless_time=None,
):
    """Included and apparent masses and their derivatives in T (Eqs. 16, 17-19).

    Parameters
    ----------
    area_ratio : float or array_like
        a. [-]
    area_rate : float or array_like
        da/dT. [-]
    air_density, max_volume : float or array_like
        rho [kg/m^3] and V_max [m^3].
    model : {"instantaneous", "full", "linear"}, optional
        Apparent-mass model, a key of :data:`APPARENT_MASS_FUNCTIONS`.
    dimensionless_time : float or array_like, optional
        T, for ``"linear"`` (held at 1 beyond T = 1). [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_i, m_a, dm_i/dT, dm_a/dT)`` in [kg].

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 16-19.
    """
    try:
        apparent = APPARENT_MASS_FUNCTIONS[model]
    except KeyError:
        raise OptionsError(
            f"unknown apparent-mass model '{model}', expected one of "
            f"{', '.join(APPARENT_MASS_MODELS)}"
        ) from None
    a = np.asarray(area_ratio, dtype=float)
    rate = np.asarray(area_rate, dtype=float)
    m_i, dm_i = included_mass_eq16(a, rate, air_density, max_volume)
    m_a, dm_a = apparent(a, rate, air_density * max_volume, dimensionless_time)
    return m_i, m_a, dm_i, dm_a
