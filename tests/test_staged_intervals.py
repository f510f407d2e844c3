"""``derive --intervals`` on reefed records: CV+ calibration per stage kind (issue 27).

On ``datasets/usaf-reefed`` (the 13 records the extraction takes, 13 groups of
conditions, 30 stage peaks: 17 reefed, 13 final), ``mean`` in prescribed_area mode:
each fold derives the staged table without its group, every fold table predicts
every stage of every record (one staged batch), a row's residual is
``|ln(measured / prediction of its own fold)|``, and a design's stage takes the
residuals of its stage kind only. The residuals are those of ``validate --loo
mean`` (same folds, same predictions), which the tests hold.
"""

from pathlib import Path

import numpy as np
import pytest

from parashock.averaging import derive
from parashock.averaging.staged import measured_stage_peaks
from parashock.cli import main
from parashock.extraction.fullopen import with_full_open_area
from parashock.forward.staged_batch import solve_staged_batch
from parashock.functions import FOLD_PREFIX, stage_kind_pairs
from parashock.intervals import (
    STAGE_ROWS_KEY,
    Calibration,
    StagedCalibration,
    calibrate,
    cv_plus_interval,
)
from parashock.io.tables import read_functions, write_functions
from parashock.options import ModelOptions
from parashock.prediction import prediction_interval, staged_intervals

pytestmark = [
    pytest.mark.xdist_group("test_staged_intervals"),
    pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning"),
    pytest.mark.filterwarnings("ignore::parashock.exceptions.DataWarning"),
]

DATASET = Path(__file__).resolve().parents[1] / "datasets" / "usaf-reefed"
MODE = "prescribed_area"
OPTIONS = ModelOptions()


@pytest.fixture(scope="module")
def extractions(reefed_extractions):
    return reefed_extractions


@pytest.fixture(scope="module")
def calibration(extractions):
    return calibrate(extractions, "mean", mode=MODE, progress=False)


@pytest.fixture(scope="module")
def table(extractions, calibration):
    derived = derive(extractions, "mean", mode=MODE, progress=False)
    return calibration.attach(derived.functions)


def test_rows_are_the_stage_peaks_each_of_its_kind(extractions, calibration):
    assert isinstance(calibration, StagedCalibration)
    assert calibration.groups == 13
    assert len(calibration.test_ids) == 30
    kinds = np.array(calibration.kinds)
    assert (kinds == "reefed").sum() == 17 and (kinds == "final").sum() == 13
    row = 0
    for e in extractions:
        count = e.record.conditions.stage_count
        expected = ["reefed"] * (count - 1) + ["final"]
        assert list(kinds[row : row + count]) == expected
        assert calibration.test_ids[row] == f"{e.test_id} #1"
        assert set(calibration.fold_of[row : row + count]) == {calibration.fold_of[row]}
        row += count
    final = calibration.kind_residuals("final")
    assert np.isfinite(final[kinds == "final"]).all()
    assert np.isnan(final[kinds != "final"]).all()


def test_a_fold_never_sees_its_left_out_group(extractions, calibration):
    tests = np.array([e.test_id for e in extractions])
    rows = np.array([label.split(" #")[0] for label in calibration.test_ids])
    tables = calibration.fold_tables()
    for k in range(calibration.groups):
        left_out = set(rows[calibration.fold_of == k])
        others = [e for e in extractions if e.test_id not in left_out]
        assert len(others) < len(extractions)
        again = derive(others, "mean", mode=MODE, progress=False).functions
        assert set(again.metadata["tests"].split(", ")).isdisjoint(left_out)
        assert left_out <= set(tests)
        np.testing.assert_array_equal(tables[k].area_ratio, again.area_ratio)
        for kind, pair in stage_kind_pairs(again).items():
            got = stage_kind_pairs(tables[k])[kind]
            np.testing.assert_allclose(got.area_ratio, pair.area_ratio, rtol=1e-12)
            np.testing.assert_allclose(got.inflow_ratio, pair.inflow_ratio, rtol=1e-12)


def test_each_residual_is_its_own_folds_prediction(extractions, calibration):
    tables = calibration.fold_tables()
    row = 0
    for e in extractions:
        k = calibration.fold_of[row]
        record = with_full_open_area(e.record)  # the film's Sp_max, as validate's
        conditions = record.conditions.replace(filling_time=None, filling_times=())
        (case,) = solve_staged_batch(tables[k], [conditions], OPTIONS)
        measured, _ = measured_stage_peaks(record)
        for j, stage in enumerate(case.stages):
            expected = abs(np.log(measured[j] / stage.max_force))
            assert calibration.residuals["max_force"][row + j] == pytest.approx(
                expected, rel=1e-9
            )
        row += len(case.stages)


def test_the_residuals_are_those_of_the_grouped_leave_out(extractions, calibration):
    from parashock.validation import leave_one_out

    report = leave_one_out(extractions, "mean", modes=(MODE,), progress=False)
    rows = report.table
    measured = rows["max_force_measured"].to_numpy(dtype=float)
    predicted = rows[f"{MODE}:max_force_predicted"].to_numpy(dtype=float)
    np.testing.assert_allclose(
        calibration.residuals["max_force"], np.abs(np.log(measured / predicted)), rtol=1e-9
    )


def test_the_calibration_round_trips_through_the_table(table, calibration, tmp_path):
    assert STAGE_ROWS_KEY in table.metadata
    assert f"{FOLD_PREFIX}00_area_ratio_final" in table.extra
    for suffix in ("csv", "h5"):
        back = read_functions(write_functions(table, tmp_path / f"table.{suffix}"))
        got = Calibration.from_table(back)
        assert isinstance(got, StagedCalibration)
        assert got.kinds == calibration.kinds
        assert got.test_ids == calibration.test_ids
        np.testing.assert_array_equal(got.fold_of, calibration.fold_of)
        for q, values in calibration.residuals.items():
            np.testing.assert_array_equal(got.residuals[q], values)
        for a, b in zip(got.fold_tables(), table.calibration.fold_tables(), strict=True):
            for kind, pair in stage_kind_pairs(b).items():
                other = stage_kind_pairs(a)[kind]
                np.testing.assert_array_equal(other.area_ratio, pair.area_ratio)
                np.testing.assert_array_equal(other.inflow_ratio, pair.inflow_ratio)


def test_each_stage_takes_its_kinds_residuals(table, calibration):
    design = _reefed_design()
    (bounds,) = staged_intervals(calibration, [design], OPTIONS, 0.9)
    folds = calibration.fold_tables()
    cases = solve_staged_batch(folds, [design] * len(folds), OPTIONS)
    peaks = np.array([[s.max_force for s in c.stages] for c in cases])
    for j, kind in enumerate(("reefed", "final")):
        low, high = cv_plus_interval(
            peaks[calibration.fold_of][:, j : j + 1],
            calibration.kind_residuals(kind),
            0.9,
        )
        assert bounds[j] == pytest.approx([low[0], high[0]], rel=1e-12)
        assert low[0] < peaks[:, j].min() and peaks[:, j].max() < high[0]
    # the final stage's misses are not the reefed stages' (much larger here)
    width = bounds[:, 1] / bounds[:, 0]
    assert width[1] < width[0]
    # an unreefed design: no unreefed test calibrates it
    interval, why = prediction_interval(calibration, design.replace(reefing=()), OPTIONS)
    assert interval is None and "reefed tests only" in why


def _reefed_design():
    from parashock.io.fields import conditions_from_fields

    return conditions_from_fields(
        {
            "nominal_diameter": "28 ft",
            "suspended_weight": "439 lbf",
            "snatch_velocity": "225 ft/s",
            "altitude": "6075 ft",
            "reefing_ratio": "0.12",
            "disreef_time": "1.5 s",
        },
        require_test_id=False,
    )


DESIGN = [
    "--nominal-diameter", "28 ft", "--suspended-weight", "439 lbf",
    "--snatch-velocity", "225 ft/s", "--altitude", "6075 ft",
]  # fmt: skip
REEFING = ["--reefing-ratio", "0.12", "--disreef-time", "1.5 s"]


def _predict_prints_stage_intervals(path, capsys):
    assert main(["predict", "--functions", str(path), *DESIGN, *REEFING]) == 0
    lines = capsys.readouterr().out.splitlines()
    stages = [line for line in lines if line.startswith(("  1 ", "  2 "))]
    assert len(stages) == 2 and all("90 % interval" in line for line in stages)
    assert main(["predict", "--functions", str(path), *DESIGN]) == 0
    assert "reefed tests only" in capsys.readouterr().out


def test_predict_prints_each_stage_interval_from_the_table(table, tmp_path, capsys):
    path = write_functions(table, tmp_path / "table.csv")
    _predict_prints_stage_intervals(path, capsys)
    assert main(["predict", "--functions", str(path), *DESIGN, *REEFING, "--json"]) == 0
    import json

    stages = json.loads(capsys.readouterr().out)["stages"]
    for stage in stages:
        interval = stage["max_force_interval"]
        assert interval["low"] < stage["max_force"]["value"] < interval["high"]


@pytest.mark.slow
def test_derive_intervals_then_predict_stage_intervals(tmp_path, capsys):
    out = tmp_path / "table.csv"
    args = ["derive", str(DATASET), "--intervals", "--out", str(out), "--skip-bad"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "with CV+ interval data: 13 folds by condition" in text
    assert "predict's reefed stage peaks" in text and "predict's final stage peaks" in text
    _predict_prints_stage_intervals(out, capsys)


def test_bad_input_exits_2_with_one_line(table, tmp_path, capsys):
    # a table whose stage-kind line does not match its calibration's rows
    path = write_functions(table, tmp_path / "table.csv")
    text = path.read_text().splitlines()
    text = [
        f"# {STAGE_ROWS_KEY}: " + '["final"]'
        if line.startswith(f"# {STAGE_ROWS_KEY}")
        else line
        for line in text
    ]
    broken = tmp_path / "broken.csv"
    broken.write_text("\n".join(text) + "\n")
    assert main(["predict", "--functions", str(broken), *DESIGN, *REEFING]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and STAGE_ROWS_KEY in err[0]
    # too few groups to calibrate from
    few = tmp_path / "few"
    few.mkdir()
    for name in sorted(p.name for p in DATASET.glob("028ft-*.csv"))[:3]:
        (few / name).write_text((DATASET / name).read_text())
    out = tmp_path / "few.csv"
    assert main(["derive", str(few), "--intervals", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at least 5 groups" in err[0]
    assert not out.exists()
