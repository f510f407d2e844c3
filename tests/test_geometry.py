"""Canopy geometry (Eqs. 8-10, 20, 21): check values, limits, derivatives, domain."""

import math

import numpy as np
import pytest

from parashock.exceptions import GeometryDomainError
from parashock.physics.geometry import (
    ELLIPSOIDAL,
    HEMISPHERICAL,
    CanopyGeometry,
    canopy_volume,
    canopy_volume_derivative,
    inlet_diameter,
)


def test_check_values_of_method():
    # the method's check values (docs), ellipsoidal cap, D0 = Ls = 1, to 5 decimals
    g = CanopyGeometry(1.0)
    assert g.max_projected_diameter == pytest.approx(0.64807, abs=5e-6)
    d, _, _, _ = g.evaluate(0.5)
    assert d == pytest.approx(0.42827, abs=5e-6)
    assert g.volume_ratio(0.5) == pytest.approx(0.69280, abs=5e-6)
    d, _, _, _ = g.evaluate(g.max_projected_diameter)
    assert d == pytest.approx(0.60623, abs=5e-6)
    assert g.volume_ratio(g.max_projected_diameter) == pytest.approx(0.94628, abs=5e-6)


def test_full_inflation_areas():
    g = CanopyGeometry(2.0)
    assert g.max_projected_area / g.nominal_area == pytest.approx(0.420, rel=1e-15)
    # C_D0 = C_Dp Sp_max / S0 = 1.786 * 0.420 = 0.750 (Knacke's 0.75-0.80)
    assert 1.786 * ELLIPSOIDAL.full_area_ratio == pytest.approx(0.750, abs=5e-4)
    assert HEMISPHERICAL.full_area_ratio == pytest.approx(0.405, abs=5e-4)


def test_hemispherical_cap_reaches_its_cloth_limit_at_0405():
    g = CanopyGeometry(1.0, cap="hemispherical")
    dp = g.max_projected_diameter
    assert (dp / 1.0) ** 2 == pytest.approx(4 / math.pi**2, rel=1e-14)  # Sp = 0.405 S0
    # all the cloth is in the cap: the cone has no slant, d = Dp, V = hemisphere
    assert g.inlet_diameter(dp) == pytest.approx(dp, rel=1e-12)
    assert g.volume(dp) == pytest.approx(math.pi * dp**3 / 12, rel=1e-12)
    with pytest.raises(GeometryDomainError, match="cloth"):
        g.volume(dp * 1.001)


def test_hemispherical_volume_is_hemisphere_plus_frustum():
    # independent formula: hemisphere pi Dp^3/12 plus the frustum between d and Dp
    # of height H = h_outer - h_inner: pi H (Dp^2 + Dp d + d^2) / 12
    d0, ls = 1.3, 1.7
    g = CanopyGeometry(d0, ls, cap="hemispherical")
    for dp in (0.05, 0.3, 0.6, 0.8):
        s = ls + d0 / 2 - math.pi / 4 * dp
        d = ls * dp / s
        height = math.sqrt(s**2 - dp**2 / 4) - math.sqrt(ls**2 - d**2 / 4)
        expected = math.pi * dp**3 / 12 + math.pi * height * (dp**2 + dp * d + d**2) / 12
        assert g.volume(dp) == pytest.approx(expected, rel=1e-12)


def test_small_diameter_limit():
    # Dp -> 0: V -> (pi/12) Dp^2 [s - Ls^3/s^2] with s = Ls + D0/2,
    # and S_in -> pi/4 (Ls Dp/s)^2
    d0, ls = 2.0, 2.5
    g = CanopyGeometry(d0, ls)
    dp = 1e-5
    s = ls + d0 / 2
    assert g.volume(dp) == pytest.approx(
        math.pi / 12 * dp**2 * (s - ls**3 / s**2), rel=1e-4
    )
    assert g.inlet_area(dp) == pytest.approx(math.pi / 4 * (ls * dp / s) ** 2, rel=1e-4)


@pytest.mark.parametrize("cap", ["ellipsoidal", "hemispherical"])
def test_volume_derivative_matches_central_differences(cap):
    g = CanopyGeometry(1.0, 1.2, cap=cap)
    dp = np.linspace(0.01, g.max_projected_diameter * 0.999, 25)
    h = 1e-6
    numeric = (g.volume(dp + h) - g.volume(dp - h)) / (2 * h)
    # central difference error ~ h^2 V''' ~ 1e-12, round-off ~ eps V / h ~ 1e-10
    np.testing.assert_allclose(g.volume_derivative(dp), numeric, rtol=1e-7, atol=1e-9)


def test_dimensional_homogeneity():
    g1 = CanopyGeometry(1.0, 1.1)
    g2 = CanopyGeometry(7.0, 7.7)
    dp = np.array([0.1, 0.4, 0.6])
    np.testing.assert_allclose(g2.volume(7 * dp), 343 * g1.volume(dp), rtol=1e-13)
    np.testing.assert_allclose(g2.inlet_area(7 * dp), 49 * g1.inlet_area(dp), rtol=1e-13)
    np.testing.assert_allclose(g2.volume_ratio(7 * dp), g1.volume_ratio(dp), rtol=1e-13)


def test_functions_agree_with_class():
    g = CanopyGeometry(3.0, 3.3)
    dp = np.linspace(0.1, 1.9, 7)
    np.testing.assert_array_equal(inlet_diameter(dp, 3.0, 3.3), g.inlet_diameter(dp))
    np.testing.assert_array_equal(canopy_volume(dp, 3.0, 3.3), g.volume(dp))
    np.testing.assert_array_equal(
        canopy_volume_derivative(dp, 3.0, 3.3), g.volume_derivative(dp)
    )
    # Ls defaults to D0
    np.testing.assert_array_equal(
        canopy_volume(dp, 3.0), CanopyGeometry(3.0, 3.0).volume(dp)
    )


@pytest.mark.parametrize("dp", [-0.1, np.nan, 0.76])
def test_outside_the_domain_is_an_error(dp):
    with pytest.raises(GeometryDomainError, match="found Dp"):
        CanopyGeometry(1.0).volume(dp)


def test_unchecked_evaluation_outside_the_domain_is_nan_not_zero():
    # solvers evaluate unchecked; beyond s >= Dp/2 (Dp > 1.2876 D0 for D0 = Ls = 1)
    # the cone's height is imaginary: NaN, never a clamped zero height
    g = CanopyGeometry(1.0)
    d, s_in, volume, dvolume = g.evaluate(np.array([0.5, 1.4]), check=False)
    assert np.isfinite(volume[0]) and np.isnan(volume[1])
    with pytest.raises(GeometryDomainError):
        g.evaluate(1.4)
