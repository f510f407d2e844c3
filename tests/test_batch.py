"""The batch solver against the reference solver, and its handling of failures."""

import math

import numpy as np
import pytest

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, FunctionTableError, SolverError
from parashock.forward.batch import solve_batch
from parashock.forward.reference import solve
from parashock.functions import InputFunctions
from parashock.options import ModelOptions

FT, LBF, G = 0.3048, 4.4482216152605, 9.80665


def case(d0_ft, w_lbf, vs_fps, rho=1.1, **kw):
    return Conditions(
        nominal_diameter=d0_ft * FT,
        suspended_mass=w_lbf * LBF / G,
        snatch_velocity=vs_fps * FT,
        air_density=rho,
        **kw,
    )


# Table 1 conditions of the paper, plus options that change the equations
CASES = [
    case(3, 0.5, 50, 1.225, trajectory="fixed"),
    case(3, 0.5, 85, 1.225, trajectory="fixed"),
    case(28, 200, 306, 1.0),
    case(64, 2200, 205, 1.1, parachute_mass=30.0),
    case(100, 5410, 156, 1.05, load_drag_area=2.0),
    case(28, 439, 225, 1.02, trajectory_angle=math.radians(60)),
    # a vertical drop (no horizontal velocity) and a load still rising at snatch:
    # the batch solver's velocity components at their edges
    case(28, 200, 306, 1.0, trajectory_angle=0.0),
    case(28, 439, 225, 1.02, trajectory_angle=math.radians(120)),
]


@pytest.mark.parametrize(
    "options",
    [
        ModelOptions(),
        ModelOptions(mode="continuity"),
        ModelOptions(initial_phase="transit", apparent_mass="linear"),
        ModelOptions(mode="continuity", apparent_mass="full", initial_drag_area=0.5),
    ],
    ids=["prescribed", "continuity", "transit-linear", "continuity-full-cds"],
)
def test_batch_agrees_with_reference(truth_pair, options):
    batch = solve_batch(truth_pair, CASES, options)
    for i, c in enumerate(CASES):
        # the reference at rtol 1e-9 is exact to ~1e-9, far below what is checked
        ref = solve(truth_pair, c, options, rtol=1e-9)
        # the requirement is 1e-6; fixed-step RK4 with knot-aligned steps lands ~1e-9
        assert batch.max_force[i] == pytest.approx(ref.max_force, rel=1e-6)
        assert batch.peak_time[i] == pytest.approx(ref.peak_time, rel=1e-6)
        assert batch.filling_time[i] == pytest.approx(ref.filling_time, rel=1e-6)
        assert batch.velocity_at_fill[i] == pytest.approx(ref.velocity_at_fill, rel=1e-6)


def test_histories_match_the_reference(truth_pair, usaf44):
    batch = solve_batch(truth_pair, [usaf44])
    h = batch.history(0)
    # T_0 and T = 1 appear twice in the batch history, with the force's one-sided
    # values (it jumps there); compare the rest with the reference at the same times
    steps = np.diff(h["T"])
    assert np.all(steps >= 0) and np.sum(steps == 0) == 2
    once = h[np.concatenate([[True], steps > 0])]
    smooth = once[(np.abs(once["T"] - 0.15) > 1e-9) & (np.abs(once["T"] - 1.0) > 1e-9)]
    ref = solve(truth_pair, usaf44, t_eval=smooth["t"].to_numpy())
    np.testing.assert_allclose(smooth["velocity"], ref.history["velocity"], rtol=1e-7)
    np.testing.assert_allclose(
        smooth["force"], ref.history["force"], rtol=1e-6, atol=1e-6 * ref.max_force
    )
    # the angle, which the batch solver recovers from the velocity's components
    np.testing.assert_allclose(
        smooth["trajectory_angle"], ref.history["trajectory_angle"], rtol=0, atol=1e-7
    )


def test_a_fixed_trajectory_keeps_its_angle_exactly(truth_pair, usaf44):
    fixed = usaf44.replace(trajectory="fixed", trajectory_angle=math.radians(70))
    batch = solve_batch(truth_pair, [usaf44, fixed])
    assert np.all(batch.history(1)["trajectory_angle"] == math.radians(70))
    # the free load turns downwards from its start
    free = batch.history(0)["trajectory_angle"].to_numpy()
    assert free[0] == usaf44.trajectory_angle and np.all(np.diff(free) <= 1e-15)


def test_per_case_functions_and_imposed_filling_time(truth_pair, usaf44):
    other = InputFunctions(
        truth_pair.T, truth_pair.area_ratio, 0.8 * truth_pair.inflow_ratio
    )
    cases = [usaf44, usaf44]
    both = solve_batch([truth_pair, other], cases, histories=False)
    assert both.filling_time[1] > both.filling_time[0]  # weaker inflow fills slower
    assert both.filling_time[1] == pytest.approx(
        solve(other, usaf44).filling_time, rel=1e-6
    )
    imposed = solve_batch(truth_pair, cases, filling_time=[0.9, 1.1], histories=False)
    np.testing.assert_array_equal(imposed.filling_time, [0.9, 1.1])
    measured = solve_batch(truth_pair, cases, filling_time="measured", histories=False)
    np.testing.assert_array_equal(measured.filling_time, [0.93, 0.93])


def test_failures_are_named_or_reported(truth_pair, stalling_case):
    good = case(28, 439, 225, 1.02)
    bad = stalling_case  # the load stops before the canopy fills
    with pytest.raises(SolverError, match=r"case 1 \(D0 = 3 m"):
        solve_batch(truth_pair, [good, bad])
    result = solve_batch(truth_pair, [good, bad], errors="report", histories=False)
    assert set(result.failures) == {1}
    assert np.isfinite(result.max_force[0]) and np.isnan(result.max_force[1])


def test_bad_inputs(truth_pair, usaf44):
    with pytest.raises(ConditionsError, match="one per case"):
        solve_batch([truth_pair] * 3, [usaf44, usaf44])
    coarse = truth_pair.on_grid(np.linspace(0, 1, 11))
    with pytest.raises(FunctionTableError, match="one grid"):
        solve_batch([truth_pair, coarse], [usaf44, usaf44])
    with pytest.raises(ConditionsError, match="continuity mode"):
        solve_batch(
            truth_pair, [usaf44], ModelOptions(mode="continuity"), filling_time=[1.0]
        )


def test_initial_diameter_outside_the_canopy_is_refused(truth_pair, usaf44):
    # Dp_max = sqrt(0.420) D0 = 5.53 m for the 28 ft canopy: Dp(0) = 6 m cannot fill
    options = ModelOptions(mode="continuity", initial_diameter=6.0)
    with pytest.raises(ConditionsError, match=r"expected 0 < Dp\(0\) < Dp_max = 5.53"):
        solve(truth_pair, usaf44, options)
    with pytest.raises(ConditionsError, match=r"case 1: expected 0 < Dp\(0\)"):
        solve_batch(truth_pair, [case(64, 2200, 205), usaf44], options)


@pytest.mark.parametrize("search_steps", [1, 0])
@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_a_close_filling_time_guess_saves_passes(truth_pair, mode, search_steps):
    options = ModelOptions(mode=mode)
    kw = {"histories": False, "search_steps": search_steps}
    first = solve_batch(truth_pair, CASES, options, **kw)
    # a guess 1e-4 off, as from the last step of a fit; NaN: the default start
    guess = first.filling_time * (1 + 1e-4)
    guess[0] = np.nan
    again = solve_batch(truth_pair, CASES, options, filling_time_guess=guess, **kw)
    # the iteration stops on a step below tol = 1e-10: both land within it of the root
    np.testing.assert_allclose(again.filling_time, first.filling_time, rtol=1e-10)
    np.testing.assert_allclose(again.max_force, first.max_force, rtol=1e-8)
    # the guess saves passes of the search (at one step an interval) or, without a
    # search, of the iteration itself
    key = "filling_time_search_evaluations" if search_steps else "filling_time_evaluations"
    before = first.info[key]
    after = again.info[key]
    assert after[0] == before[0] and np.all(after[1:] < before[1:])
