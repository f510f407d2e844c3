"""Included and apparent air masses of the inflating canopy (Eqs. 15-19).

With the area ratio a = Sp / Sp_max = (Dp / Dp_max)^2:

    m_i = rho V_max (Dp/Dp_max)^3 = rho V_max a^(3/2)                  (Eq. 16)
    m_a = (3/8) m_i (Dp/Dp_max)^2  = (3/8) rho V_max a^(5/2)            (Eq. 19)

Eq. 19 with the instantaneous m_i is the default (``"instantaneous"``); the
full-inflation reading ``m_a = (3/8) rho V_max a`` (``"full"``) and Eq. 17,
``m_a = 0.25 T pi rho (Dp/2)^3`` (``"linear"``), are selectable. Beyond T = 1 the
canopy is fully open: a = 1 and the masses stay constant.
"""

from __future__ import annotations

import numpy as np

__all__ = ["APPARENT_MASS_MODELS", "included_mass", "apparent_mass", "added_masses"]

APPARENT_MASS_MODELS = ("instantaneous", "full", "linear")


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
    """
    return added_masses(
        area_ratio, 0.0, air_density, max_volume, model, dimensionless_time
    )[1]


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
        Apparent-mass model (see :func:`apparent_mass`).
    dimensionless_time : float or array_like, optional
        T, for ``"linear"`` (held at 1 beyond T = 1). [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(m_i, m_a, dm_i/dT, dm_a/dT)`` in [kg].
    """
    a = np.asarray(area_ratio, dtype=float)
    rate = np.asarray(area_rate, dtype=float)
    scale = air_density * max_volume
    root = np.sqrt(a)
    m_i = scale * a * root
    dm_i = 1.5 * scale * root * rate
    if model == "instantaneous":
        m_a = 0.375 * scale * a * a * root
        dm_a = 0.375 * 2.5 * scale * a * root * rate
    elif model == "full":
        m_a = 0.375 * scale * a
        dm_a = 0.375 * scale * rate
    elif model == "linear":
        if dimensionless_time is None:
            raise ValueError("the 'linear' apparent mass (Eq. 17) needs the time T")
        t = np.asarray(dimensionless_time, dtype=float)
        growing = t <= 1.0  # at T = 1 the left limit; the open canopy's rate is 0
        t = np.minimum(t, 1.0)
        # 0.25 T pi rho (Dp/2)^3 with Dp^3 = Dp_max^3 a^(3/2) and pi Dp_max^3 = 12 V_max
        k = 0.25 * 12 / 8 * scale
        m_a = k * t * a * root
        dm_a = k * (np.where(growing, a * root, 0.0) + t * 1.5 * root * rate)
    else:
        raise ValueError(
            f"unknown apparent-mass model '{model}', expected one of "
            f"{', '.join(APPARENT_MASS_MODELS)}"
        )
    return m_i, m_a, dm_i, dm_a
