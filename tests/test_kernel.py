"""The batch solver's compiled kernel against its numpy path (the reference engine).

The kernel (:mod:`parashock.forward.compiled`) ports the numpy path step for step:
over the paper's range of cases and the sweep tests' ranges, in both modes, with
every model option, windowed and staged runs, histories and failures, its F_max, t_f
and peak time agree with the numpy path's to 1e-7 relative (the peak time to 1e-7
of t_f); in fact to ~1e-13 (the same arithmetic in another order), except where a
golden-section peak search on a flat top moves the peak time by ~1e-8 of t_f. Its
results do not depend on the chunk size.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PREDICT_44

from parashock.atmosphere import air_density
from parashock.conditions import Conditions, ReefedStage
from parashock.exceptions import OptionsError
from parashock.forward.batch import solve_batch, solve_pairs
from parashock.forward.compiled import default_engine, resolve_engine, set_engine
from parashock.forward.staged_batch import solve_staged_batch
from parashock.functions import InputFunctions
from parashock.options import ModelOptions
from parashock.synth.ranges import paper_range_cases

FT, LBF, G = 0.3048, 4.4482216152605, 9.80665
RTOL = 1e-7


def paper_cases(n: int, seed: int = 7) -> list[Conditions]:
    """n cases over the paper's range (paper_range_cases)."""
    return paper_range_cases(n, seed)


def sweep_cases(n: int, seed: int = 11) -> list[Conditions]:
    """n cases over the sweep tests' dispersion about USAF test 44 (D0 33-35 ft,
    W 349-529 lbf, v_s 220-280 ft/s, altitude 3,000-8,000 ft)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        h = rng.uniform(3000, 8000) * FT
        out.append(
            Conditions(
                nominal_diameter=rng.choice([33.0, 35.0]) * FT,
                suspended_mass=rng.uniform(349, 529) * LBF / G,
                snatch_velocity=rng.uniform(220, 280) * FT,
                air_density=float(air_density(h)),
                altitude=h,
            )
        )
    return out


@pytest.fixture(scope="module")
def shipped():
    from parashock.data import shipped_functions_path
    from parashock.io.tables import read_functions

    return {
        m: read_functions(shipped_functions_path(m))
        for m in ("prescribed_area", "continuity")
    }


def _both(pair, cases, options, **kwargs):
    kwargs.setdefault("errors", "report")
    a = solve_batch(pair, cases, options, engine="numba", **kwargs)
    b = solve_batch(pair, cases, options, engine="numpy", **kwargs)
    return a, b


def _assert_same(a, b, rtol=RTOL):
    assert a.info["engine"] == "numba" and b.info["engine"] == "numpy"
    assert a.failures == b.failures
    ok = np.isfinite(b.max_force)
    assert np.array_equal(ok, np.isfinite(a.max_force))
    assert ok.sum() > 0
    for key in ("max_force", "filling_time", "velocity_at_fill", "opening_force_factor"):
        np.testing.assert_allclose(getattr(a, key)[ok], getattr(b, key)[ok], rtol=rtol)
    tf = b.filling_time[ok]
    assert np.max(np.abs(a.peak_time[ok] - b.peak_time[ok]) / tf) <= rtol
    np.testing.assert_allclose(a.initial_phase_end[ok], b.initial_phase_end[ok], rtol=1e-12)
    assert a.extrapolated == b.extrapolated


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_paper_range(shipped, mode):
    cases = paper_cases(192)
    a, b = _both(shipped[mode], cases, ModelOptions(mode=mode), histories=False)
    _assert_same(a, b)
    # the same filling-time iteration, pass for pass
    np.testing.assert_array_equal(
        a.info["filling_time_evaluations"], b.info["filling_time_evaluations"]
    )


def _assert_same_histories(a, b):
    for i in range(len(a)):
        if i in b.failures:
            continue
        ha, hb = a.history_arrays(i), b.history_arrays(i)
        # the same nodes (the numpy path's padding rows dropped), the same values; a
        # window's nodes end at start + duration / t_f, so they follow t_f's round-off
        np.testing.assert_allclose(ha["T"], hb["T"], rtol=1e-13, atol=1e-15)
        scale = np.max(np.abs(hb["force"]))
        for key in (
            "velocity",
            "trajectory_angle",
            "projected_area",
            "area_ratio",
            "included_mass",
            "apparent_mass",
        ):
            np.testing.assert_allclose(ha[key], hb[key], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ha["force"], hb["force"], rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_sweep_range_with_histories(shipped, mode):
    cases = sweep_cases(40)
    a, b = _both(shipped[mode], cases, ModelOptions(mode=mode), histories=True)
    _assert_same(a, b)
    _assert_same_histories(a, b)


OPTION_VARIANTS = [
    {"initial_phase": "transit"},
    {"apparent_mass": "full"},
    {"apparent_mass": "linear"},
    {"apparent_mass": "none", "included_mass": False},
    {"initial_drag_area": 0.5},
    {"gravity": False},
    {"cap": "hemispherical"},
    {"end_time": 2.2},
    {"initial_phase_end": 0.0},
]


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
@pytest.mark.parametrize("variant", OPTION_VARIANTS, ids=lambda v: ",".join(v))
def test_model_options(shipped, mode, variant):
    cases = paper_cases(24, seed=3)
    a, b = _both(shipped[mode], cases, ModelOptions(mode=mode, **variant), histories=True)
    _assert_same(a, b)
    _assert_same_histories(a, b)


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_fixed_trajectories_and_angles(shipped, mode):
    base = paper_cases(12, seed=5)
    cases = [
        c.replace(trajectory="fixed" if k % 2 else "free", trajectory_angle=0.3 * (k % 4))
        for k, c in enumerate(base)
    ]
    a, b = _both(shipped[mode], cases, ModelOptions(mode=mode), histories=True)
    _assert_same(a, b)
    _assert_same_histories(a, b)


def test_imposed_and_guessed_filling_times(shipped):
    pair = shipped["prescribed_area"]
    cases = paper_cases(20, seed=9)
    options = ModelOptions()
    imposed = np.linspace(0.3, 2.0, len(cases))
    a, b = _both(pair, cases, options, filling_time=imposed, steps_per_interval=2)
    _assert_same(a, b)
    np.testing.assert_array_equal(a.filling_time, imposed)
    guess = solve_batch(pair, cases, options, engine="numpy").filling_time * 1.05
    a, b = _both(pair, cases, options, filling_time_guess=guess, tol=1e-7)
    _assert_same(a, b)


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_mixed_pairs(shipped, mode):
    """Pairs that differ case by case (solve_pairs: every pair against every case)."""
    pair = shipped[mode]
    other = pair.replace(inflow_ratio=pair.inflow_ratio * 1.2)
    cases = paper_cases(10, seed=13)
    options = ModelOptions(mode=mode)
    a = solve_pairs([pair, other], cases, options, engine="numba")
    b = solve_pairs([pair, other], cases, options, engine="numpy")
    _assert_same(a, b)


@pytest.mark.parametrize("start", [None, 1.0])
def test_windowed_runs(shipped, start):
    """A run cut at a duration (a reefed stage's disreef), or the open canopy alone."""
    pair = shipped["prescribed_area"]
    cases = sweep_cases(12, seed=17)
    tf = solve_batch(pair, cases, engine="numpy").filling_time
    durations = np.where(np.arange(12) % 3 == 0, np.inf, tf * np.linspace(0.3, 2.5, 12))
    kwargs = {"filling_time": tf, "durations": durations, "histories": True}
    if start is not None:
        kwargs["start"] = start
    a, b = _both(pair, cases, ModelOptions(), **kwargs)
    _assert_same(a, b)
    _assert_same_histories(a, b)
    for key, value in b.info["end_state"].items():
        np.testing.assert_allclose(a.info["end_state"][key], value, rtol=1e-9, atol=1e-12)


def test_windowed_continuity_runs(shipped):
    """Continuity mode cut at durations (t_f from continuity), histories too."""
    pair = shipped["continuity"]
    cases = sweep_cases(10, seed=19)
    durations = np.linspace(0.2, 3.0, 10)
    a, b = _both(
        pair, cases, ModelOptions(mode="continuity"), durations=durations, histories=True
    )
    _assert_same(a, b)
    _assert_same_histories(a, b)
    for key, value in b.info["end_state"].items():
        np.testing.assert_allclose(a.info["end_state"][key], value, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_staged_cases(shipped, mode, monkeypatch):
    """Reefed cases (the mouth held by its ring, later stages restarted) per stage."""
    case = Conditions(
        nominal_diameter=8.534, suspended_mass=199.1, snatch_velocity=68.58, air_density=1.0
    )
    cases = [
        case.replace(reefing=(ReefedStage(0.1, 0.6),)),
        case.replace(reefing=(ReefedStage(0.08, 0.5), ReefedStage(0.16, 1.2))),
        case.replace(reefing=(ReefedStage(0.12, 1.6),)),
        case,
    ]
    options = ModelOptions(mode=mode)
    runs = {}
    for engine in ("numba", "numpy"):
        monkeypatch.setenv("PARASHOCK_ENGINE", engine)
        runs[engine] = solve_staged_batch(shipped[mode], cases, options)
    for got, want in zip(runs["numba"], runs["numpy"], strict=True):
        assert got.status == want.status
        assert len(got.stages) == len(want.stages)
        for s, t in zip(got.stages, want.stages, strict=True):
            assert s.max_force == pytest.approx(t.max_force, rel=RTOL)
            assert s.filling_time == pytest.approx(t.filling_time, rel=RTOL)
            assert s.peak_time == pytest.approx(t.peak_time, rel=RTOL, abs=1e-12)


def test_failures_match(shipped):
    """Cases that fail (a load so light the canopy stops it, a T_0 at its cap) fail
    alike, with the same reasons."""
    pair = shipped["prescribed_area"]
    hopeless = Conditions(
        nominal_diameter=30.0, suspended_mass=0.5, snatch_velocity=10.0, air_density=1.2
    )
    stops = Conditions(
        nominal_diameter=50.0, suspended_mass=0.01, snatch_velocity=5.0, air_density=1.2
    )
    cases = [*paper_cases(6, seed=2), hopeless]
    a, b = _both(pair, cases, ModelOptions())
    assert set(a.failures) == {6}
    assert a.failures == b.failures
    assert "no filling time found in 40 iterations" in a.failures[6]
    a, b = _both(pair, cases, ModelOptions(initial_phase="transit"))
    assert a.failures == b.failures
    a, b = _both(pair, [stops], ModelOptions(), filling_time=5.0)
    assert a.failures == b.failures == {0: "the velocity fell to zero at T = 0.0075"}
    assert np.isnan(a.max_force[0])


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
@pytest.mark.parametrize("rule", ["fixed", "transit"])
def test_chunks_do_not_change_results(shipped, mode, rule):
    """A case's result is its own: bit for bit the same whatever the chunk (in lanes
    with a fixed T_0, case by case with the transit one)."""
    cases = paper_cases(70, seed=21)
    options = ModelOptions(mode=mode, initial_phase=rule)
    whole = solve_batch(shipped[mode], cases, options, engine="numba", errors="report")
    parts = solve_batch(
        shipped[mode], cases, options, engine="numba", errors="report", chunk_size=9
    )
    for key in ("max_force", "peak_time", "filling_time", "velocity_at_fill"):
        np.testing.assert_array_equal(getattr(whole, key), getattr(parts, key))
    # and a case alone gives its result in the batch
    alone = solve_batch(shipped[mode], cases[33:34], options, engine="numba")
    assert alone.max_force[0] == whole.max_force[33]


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_the_order_of_the_cases_does_not_change_results(shipped, mode):
    """The kernel blocks like cases together (block_order): the cases given in
    reverse, or with a second pair interleaved, give each case its result bit for
    bit."""
    cases = paper_cases(96, seed=5)
    options = ModelOptions(mode=mode)
    pair = shipped[mode]
    ahead = solve_batch(pair, cases, options, engine="numba", errors="report")
    back = solve_batch(pair, cases[::-1], options, engine="numba", errors="report")
    other = InputFunctions(pair.T, pair.area_ratio, pair.inflow_ratio * 1.1)
    mixed = solve_batch(
        [pair if k % 2 else other for k in range(96)] + [pair] * 96,
        cases + cases,
        options,
        engine="numba",
        errors="report",
    )
    for key in ("max_force", "peak_time", "filling_time", "velocity_at_fill"):
        np.testing.assert_array_equal(getattr(ahead, key), getattr(back, key)[::-1])
        np.testing.assert_array_equal(getattr(ahead, key), getattr(mixed, key)[96:])
    assert np.all(mixed.filling_time[:96:2] != ahead.filling_time[::2])


def test_engine_choice(monkeypatch):
    monkeypatch.delenv("PARASHOCK_ENGINE", raising=False)
    assert default_engine() == "numba"
    assert resolve_engine("numpy") == "numpy"
    with pytest.raises(OptionsError, match="engine: expected one of numba, numpy"):
        resolve_engine("fortran")
    monkeypatch.setenv("PARASHOCK_ENGINE", "cuda")
    with pytest.raises(OptionsError, match="found 'cuda'"):
        default_engine()
    monkeypatch.setenv("PARASHOCK_ENGINE", "numba")
    set_engine("numpy")
    try:
        assert default_engine() == "numpy"
        result = solve_batch(
            ConditionsPair.pair(),
            [
                Conditions(
                    nominal_diameter=8.5,
                    suspended_mass=200.0,
                    snatch_velocity=70.0,
                    air_density=1.2,
                )
            ],
            histories=False,
        )
        assert result.info["engine"] == "numpy"
    finally:
        set_engine("numba")


class ConditionsPair:
    """A small analytic pair for the engine tests."""

    @staticmethod
    def pair():
        from parashock.functions import InputFunctions

        T = np.linspace(0.0, 1.0, 21)
        return InputFunctions(T, 0.03 + 0.97 * T**2, 1.0 - 0.7 * T)


def test_cli_engine_flag(capsys, monkeypatch):
    from parashock.cli.app import main

    monkeypatch.setenv("PARASHOCK_ENGINE", "numba")  # restored after the test
    args = [*PREDICT_44, "--json"]
    import json

    out = {}
    for engine in ("numpy", "numba"):
        assert main([*args, "--engine", engine]) == 0
        out[engine] = json.loads(capsys.readouterr().out)
    assert out["numba"]["max_force"]["value"] == pytest.approx(
        out["numpy"]["max_force"]["value"], rel=RTOL
    )
    with pytest.raises(SystemExit) as exit_:
        main([*args, "--engine", "fortran"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid choice: 'fortran'" in err[0]
