"""Included and apparent masses (Eqs. 15-19)."""

import math

import numpy as np
import pytest

from parashock.physics.masses import added_masses, apparent_mass, included_mass


def test_full_inflation_values():
    rho, vmax = 1.1, 37.0
    assert included_mass(1.0, rho, vmax) == pytest.approx(rho * vmax)  # Eq. 15
    for model in ("instantaneous", "full", "linear"):
        # Eq. 18: m_a = 3/8 m_i at full inflation, whichever form
        assert apparent_mass(1.0, rho, vmax, model, 1.0) == pytest.approx(
            0.375 * rho * vmax
        )


def test_eq17_in_terms_of_the_projected_diameter():
    rho, dp_max = 1.2, 2.0
    vmax = math.pi * dp_max**3 / 12
    a, T = 0.49, 0.6
    dp = dp_max * math.sqrt(a)
    expected = 0.25 * T * math.pi * rho * (dp / 2) ** 3  # Eq. 17
    assert apparent_mass(a, rho, vmax, "linear", T) == pytest.approx(expected, rel=1e-14)


def test_eq16_and_eq19():
    rho, vmax, a = 1.0, 10.0, 0.36
    ratio = math.sqrt(a)  # Dp / Dp_max
    m_i = rho * vmax * ratio**3
    assert included_mass(a, rho, vmax) == pytest.approx(m_i, rel=1e-14)
    assert apparent_mass(a, rho, vmax) == pytest.approx(0.375 * m_i * ratio**2, rel=1e-14)
    assert apparent_mass(a, rho, vmax, "full") == pytest.approx(0.375 * rho * vmax * a)


@pytest.mark.parametrize("model", ["instantaneous", "full", "linear"])
def test_rates_are_the_time_derivatives(model):
    def area(T):
        return 0.05 + 0.95 * T**2

    T = np.linspace(0.1, 0.9, 9)
    h = 1e-6
    _, _, dm_i, dm_a = added_masses(area(T), 1.9 * T, 1.1, 5.0, model, T)
    plus = added_masses(area(T + h), 0, 1.1, 5.0, model, T + h)
    minus = added_masses(area(T - h), 0, 1.1, 5.0, model, T - h)
    np.testing.assert_allclose(dm_i, (plus[0] - minus[0]) / (2 * h), rtol=1e-7)
    np.testing.assert_allclose(dm_a, (plus[1] - minus[1]) / (2 * h), rtol=1e-7)


def test_linear_model_stops_growing_after_fill():
    _, m_a, _, dm_a = added_masses(1.0, 0.0, 1.0, 2.0, "linear", 1.3)
    assert m_a == pytest.approx(0.75)
    assert dm_a == 0


def test_unknown_model():
    with pytest.raises(ValueError, match="apparent-mass"):
        apparent_mass(0.5, 1, 1, "bogus")
