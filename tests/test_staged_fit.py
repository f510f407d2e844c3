"""``derive --method fit`` per stage kind on the shipped reefed dataset (issue 27).

The records are ``datasets/usaf-reefed`` (16 drops of known truth; the three whose
short second stage the extraction refuses are left out, as ``--skip-bad`` does):
13 reefed records, 30 stage peaks. Its ``truth.json`` holds each stage's true peak
(the two-body truth's, before the record's noise).

Measured here (in sample: the pairs are fitted to and judged on the same 13
records; prescribed_area mode, default settings): the RMS stage-peak deviation
from the measured peaks falls from 24.3 % (the mean pairs) to 23.5 % (fitted), the
final stages' from 12.0 % to 7.8 %; from the truth's peaks, 23.4 % to 22.9 % (final
stages 11.3 % to 7.9 %). The reefed stages hardly move (30.6 % to 30.5 %): their
largest misses are the first stage's snatch force of the truth's elastic lines,
which the single-body model does not have.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from parashock.averaging import derive
from parashock.averaging import staged_fit as staged_fit_module
from parashock.averaging.combine import derive as derive_pairs
from parashock.averaging.staged import stage_peak_targets
from parashock.averaging.staged_fit import stage_peak_misfit
from parashock.cli import main
from parashock.extraction import extract_many
from parashock.forward.staged_batch import solve_staged_batch
from parashock.functions import stage_kind_pairs
from parashock.io import read_dataset
from parashock.io.tables import read_functions, write_functions
from parashock.options import ModelOptions

pytestmark = [
    pytest.mark.xdist_group("test_staged_fit"),
    pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning"),
    pytest.mark.filterwarnings("ignore::parashock.exceptions.DataWarning"),
]

DATASET = Path(__file__).resolve().parents[1] / "datasets" / "usaf-reefed"
LBF = 4.4482216152605
OPTIONS = ModelOptions()  # prescribed_area


@pytest.fixture(scope="module")
def extractions(reefed_extractions):
    return reefed_extractions


@pytest.fixture(scope="module")
def mean(extractions):
    return derive(extractions, "mean", mode="prescribed_area", progress=False)


@pytest.fixture(scope="module")
def fitted(extractions):
    return derive(extractions, "fit", mode="prescribed_area", progress=False)


def _truth_peaks():
    tests = json.loads((DATASET / "truth.json").read_text())["tests"]
    return {t["test_id"]: [s["max_force_lbf"] * LBF for s in t["stages"]] for t in tests}


def _deviations(table, extractions, reference=None):
    """Each stage peak's predicted / reference - 1, and its kind."""
    targets = stage_peak_targets(extractions)
    cases = solve_staged_batch(table, targets.conditions, OPTIONS, errors="report")
    out, kinds = [], []
    for case, measured, test in zip(cases, targets.peaks, targets.test_ids, strict=True):
        peaks = np.array([s.max_force for s in case.stages])
        against = measured if reference is None else np.array(reference[test])
        out.extend(peaks / against - 1)
        kinds.extend(["reefed"] * (peaks.size - 1) + ["final"])
    return np.array(out), np.array(kinds)


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def test_the_dataset_is_what_the_notes_say(extractions):
    assert len(extractions) == 13
    assert len(stage_peak_targets(extractions).rows) == 30


def test_fitted_pairs_predict_the_stage_peaks_better_than_the_mean_pairs(
    extractions, mean, fitted
):
    # in sample: fitted to and judged on the same records
    fit_dev, kinds = _deviations(fitted.functions, extractions)
    mean_dev, _ = _deviations(mean.functions, extractions)
    assert _rms(fit_dev) <= _rms(mean_dev)
    assert _rms(fit_dev[kinds == "final"]) < 0.8 * _rms(mean_dev[kinds == "final"])
    assert fitted.details["fit"]["rms_end"] == pytest.approx(_rms(fit_dev), rel=0.02)
    # and against the truth's stage peaks (the records' noise removed)
    truth = _truth_peaks()
    fit_truth, _ = _deviations(fitted.functions, extractions, truth)
    mean_truth, _ = _deviations(mean.functions, extractions, truth)
    assert _rms(fit_truth) <= _rms(mean_truth)
    assert fitted.details["cost_end"] < fitted.details["cost_start"]


def test_the_fit_starts_from_the_mean_pairs(extractions, mean):
    start = derive(
        extractions, "fit", mode="prescribed_area", progress=False, max_iterations=1
    )
    details = start.details["fit"]
    # the start's residuals are the mean pairs' (up to the parametrisation's fit of
    # the mean area, and the fit's coarser batch steps)
    mean_dev, _ = _deviations(mean.functions, extractions)
    assert details["rms_start"] == pytest.approx(_rms(mean_dev), abs=0.01)
    assert details["evaluations"] <= 2


def test_the_table_has_a_pair_a_stage_kind_and_round_trips(fitted, tmp_path):
    table = fitted.functions
    assert table.metadata["method"] == "fit"
    assert table.metadata["own_pair"] == "reefed"
    assert "30 stage peaks" in table.metadata["fitted"]
    pairs = stage_kind_pairs(table)
    assert set(pairs) == {"reefed", "final"}
    # every record reefed: the own pair is the fitted reefed pair
    np.testing.assert_allclose(table.area_ratio, pairs["reefed"].area_ratio, rtol=1e-12)
    np.testing.assert_allclose(table.inflow_ratio, pairs["reefed"].inflow_ratio, rtol=1e-12)
    for kind, pair in pairs.items():
        assert pair.area_ratio[-1] == pytest.approx(1.0)
        assert np.all(np.diff(pair.area_ratio) >= -1e-12), kind
        assert np.all(pair.inflow_ratio > 0), kind
    path = write_functions(table, tmp_path / "fit.csv")
    back = read_functions(path)
    assert back.metadata["method"] == "fit"
    for kind, pair in stage_kind_pairs(back).items():
        np.testing.assert_array_equal(pair.area_ratio, pairs[kind].area_ratio)
        np.testing.assert_array_equal(pair.inflow_ratio, pairs[kind].inflow_ratio)


def test_one_staged_batch_a_residual_or_jacobian_evaluation(extractions, monkeypatch):
    sizes = []

    def counting(functions, conditions, *args, **kwargs):
        sizes.append(len(conditions))
        return solve_staged_batch(functions, conditions, *args, **kwargs)

    monkeypatch.setattr(staged_fit_module, "solve_staged_batch", counting)
    out = derive(
        extractions, "fit", mode="prescribed_area", progress=False, max_iterations=3
    )
    details = out.details["fit"]
    n = len(extractions)
    params = len(details["parameters"])
    # every call holds all records, once (residuals) or for every perturbation
    # (Jacobian: the point's own residuals kept, or solved with its perturbations)
    assert set(sizes) <= {n, params * n, (params + 1) * n}
    assert sum(s > n for s in sizes) == details["iterations"]
    assert len(sizes) <= details["evaluations"] + details["iterations"] + 1


def test_the_misfit_counts_a_failed_case_as_a_full_miss(extractions):
    targets = stage_peak_targets(extractions[:2])
    cases = solve_staged_batch(
        stage_kind_pairs(derive(extractions, "mean", progress=False).functions)["final"],
        targets.conditions,
        OPTIONS,
        errors="report",
    )
    good = stage_peak_misfit(cases, targets)
    assert good.size == len(targets.rows) and np.all(np.isfinite(good))
    cases[0].status = "failed: made up"
    bad = stage_peak_misfit(cases, targets)
    count = targets.conditions[0].stage_count
    np.testing.assert_array_equal(bad[:count], 1.0)
    np.testing.assert_array_equal(bad[count:], good[count:])


def test_unreefed_records_keep_their_own_pair_fit(extractions):
    from parashock.data import find_dataset

    plain_records = read_dataset([find_dataset("usaf-synthetic")]).records[:4]
    plain = extract_many(plain_records, progress=False)
    settings = {"mode": "prescribed_area", "progress": False, "max_iterations": 2}
    mixed = derive([*plain, *extractions[:4]], "fit", **settings)
    own = derive_pairs(plain, "fit", **settings)
    assert mixed.functions.metadata["own_pair"] == "unreefed"
    np.testing.assert_array_equal(mixed.functions.area_ratio, own.functions.area_ratio)
    np.testing.assert_array_equal(mixed.functions.inflow_ratio, own.functions.inflow_ratio)
    assert set(stage_kind_pairs(mixed.functions)) == {"reefed", "final"}


@pytest.mark.slow
def test_derive_fit_on_the_reefed_dataset_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "fit.csv"
    args = ["derive", str(DATASET), "--method", "fit", "--out", str(out), "--skip-bad"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "derived fit functions from 13 tests" in text
    assert "pairs by stage kind: reefed from 17 stages, final from 13" in text
    assert "stage peaks fitted: RMS deviation 24.31 % (mean pairs) -> " in text
    table = read_functions(out)
    assert table.metadata["method"] == "fit"
    assert set(stage_kind_pairs(table)) == {"reefed", "final"}


def test_derive_fit_bad_input_exits_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "fit.csv"
    base = ["derive", str(DATASET), "--method", "fit", "--skip-bad"]
    assert main([*base, "--out", str(out), "--weights", "inverse-variance"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--weights" in err[0]
    assert main([*base, "--out", str(tmp_path / "fit.txt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert not out.exists()
