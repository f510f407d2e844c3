"""solve_with_lines: the two-body model with nylon lines rated for the opening force."""

import pandas as pd
import pytest

from parashock.exceptions import ConditionsError
from parashock.forward.rated import solve_with_lines
from parashock.forward.reference import solve
from parashock.forward.twobody import ElasticLines, nylon_lines
from parashock.options import ModelOptions

OPTIONS = ModelOptions(mode="prescribed_area")

# one worker: the module's solutions (about 6 s each) are shared by its tests
pytestmark = pytest.mark.xdist_group("rated_lines")


@pytest.fixture(scope="module")
def case(usaf44):
    # a 10 kg canopy body; the single-body opening it is rated for (t_f from continuity)
    return usaf44.replace(parachute_mass=10.0)


@pytest.fixture(scope="module")
def single(truth_pair, case):
    return solve(truth_pair, case, OPTIONS)


@pytest.fixture(scope="module")
def rated(truth_pair, case):
    return solve_with_lines(truth_pair, case, OPTIONS)


def test_it_is_the_single_solve_the_rating_and_the_radau_solve(
    truth_pair, case, single, rated
):
    # the steps by hand: F_max of the single body, lines rated for it, a Radau solve
    lines = nylon_lines(
        case.nominal_diameter,
        case.suspended_mass,
        line_length=case.line_length,
        design_force=single.max_force,
    )
    by_hand = solve(truth_pair, case, OPTIONS, lines=lines, method="Radau", rtol=1e-8)
    # the same computation: equal to the last bit
    assert rated.max_force == by_hand.max_force
    assert rated.filling_time == by_hand.filling_time
    pd.testing.assert_frame_equal(rated.history, by_hand.history, check_exact=True)
    assert rated.info["model"] == "two-body (elastic lines)"
    assert rated.info["lines"] == lines
    assert rated.info["design_force"] == single.max_force


def test_the_lines_carry_twice_the_single_body_force(case, single, rated):
    lines = rated.info["lines"]
    assert isinstance(lines, ElasticLines)
    # k = N S / (0.3 Ls): all lines together are rated N S = 0.3 Ls k >= 2 F_max
    assert 0.3 * case.line_length * lines.stiffness >= 2 * single.max_force
    # the lines only spread the load in time: F_max within 5 % of the single body's
    assert rated.max_force == pytest.approx(single.max_force, rel=0.05)


def test_very_stiff_lines_approach_the_single_body_force(truth_pair, case, single):
    # a large safety factor rates the lines by the design force alone:
    # N S = sf F_max, so k = sf F_max / (0.3 Ls), first order in 1/k to the limit;
    # rtol 1e-6 (not 1e-8) halves the time and moves F_max by 1e-7 of it
    errors = {}
    for factor in (200.0, 2000.0):
        two = solve_with_lines(truth_pair, case, OPTIONS, safety_factor=factor, rtol=1e-6)
        k = two.info["lines"].stiffness
        assert k == pytest.approx(factor * single.max_force / (0.3 * case.line_length))
        errors[factor] = abs(two.max_force / single.max_force - 1)
    # with k 10^3 times that of lines at twice F_max (~1.7e7 N/m): F_max within
    # 2e-4 of the single body's (8e-5 seen), t_f within 1e-5 (1e-6 seen)
    assert errors[2000.0] < 2e-4
    assert two.filling_time == pytest.approx(single.filling_time, rel=1e-5)
    # ... and the gap closes as 1/k: ten times stiffer, about ten times closer
    assert 5 < errors[200.0] / errors[2000.0] < 20


def test_the_canopy_body_needs_a_mass(truth_pair, usaf44):
    with pytest.raises(ConditionsError, match="parachute mass") as info:
        solve_with_lines(truth_pair, usaf44.replace(parachute_mass=0.0), OPTIONS)
    assert info.value.field == "parachute_mass"
