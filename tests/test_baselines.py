"""The classic methods (Pflanz, Knacke's C_x) and the model's own Pflanz limit."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from parashock import Conditions, InputFunctions, ModelOptions, solve, solve_batch
from parashock.baselines import (
    KNACKE_OPENING_FORCE_COEFFICIENT,
    full_open_drag_area,
    knacke,
    mass_ratio,
    opening_force_coefficient,
    pflanz,
    pflanz_reduction_factor,
)
from parashock.exceptions import ConditionsError, OptionsError

# check values of the closed form, from the method's documentation (4 decimals)
CHECK_VALUES = [
    (1, 0.1, 0.1452),
    (1, 1, 0.4593),
    (1, 10, 0.9070),
    (2, 0.1, 0.1255),
    (2, 1, 0.5625),
    (2, 10, 0.9365),
    (0.5, 1, 0.4649),
]


@pytest.mark.parametrize(("n", "a", "x1"), CHECK_VALUES)
def test_reduction_factor_check_values(n, a, x1):
    assert float(pflanz_reduction_factor(a, n)[0]) == pytest.approx(x1, abs=5e-5)


@pytest.mark.parametrize("n", [0.5, 1.0, 2.0, 6.0])
def test_reduction_factor_is_the_maximum_of_the_integrated_problem(n):
    # independent of the closed form: integrate m dv/dt = -q (C_D S)_0 tau^n in
    # tau (v in units of v_s, A = 2 m / (rho (C_D S)_0 v_s t_f)) and take the
    # largest F / (q_s (C_D S)_0) = tau^n v^2 on a fine grid
    tau = np.linspace(0.0, 1.0, 200_001)
    for a in (0.03, 0.3, 3.0):
        sol = solve_ivp(
            lambda t, v, a=a: [-(t**n) * v[0] ** 2 / a],
            (0.0, 1.0),
            [1.0],
            t_eval=tau,
            rtol=1e-12,
            atol=1e-14,
        )
        ratio = tau**n * sol.y[0] ** 2
        x1, t_peak = pflanz_reduction_factor(a, n)
        assert float(x1) == pytest.approx(ratio.max(), rel=1e-8)
        assert float(t_peak) == pytest.approx(tau[np.argmax(ratio)], abs=1e-4)


def test_reduction_factor_refuses_non_positive_inputs():
    with pytest.raises(OptionsError, match="exponent n > 0"):
        pflanz_reduction_factor(1.0, 0.0)
    with pytest.raises(OptionsError, match="ballistic parameter A > 0"):
        pflanz_reduction_factor(-1.0, 2.0)


def _case(**kw):
    base = dict(
        nominal_diameter=8.5344,
        suspended_mass=199.0,
        snatch_velocity=68.58,
        air_density=1.03,
        filling_time=0.93,
    )
    base.update(kw)
    return Conditions(**base)


def test_methods_follow_their_formulas_vectorised():
    cases = [_case(), _case(suspended_mass=20.0), _case(filling_time=None)]
    est = knacke(cases)
    drag_area = 1.786 * 0.420 * np.pi * 8.5344**2 / 4
    np.testing.assert_allclose(full_open_drag_area(cases), drag_area, rtol=1e-12)
    q_s = 0.5 * 1.03 * 68.58**2
    tf = np.array([0.93, 0.93, 8 * 8.5344 / 68.58])  # Knacke's n_fill = 8 for the third
    np.testing.assert_allclose(est.filling_time, tf, rtol=1e-12)
    assert est.filling_time_source == ["measured", "measured", "filling distance n = 8"]
    a = 2 * np.array([199.0, 20.0, 199.0]) / (1.03 * drag_area * 68.58 * tf)
    np.testing.assert_allclose(est.ballistic_parameter, a, rtol=1e-12)
    x1 = np.array([float(pflanz_reduction_factor(v, 2.0)[0]) for v in a])
    np.testing.assert_allclose(est.max_force, 1.7 * x1 * q_s * drag_area, rtol=1e-12)
    assert est.opening_force_coefficient == KNACKE_OPENING_FORCE_COEFFICIENT
    # Pflanz is the same without C_x; each case alone gives the same as in the batch
    both = pflanz(cases[:2])
    np.testing.assert_allclose(both.max_force * 1.7, est.max_force[:2], rtol=1e-12)
    alone = pflanz(cases[1])
    assert alone.max_force[0] == pytest.approx(both.max_force[1], rel=1e-15)
    # the chart's coordinates
    np.testing.assert_allclose(
        opening_force_coefficient(est.max_force, cases), 1.7 * x1, rtol=1e-12
    )
    np.testing.assert_allclose(
        mass_ratio(cases), 1.03 * drag_area**1.5 / np.array([199.0, 20.0, 199.0])
    )


def test_a_missing_filling_time_needs_a_filling_distance():
    with pytest.raises(ConditionsError, match="filling-distance constant"):
        pflanz([_case(), _case(filling_time=None)])
    with pytest.raises(OptionsError, match="filling distance > 0"):
        knacke(_case(filling_time=None), filling_distance=-1.0)
    with pytest.raises(OptionsError, match="C_x > 0"):
        knacke(_case(), opening_force_coefficient=0.0)


# the forward model's Pflanz limit -------------------------------------------

PFLANZ_OPTIONS = ModelOptions(
    included_mass=False,
    apparent_mass="none",
    gravity=False,
    initial_phase_end=0.0,
    end_time=1.0,
)
EXPONENTS = (0.5, 1.0, 2.0)
BALLISTIC = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)


def _power_area(n):
    # a(T) = T^n on a grid that is fine near T = 0, where light loads peak
    T = np.linspace(0.0, 1.0, 201) ** 2
    area = np.maximum(T**n, 1e-12)  # the table's a(0) must be positive
    return InputFunctions(T, area, np.ones_like(T))


def _pflanz_cases():
    base = _case()
    drag_area = float(full_open_drag_area(base)[0])
    cases = []
    for a in BALLISTIC:  # m from A = 2 m / (rho (C_D S)_0 v_s t_f)
        mass = a * base.air_density * drag_area * base.snatch_velocity * 0.93 / 2
        cases.append(_case(suspended_mass=mass))
    return cases, drag_area


@pytest.mark.parametrize("n", EXPONENTS)
def test_batch_solver_reduces_to_pflanz(n):
    cases, drag_area = _pflanz_cases()
    res = solve_batch(_power_area(n), cases, PFLANZ_OPTIONS, filling_time="measured")
    q_s = 0.5 * cases[0].air_density * cases[0].snatch_velocity ** 2
    x1, _ = pflanz_reduction_factor(np.array(BALLISTIC), n)
    # the closed form; 1e-4 is the bound asked of the limit, and covers the table's
    # interpolation of T^n (measured: 3.4e-7 for n = 0.5, 4e-11 for n = 1 and 2)
    np.testing.assert_allclose(res.max_force / (q_s * drag_area), x1, rtol=1e-4)


@pytest.mark.parametrize("n", EXPONENTS)
def test_reference_solver_reduces_to_pflanz(n):
    cases, drag_area = _pflanz_cases()
    q_s = 0.5 * cases[0].air_density * cases[0].snatch_velocity ** 2
    pair = _power_area(n)
    for a, c in zip(BALLISTIC, cases, strict=True):
        res = solve(pair, c, PFLANZ_OPTIONS, filling_time="measured", rtol=1e-9)
        x1 = float(pflanz_reduction_factor(a, n)[0])
        assert res.max_force / (q_s * drag_area) == pytest.approx(x1, rel=1e-4), a
