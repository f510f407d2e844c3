"""Inflow function (Eqs. 11, 12) and the T -> 0 treatment."""

import numpy as np
import pytest

from parashock.extraction.inflow import blend_initial, inflow_ratio, inflow_velocity


def test_eq12_is_eq11_over_the_velocity():
    rate = np.array([0.5, 1.0, 2.0])
    s_in = np.array([0.05, 0.1, 0.2])
    v_ratio = np.array([1.0, 0.8, 0.5])
    vin = inflow_velocity(rate, s_in, 30.0, 60.0, 0.9)
    phi = inflow_ratio(rate, s_in, v_ratio, 30.0, 60.0, 70.0, 0.9)
    np.testing.assert_allclose(phi, vin / (70.0 * v_ratio), rtol=1e-15)
    # Eq. 11 literally: (V_max/(t_f S0)) (S0/S_in) d(V/V_max)/dT
    np.testing.assert_allclose(vin, 30.0 / (0.9 * 60.0) / s_in * rate, rtol=1e-15)


def test_zero_inlet_area_gives_nan_not_a_warning():
    assert np.isnan(inflow_velocity(1.0, 0.0, 1.0, 1.0, 1.0))


def test_blend_meets_value_and_slope():
    T = np.linspace(0, 1, 101)
    phi = 0.9 - 0.5 * T
    out, mask = blend_initial(T, phi, 0.15, slope=-0.5, value=0.9 - 0.075)
    assert out[0] == 1.0
    assert mask.sum() == 15 and not mask[15]
    np.testing.assert_array_equal(out[~mask], phi[~mask])
    # the quadratic q(T) = 1 + b T + c T^2 continues the line in value and slope
    c = (1 - 0.5 * 0.15 - 0.825) / 0.15**2
    b = -0.5 - 2 * c * 0.15
    assert 1 + b * 0.15 + c * 0.15**2 == pytest.approx(0.825, abs=1e-15)
    assert b + 2 * c * 0.15 == pytest.approx(-0.5, abs=1e-14)
    np.testing.assert_allclose(out[mask], 1 + b * T[mask] + c * T[mask] ** 2)
