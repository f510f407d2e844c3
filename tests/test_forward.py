"""The reference forward solver: analytic limits, momentum balance, round trips."""

import math

import numpy as np
import pytest

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, SolverError
from parashock.extraction.inflow import inflow_ratio
from parashock.forward.reference import solve
from parashock.functions import InputFunctions
from parashock.options import ModelOptions
from parashock.physics.geometry import CanopyGeometry
from parashock.physics.masses import added_masses

T = np.round(np.linspace(0, 1, 101), 12)
NO_GRAVITY = ModelOptions(gravity=False)


def horizontal(**kw):
    base = dict(
        nominal_diameter=8.5,
        suspended_mass=200.0,
        snatch_velocity=70.0,
        air_density=1.0,
        trajectory="fixed",
    )
    base.update(kw)
    return Conditions(**base)


def test_constant_area_without_added_mass_is_the_quadratic_drag_solution():
    # a = 1 throughout, no gravity: before T_0 there is no included or apparent mass,
    # so v = v_s / (1 + k v_s t), k = rho C_Dp Sp_max / (2 m_l); after T_0 the masses
    # are constant (a = 1): the same law with m_T and the state at T_0.
    c = horizontal()
    f = InputFunctions(T, np.ones_like(T), np.full_like(T, 0.5))
    tf = 1.0
    res = solve(f, c, NO_GRAVITY, filling_time=tf, t_eval=np.linspace(0, 1.5, 301))
    g = CanopyGeometry(c.nominal_diameter)
    cds = c.drag_coefficient * g.max_projected_area
    k = c.air_density * cds / (2 * c.suspended_mass)
    t = res.history["t"].to_numpy()
    early = t < 0.15
    v_early = c.snatch_velocity / (1 + k * c.snatch_velocity * t[early])
    np.testing.assert_allclose(res.history["velocity"][early], v_early, rtol=1e-9)
    np.testing.assert_allclose(
        res.history["force"][early], 0.5 * c.air_density * v_early**2 * cds, rtol=1e-8
    )
    v0 = c.snatch_velocity / (1 + k * c.snatch_velocity * 0.15)
    m_total = c.suspended_mass + (1 + 0.375) * c.air_density * g.max_volume
    k2 = c.air_density * cds / (2 * m_total)
    late = t >= 0.15
    v_late = v0 / (1 + k2 * v0 * (t[late] - 0.15))
    np.testing.assert_allclose(res.history["velocity"][late], v_late, rtol=1e-9)
    # the load carries its share m_l/m_T of the drag
    np.testing.assert_allclose(
        res.history["force"][late],
        c.suspended_mass / m_total * 0.5 * c.air_density * v_late**2 * cds,
        rtol=1e-8,
    )


def test_heavy_load_force_is_drag_plus_mass_flux(truth_pair):
    c = horizontal(suspended_mass=1e10)
    tf = 1.0
    res = solve(
        truth_pair, c, NO_GRAVITY, filling_time=tf, t_eval=np.linspace(0.2, 0.99, 80)
    )
    g = CanopyGeometry(c.nominal_diameter)
    TT = res.history["T"].to_numpy()
    a, rate = truth_pair.area(TT), truth_pair.area_rate(TT)
    _, _, dm_i, dm_a = added_masses(a, rate, c.air_density, g.max_volume)
    drag = (
        0.5
        * c.air_density
        * c.snatch_velocity**2
        * c.drag_coefficient
        * a
        * g.max_projected_area
    )
    expected = drag + c.snatch_velocity / tf * (dm_i + dm_a)
    # v stays v_s to ~1e-8 and m_l/m_T = 1 - 1e-8 for a 1e10 kg load
    np.testing.assert_allclose(res.history["velocity"], c.snatch_velocity, rtol=1e-7)
    np.testing.assert_allclose(res.history["force"], expected, rtol=1e-6)


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_momentum_balance_eq1_along_the_solution(truth_pair, usaf44, mode):
    # d(m_T v)/dt = (m_l + m_p) g cos(theta) - D_l - D_p, checked by central differences
    c = usaf44.replace(parachute_mass=12.0, load_drag_area=0.3)
    options = ModelOptions(mode=mode)
    first = solve(truth_pair, c, options)
    tf = first.filling_time
    t = np.linspace(0.2 * tf, 0.98 * tf, 3901)
    res = solve(truth_pair, c, options, t_eval=t)
    h = res.history
    m_sys = c.suspended_mass + c.parachute_mass
    momentum = (m_sys + h["included_mass"] + h["apparent_mass"]) * h["velocity"]
    dmv = np.gradient(momentum.to_numpy(), t, edge_order=2)
    v = h["velocity"].to_numpy()
    drag = (
        0.5
        * c.air_density
        * v**2
        * (c.load_drag_area + c.drag_coefficient * h["projected_area"])
    )
    rhs = m_sys * 9.80665 * np.cos(h["trajectory_angle"]) - drag
    inner = slice(2, -2)
    # second-order differences on a 2e-4 t_f step: error ~ 1e-7 of the drag scale
    np.testing.assert_allclose(
        dmv[inner], rhs[inner], rtol=0, atol=2e-5 * np.max(np.abs(rhs))
    )


def test_continuity_integral_returns_the_filling_time(truth_pair, usaf44):
    # a test's own area function and its own phi from Eq. 12 (with the velocity of the
    # forward solution at the t_f that made it) give that t_f back from continuity
    tf_star = 0.93
    fine = np.round(np.linspace(0, 1, 401), 12)  # tabulation error ~ h^4
    run = solve(truth_pair, usaf44, filling_time=tf_star, t_eval=tf_star * fine)
    g = CanopyGeometry(usaf44.nominal_diameter)
    a, rate = truth_pair.area(fine), truth_pair.area_rate(fine)
    dp = g.max_projected_diameter * np.sqrt(a)
    _, s_in, _, dvolume = g.evaluate(dp)
    volume_rate = (
        dvolume * g.max_projected_diameter * rate / (2 * np.sqrt(a)) / g.max_volume
    )
    phi = inflow_ratio(
        volume_rate,
        s_in / g.nominal_area,
        run.history["velocity"].to_numpy() / usaf44.snatch_velocity,
        g.max_volume,
        g.nominal_area,
        usaf44.snatch_velocity,
        tf_star,
    )
    own = InputFunctions(fine, a, phi)
    again = solve(own, usaf44.replace(filling_time=None))
    assert again.filling_time == pytest.approx(tf_star, rel=1e-6)


def test_continuity_area_history_reproduced_in_prescribed_mode(truth_pair, usaf44):
    cont = solve(truth_pair, usaf44, ModelOptions(mode="continuity"))
    tf = cont.filling_time
    grid = np.round(np.linspace(0, 1, 401), 12)
    table = solve(truth_pair, usaf44, ModelOptions(mode="continuity"), t_eval=tf * grid)
    area = InputFunctions(
        grid, table.history["area_ratio"].to_numpy(), truth_pair.inflow(grid)
    )
    t = np.linspace(0, 1.5 * tf, 600)
    a = solve(truth_pair, usaf44, ModelOptions(mode="continuity"), t_eval=t)
    b = solve(area, usaf44, filling_time=tf, t_eval=t)
    diff = np.max(np.abs(a.history["force"] - b.history["force"]))
    assert diff <= 1e-4 * a.max_force
    assert b.max_force == pytest.approx(a.max_force, rel=1e-4)


def test_summary_quantities(truth_pair, usaf44):
    res = solve(truth_pair, usaf44)
    h = res.history
    assert res.max_force == pytest.approx(h["force"].max(), rel=1e-3)
    assert res.max_force >= h["force"].max()
    # the method: C_k = F_max / (0.5 rho v_s^2 C_Dp Sp_max), Sp_max = 0.420 pi D0^2 / 4
    sp_max = 0.420 * np.pi * usaf44.nominal_diameter**2 / 4
    q = 0.5 * usaf44.air_density * usaf44.snatch_velocity**2
    assert res.opening_force_factor == pytest.approx(
        res.max_force / (q * 1.786 * sp_max), rel=1e-12
    )
    assert res.velocity_at_fill == pytest.approx(
        np.interp(1.0, h["T"], h["velocity"]), rel=1e-9
    )
    assert set(h.columns) >= {
        "t",
        "T",
        "velocity",
        "trajectory_angle",
        "projected_area",
        "included_mass",
        "apparent_mass",
        "force",
    }


def test_each_option_reaches_the_solver(truth_pair, usaf44):
    """Each option changes the quantity it defines, by its own formula.

    The formulas relate quantities of one state (masses and area, force and
    velocity), so they hold to round-off whatever the integration tolerance.
    """
    c = usaf44
    T0 = 0.15
    geometry = CanopyGeometry(c.nominal_diameter)
    vmax = geometry.max_volume
    for model, expected in (
        ("full", lambda a, T: 0.375 * c.air_density * vmax * a),  # Eq. 19, m_i full
        ("linear", lambda a, T: 0.375 * T * c.air_density * vmax * a**1.5),  # Eq. 17
    ):
        h = solve(truth_pair, c, ModelOptions(apparent_mass=model), rtol=1e-6).history
        inflating = (h["T"] > T0 + 1e-9) & (h["T"] < 1 - 1e-9)
        a = (
            h["projected_area"][inflating]
            / CanopyGeometry(c.nominal_diameter).max_projected_area
        )
        np.testing.assert_allclose(
            h["apparent_mass"][inflating], expected(a, h["T"][inflating]), rtol=1e-9
        )
    # transit rule: T_0 = D0 / (2 v_s t_f)
    res = solve(truth_pair, c, ModelOptions(initial_phase="transit"), rtol=1e-6)
    assert res.initial_phase_end == pytest.approx(
        c.nominal_diameter / (2 * c.snatch_velocity * res.filling_time), rel=1e-12
    )
    # a stretched-out drag area of 2 m^2: in the initial phase F = m_l q 2 / (m_l + m_p)
    h = solve(truth_pair, c, ModelOptions(initial_drag_area=2.0), rtol=1e-6).history
    early = (h["T"] > 0.01) & (h["T"] < T0 - 0.01)
    q = 0.5 * c.air_density * h["velocity"][early] ** 2
    np.testing.assert_allclose(h["force"][early], q * 2.0, rtol=1e-9)
    # no gravity: the path stays straight
    h = solve(truth_pair, c, ModelOptions(gravity=False), rtol=1e-6).history
    np.testing.assert_allclose(h["trajectory_angle"], c.trajectory_angle, rtol=1e-12)
    # hemispherical cap: Sp_max = 4/pi^2 S0
    h = solve(truth_pair, c, ModelOptions(cap="hemispherical"), rtol=1e-6).history
    s0 = np.pi * c.nominal_diameter**2 / 4
    assert h["projected_area"].iloc[-1] == pytest.approx(4 / np.pi**2 * s0, rel=1e-12)


@pytest.mark.parametrize(
    "field", ["nominal_diameter", "suspended_mass", "snatch_velocity", "air_density"]
)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_bad_conditions_are_named(field, value):
    kw = dict(
        nominal_diameter=1.0, suspended_mass=1.0, snatch_velocity=1.0, air_density=1.0
    )
    kw[field] = value
    with pytest.raises(ConditionsError) as info:
        Conditions(**kw)
    assert info.value.field == field


def test_failing_case_says_why(truth_pair, stalling_case):
    with pytest.raises(SolverError, match="velocity fell to zero") as info:
        solve(truth_pair, stalling_case, filling_time=2.0)
    assert "D0 = 3 m" in str(info.value)


def test_filling_time_choices(truth_pair, usaf44):
    measured = solve(truth_pair, usaf44, filling_time="measured")
    assert measured.filling_time == 0.93
    with pytest.raises(ConditionsError, match="continuity mode"):
        solve(truth_pair, usaf44, ModelOptions(mode="continuity"), filling_time=1.0)
    with pytest.raises(ConditionsError, match="measured filling time"):
        solve(truth_pair, usaf44.replace(filling_time=None), filling_time="measured")
