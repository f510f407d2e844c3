"""Prediction intervals (CV+ over groups of test conditions) and the grouping."""

import json

import numpy as np
import pytest

import parashock as ps
from parashock import exceptions as exc
from parashock.averaging import derive
from parashock.cli import main
from parashock.conditions import condition_groups
from parashock.data import find_dataset, shipped_functions_path
from parashock.extraction import extract
from parashock.extraction.fullopen import with_full_open_areas
from parashock.intervals import (
    Calibration,
    _predict,
    calibrate,
    cv_plus_bounds,
    group_folds,
)
from parashock.io.tables import read_functions, write_functions
from parashock.validation import leave_one_out

pytestmark = pytest.mark.xdist_group("intervals")

DATASET = find_dataset("usaf-synthetic")
DESIGN = [
    "--nominal-diameter", "28 ft", "--suspended-weight", "439 lbf",
    "--snatch-velocity", "225 ft/s", "--altitude", "6075 ft",
]  # fmt: skip


# ------------------------------------------------------------ the arithmetic


def test_cv_plus_bounds_are_the_corrected_order_statistics():
    # n = 9 residuals 1..9, level 0.8 (alpha = 0.2): the lower bound is the
    # floor(0.2 * 10) = 2nd smallest of c_i - R_i, the upper the
    # ceil(0.8 * 10) = 8th smallest of c_i + R_i
    residuals = np.arange(1.0, 10.0)
    centres = np.zeros((9, 1))
    low, high = cv_plus_bounds(centres, residuals, 0.8)
    assert low[0] == -8.0 and high[0] == 8.0
    # centres differ per fold: c = (0, 10, 0, ...) moves those rows only
    centres = np.array([[0.0], [10.0], [0.0], [0.0], [0.0], [0.0], [0.0], [0.0], [0.0]])
    low, high = cv_plus_bounds(centres, residuals, 0.8)
    # c - R = (-1, 8, -3, -4, ..., -9): 2nd smallest -8; c + R = (1, 12, 3, ..., 9):
    # sorted 1, 3, 4, 5, 6, 7, 8, 9, 12 -> 8th is 9
    assert low[0] == -8.0 and high[0] == 9.0


def test_cv_plus_bounds_with_too_few_residuals_are_infinite_and_nan_is_left_out():
    # n = 5 at level 0.9: floor(0.1 * 6) = 0 and ceil(0.9 * 6) = 6 > 5: no bound
    low, high = cv_plus_bounds(np.zeros((6, 1)), [1, 2, 3, 4, 5, np.nan], 0.9)
    assert low[0] == -np.inf and high[0] == np.inf
    # n = 19 at 0.9: ranks 2 and 18
    residuals = np.arange(1.0, 20.0)
    low, high = cv_plus_bounds(np.zeros((19, 1)), residuals, 0.9)
    assert low[0] == -18.0 and high[0] == 18.0


def test_cv_plus_covers_a_known_distribution_at_its_level():
    # a model that is exact up to N(0, 0.1) noise on ln F: with 400 calibration
    # residuals the interval of a new case covers it in about 90 % of draws;
    # 4000 new cases: the share is 0.9 within 3 standard errors (0.014)
    rng = np.random.default_rng(3)
    residuals = np.abs(rng.normal(0, 0.1, 400))
    new = rng.normal(0, 0.1, 4000)
    low, high = cv_plus_bounds(np.zeros((400, 4000)), residuals, 0.9)
    inside = np.mean((new >= low) & (new <= high))
    assert abs(inside - 0.9) < 3 * np.sqrt(0.09 / 4000) + 0.01


@pytest.mark.parametrize("level", [0.0, 1.0, -0.1, 1.5])
def test_level_outside_zero_one_is_refused(level):
    with pytest.raises(exc.OptionsError, match="level"):
        cv_plus_bounds(np.zeros((5, 1)), np.ones(5), level)


# ------------------------------------------------------------------ grouping


@pytest.fixture(scope="module")
def shipped():
    dataset = ps.read_dataset(DATASET)
    # the paper's extraction (0.1 s a record): these tests check the grouping and
    # the intervals, whichever extraction made the tests' functions
    return dataset.records, [extract(r, method="paper") for r in dataset.records]


def test_three_repeats_are_one_group_and_leave_together(shipped):
    records, extractions = shipped
    ids = [r.test_id for r in records]
    groups = condition_groups(records)
    repeats = [ids.index(f"028ft-439lb-225fps-{x}") for x in "ABC"]
    assert len({groups[i] for i in repeats}) == 1
    assert np.sum(groups == groups[repeats[0]]) == 3
    # the fold of that group is the mean of the 40 other tests: all three out
    folds = group_folds(extractions, "mean", groups, mode="prescribed_area")
    others = [e for i, e in enumerate(extractions) if i not in repeats]
    np.testing.assert_allclose(
        folds[groups[repeats[0]]].area_ratio, derive(others).functions.area_ratio
    )
    assert int(groups.max()) + 1 == 30  # 43 records, 30 conditions


def test_grouping_tolerance_and_the_group_key(shipped):
    records = shipped[0][:2]
    base = records[0]

    def like(header, **changes):
        """A force-only record with ``header`` changed (the grouping reads headers)."""
        return ps.make_record(
            {**header, **changes},
            {"time": ("s", [0.0, 0.1]), "force": ("lbf", [1.0, 2.0])},
        )

    near = like(base.header, test_id="near", nominal_diameter="3.02 ft")
    far = like(base.header, test_id="far", nominal_diameter="3.1 ft")
    keyed = like(far.header, test_id="keyed", group="G1")
    keyed2 = like(base.header, test_id="keyed2", group="G1")
    groups = condition_groups([base, near, far, keyed, keyed2])
    assert groups[1] == groups[0]  # D0 within 1 %
    assert groups[2] != groups[0]  # 3.3 % apart
    assert groups[3] == groups[4] and groups[3] not in (groups[0], groups[2])


# ---------------------------------------------------------- measured coverage


def test_grouped_leave_out_coverage_of_the_mean_pair(shipped):
    # level 0.9, grouped leave-out over the 30 conditions of the shipped dataset:
    # the acceptance band is 0.80-0.98 of the records inside, per mode
    report = leave_one_out(shipped[1], "mean")
    s = report.summary()
    for mode in report.modes:
        assert 0.80 <= s.loc[mode, "coverage"] <= 0.98, (mode, s.loc[mode, "coverage"])
        assert 10 < s.loc[mode, "median_half_width"] < 60
    frame = report.to_frame()
    assert "max_force_low [lbf]" in frame and "max_force_high [lbf]" in frame
    assert "intervals" in report.table1()
    assert report.label == "mean, leave-one-condition-out"


def test_folds_on_two_dask_workers_are_the_folds_in_process(shipped):
    groups = condition_groups(shipped[0])
    here = group_folds(shipped[1], "median", groups, mode="continuity")
    there = group_folds(shipped[1], "median", groups, mode="continuity", workers=2)
    for a, b in zip(here, there, strict=True):
        np.testing.assert_array_equal(a.area_ratio, b.area_ratio)
        np.testing.assert_array_equal(a.inflow_ratio, b.inflow_ratio)


@pytest.mark.parametrize("mode", ["prescribed_area", "continuity"])
def test_shipped_fit_tables_carry_calibrated_intervals(shipped, mode):
    # the shipped fit tables carry the pair derived without each condition group;
    # each test's interval from the other groups' folds and residuals (what
    # validate --loo fit writes) covers 0.80-0.98 of the tests
    records = with_full_open_areas(shipped[0])  # each test's own Sp_max, from its film
    pair = read_functions(shipped_functions_path(mode))
    calibration = Calibration.from_table(pair)
    assert calibration is not None and calibration.mode == mode
    assert calibration.groups == 30 and calibration.by == "condition"
    assert calibration.test_ids == [r.test_id for r in records]
    conditions = [r.conditions.replace(filling_time=None) for r in records]
    predicted = _predict(calibration.folds, conditions, mode, None)["max_force"]
    groups = calibration.fold_of
    rows = np.arange(len(records))
    own = predicted[groups, rows]
    measured = np.array([r.max_force for r in records])
    # the stored residuals are those of the stored folds: F_max within 1e-9 relative
    # (the filling time is found to 1e-10, so F_max moves by ~1e-11 with the path
    # of its iteration)
    np.testing.assert_allclose(
        calibration.residuals["max_force"], np.abs(np.log(measured / own)), atol=1e-9
    )
    inside = []
    for i in rows:
        others = groups != groups[i]
        low, high = cv_plus_bounds(
            np.log(predicted[groups[others], i])[:, None],
            calibration.residuals["max_force"][others],
            0.9,
        )
        inside.append(np.exp(low[0]) <= measured[i] <= np.exp(high[0]))
    assert 0.80 <= np.mean(inside) <= 0.98


# ------------------------------------------------------------ tables and CLI


@pytest.fixture(scope="module")
def mean_table(shipped, tmp_path_factory):
    path = tmp_path_factory.mktemp("intervals") / "mean.csv"
    calibration = calibrate(shipped[1], "mean", mode="prescribed_area")
    write_functions(calibration.attach(derive(shipped[1]).functions), path)
    return path, calibration


def test_calibration_round_trips_through_the_table(mean_table, tmp_path):
    path, calibration = mean_table
    for target in (path, tmp_path / "mean.h5"):
        if target.suffix == ".h5":
            write_functions(read_functions(path), target)
        again = Calibration.from_table(read_functions(target))
        assert again.mode == calibration.mode and again.groups == calibration.groups
        np.testing.assert_array_equal(again.fold_of, calibration.fold_of)
        np.testing.assert_allclose(
            again.residuals["max_force"], calibration.residuals["max_force"], rtol=1e-15
        )
        np.testing.assert_allclose(
            again.folds[3].inflow_ratio, calibration.folds[3].inflow(again.folds[3].T)
        )


def test_predict_prints_the_interval_and_json_carries_it(mean_table, capsys):
    path = str(mean_table[0])
    assert main(["predict", "--functions", path, *DESIGN]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("max_force"))
    assert "90 % interval" in line and "lbf" in line
    assert main(["predict", "--functions", path, *DESIGN, "--json", "--level", "0.8"]) == 0
    data = json.loads(capsys.readouterr().out)
    interval = data["max_force_interval"]
    assert interval["level"] == 0.8 and interval["unit"] == "lbf"
    assert interval["low"] < data["max_force"]["value"] < interval["high"]
    assert main(["predict", "--functions", path, *DESIGN, "--json", "--level", "0.95"]) == 0
    wider = json.loads(capsys.readouterr().out)["max_force_interval"]
    assert wider["low"] <= interval["low"] and wider["high"] >= interval["high"]


def test_a_table_without_residuals_says_so(capsys, tmp_path, shipped):
    path = tmp_path / "plain.csv"
    write_functions(derive(shipped[1]).functions, path)
    assert main(["predict", "--functions", str(path), *DESIGN]) == 0
    assert "no out-of-sample residuals" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "word"),
    [
        (["--level", "1.2"], "--level"),
        (["--level", "0"], "--level"),
        (["--mode", "continuity"], "prescribed_area mode"),
    ],
)
def test_bad_interval_requests_exit_2(mean_table, capsys, extra, word):
    assert main(["predict", "--functions", str(mean_table[0]), *DESIGN, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert word in err and len(err.splitlines()) == 1


def test_fewer_than_five_groups_cannot_calibrate(shipped, tmp_path, capsys):
    few = [r for r in shipped[0] if r.test_id.startswith("003ft-0.5lb")]
    assert len(set(condition_groups(few))) == 3
    with pytest.raises(exc.InputError, match="at least 5 groups"):
        calibrate([extract(r, method="paper") for r in few], "mean", mode="prescribed_area")
    folder = tmp_path / "few"
    folder.mkdir()
    for r in few:
        ps.write_record(r, folder / f"{r.test_id}.csv")
    out = tmp_path / "t.csv"
    assert main(["derive", str(folder), "--intervals", "--out", str(out)]) == 2
    assert "at least 5 groups" in capsys.readouterr().err and not out.exists()


def test_bands_of_the_mean_pair(shipped):
    pair = derive(shipped[1]).functions
    for name, short in (("area_ratio", "area"), ("inflow_ratio", "inflow")):
        low = getattr(pair.band, f"{short}_low")
        high = getattr(pair.band, f"{short}_high")
        values = getattr(pair, name)
        # the resampled means straddle the mean; the band is narrower than the
        # tests' own spread (a mean of ~30 groups varies ~1/sqrt(30) as much)
        inner = slice(20, 95)
        assert np.all(low[inner] <= values[inner] + 1e-12)
        assert np.all(high[inner] >= values[inner] - 1e-12)
        spread = pair.extra[f"{name}_std"].to_numpy()
        assert np.median((high - low)[inner] / (2 * spread[inner])) < 0.6
    assert "bootstrap" in pair.band.description
    assert derive(shipped[1], "select").functions.band is None
