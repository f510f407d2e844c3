"""Air density from altitude: the ICAO/ISO standard atmosphere (``ambiance``)."""

from __future__ import annotations

import numpy as np

from parashock.exceptions import ValueRangeError

__all__ = ["air_density", "ALTITUDE_RANGE"]

ALTITUDE_RANGE = (-5004.0, 81020.0)
"""Geometric altitudes the standard atmosphere covers. [m]"""


def air_density(altitude):
    """Air density of the standard atmosphere at a geometric altitude.

    Parameters
    ----------
    altitude : float or array_like
        Geometric altitude above mean sea level. [m]

    Returns
    -------
    float or numpy.ndarray
        Air density. [kg/m^3]

    Raises
    ------
    ValueRangeError
        If an altitude lies outside :data:`ALTITUDE_RANGE`.
    """
    from ambiance import Atmosphere

    h = np.asarray(altitude, dtype=float)
    low, high = ALTITUDE_RANGE
    bad = ~np.isfinite(h) | (h < low) | (h > high)
    if np.any(bad):
        raise ValueRangeError(
            f"expected an altitude between {low:g} m and {high:g} m, "
            f"found {h[bad].flat[0]:g} m",
            field="altitude",
        )
    rho = Atmosphere(h).density
    return float(rho.reshape(-1)[0]) if h.ndim == 0 else rho.reshape(h.shape)
