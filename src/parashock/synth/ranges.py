"""Cases spread over the paper's range of parachutes and loads, for sweeps and checks."""

from __future__ import annotations

import numpy as np

from parashock.atmosphere import air_density
from parashock.conditions import Conditions

__all__ = ["paper_range_cases"]

_FT, _LBF, _G = 0.3048, 4.4482216152605, 9.80665


def paper_range_cases(n: int, seed: int = 2026) -> list[Conditions]:
    """``n`` cases drawn over the range of the tests of Heinrich and Saari [1]_.

    D0 3-100 ft and canopy loadings 0.05-1 lbf/ft^2 log-uniform (the weight W
    clipped to 0.5-5400 lbf), v_s 50-360 ft/s and altitudes 0-10,000 ft uniform,
    the air density of the standard atmosphere there.

    Parameters
    ----------
    n : int
        Cases. [-]
    seed : int, optional
        Seed of the generator (the same seed, the same cases).

    Returns
    -------
    list of Conditions

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Table 1.
    """
    rng = np.random.default_rng(seed)
    d0 = np.exp(rng.uniform(np.log(3), np.log(100), n))
    loading = np.exp(rng.uniform(np.log(0.05), np.log(1.0), n))
    weight = np.clip(loading * np.pi * d0**2 / 4, 0.5, 5400)
    velocity = rng.uniform(50, 360, n)
    altitude = rng.uniform(0, 10_000, n) * _FT
    rho = air_density(altitude)
    return [
        Conditions(
            nominal_diameter=float(d) * _FT,
            suspended_mass=float(w) * _LBF / _G,
            snatch_velocity=float(v) * _FT,
            air_density=float(r),
            altitude=float(h),
        )
        for d, w, v, r, h in zip(d0, weight, velocity, rho, altitude, strict=True)
    ]
