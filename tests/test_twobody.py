"""The two-body model with elastic suspension lines."""

import numpy as np
import pytest

from parashock.exceptions import ConditionsError
from parashock.forward.reference import solve
from parashock.forward.twobody import ElasticLines, nylon_lines
from parashock.options import ModelOptions


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_very_stiff_lines_reproduce_the_single_body_model(truth_pair, usaf44, mode):
    c = usaf44.replace(parachute_mass=10.0)
    options = ModelOptions(mode=mode)
    single = solve(truth_pair, c, options)
    nylon = nylon_lines(c.nominal_diameter, c.suspended_mass)
    k = 1e4 * nylon.stiffness  # 10^4 times nylon: natural frequency ~2 kHz
    lines = ElasticLines(k, 2 * np.sqrt(k * c.suspended_mass))  # critically damped
    two = solve(truth_pair, c, options, lines=lines, method="Radau", rtol=1e-8)
    assert two.max_force == pytest.approx(single.max_force, rel=5e-3)
    assert two.filling_time == pytest.approx(single.filling_time, rel=1e-3)


def test_nylon_lines_change_the_history_but_not_the_physics(truth_pair, usaf44):
    c = usaf44.replace(parachute_mass=10.0)
    lines = nylon_lines(c.nominal_diameter, c.suspended_mass)
    # 28 lines of 550 lbf cord stretching 30 % at strength over 28 ft of line
    assert lines.stiffness == pytest.approx(
        28 * 550 * 4.4482216152605 / (0.3 * 28 * 0.3048)
    )
    options = ModelOptions(mode="continuity")
    two = solve(truth_pair, c, options, lines=lines, rtol=1e-8, n_points=3001)
    single = solve(truth_pair, c, options, n_points=3001)
    # the same opening within 10 %: the lines only spread the load in time
    assert two.max_force == pytest.approx(single.max_force, rel=0.1)
    # ... but the histories differ: the load rides on the lines (at least 1 % of F_max)
    t = two.history["t"].to_numpy()
    f_single = np.interp(t, single.history["t"], single.history["force"])
    assert np.max(np.abs(two.history["force"] - f_single)) > 0.01 * single.max_force
    # the load's momentum balance, m_l dv/dt = m_l g cos(theta) - F (no load drag):
    # the line impulse equals the load's loss of momentum plus gravity's impulse,
    # to the trapezoid error of 3001 points (1e-4 of the impulse)
    h = two.history
    g_cos = 9.80665 * np.cos(h["trajectory_angle"].to_numpy())
    impulse = np.trapezoid(h["force"].to_numpy(), t)
    momentum = c.suspended_mass * (
        c.snatch_velocity - h["velocity"].iloc[-1] + np.trapezoid(g_cos, t)
    )
    assert impulse == pytest.approx(momentum, rel=1e-4)


def test_two_body_needs_a_canopy_mass(truth_pair, usaf44):
    with pytest.raises(ConditionsError, match="parachute mass"):
        solve(truth_pair, usaf44, lines=ElasticLines(1e5))
    with pytest.raises(ConditionsError, match="stiffness"):
        ElasticLines(-1.0)
