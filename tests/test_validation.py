"""Validation against every test, the report, and leave-one-test-out."""

import numpy as np
import pytest

import parashock as ps
from parashock.forward.reference import solve
from parashock.io.record_write import record_from_result
from parashock.options import ModelOptions
from parashock.validation import history_nrmse, leave_one_out, validate

# the module-scoped fixtures are built once: every test of the module on one worker
pytestmark = pytest.mark.xdist_group("test_validation")


@pytest.fixture(scope="module")
def model_records(truth_pair):
    """Records the model itself made (continuity mode) from the truth pair."""
    from conftest import USAF44

    records = []
    for i, scale in enumerate((0.6, 1.0, 2.0)):
        c = USAF44.replace(suspended_mass=USAF44.suspended_mass * scale)
        run = solve(
            truth_pair,
            c,
            ModelOptions(mode="continuity"),
            t_eval=lambda tf: np.arange(0, 1.5 * tf, 1 / 1000),
        )
        records.append(record_from_result(run, f"M-{i}", film_every=10))
    return records


def test_the_generating_pair_predicts_its_own_records(truth_pair, model_records, data_dir):
    matrix = ps.read_matrix(data_dir / "matrix_valid.csv").records
    report = validate(truth_pair, model_records + matrix)
    t = report.table
    rec = t["kind"] == "record"
    # continuity mode made the records: the history is exact (the model sampled at
    # 1 kHz, written in lbf at full precision); the measured F_max is the largest
    # sample, which misses the continuous peak (a jump at T = 1) by up to 0.05 %
    dev = t["continuity:deviation"][rec]
    assert np.all(dev >= -1e-6) and np.all(dev < 0.05)
    assert np.all(t["continuity:history_nrmse"][rec] < 1e-3)
    np.testing.assert_allclose(
        t["continuity:filling_time_predicted"][rec],
        t["filling_time_measured"][rec],
        rtol=1e-6,
    )
    # peak-only rows: F_max and t_f only
    assert np.all(np.isnan(t["continuity:history_nrmse"][~rec]))
    assert np.all(np.isfinite(t["continuity:deviation"][t["max_force_measured"].notna()]))
    s = report.summary()
    assert s.loc["continuity", "tests"] == len(model_records) + 2  # two rows with F_max


def test_report_columns_follow_the_format(truth_pair, model_records):
    frame = validate(truth_pair, model_records).to_frame("imperial")
    required = [
        "test_id",
        "nominal_diameter [ft]",
        "suspended_weight [lbf]",
        "snatch_velocity [ft/s]",
        "max_force_measured [lbf]",
        "max_force_predicted [lbf]",
        "deviation [%]",
        "filling_time_measured [s]",
        "filling_time_predicted [s]",
        "peak_time_measured [s]",
        "peak_time_predicted [s]",
        "history_nrmse",
    ]
    assert list(frame.columns[: len(required)]) == required
    assert "continuity_deviation [%]" in frame.columns
    measured = frame["max_force_measured [lbf]"]
    expected = 100 * (frame["max_force_predicted [lbf]"] - measured) / measured
    np.testing.assert_allclose(frame["deviation [%]"], expected, rtol=1e-9)
    assert frame["nominal_diameter [ft]"].iloc[0] == pytest.approx(28.0)


def test_history_nrmse_definition(model_records):
    record = model_records[0]
    t, f = record.force_trace()
    assert history_nrmse(record, t, f) == 0.0
    assert history_nrmse(record, t, f + 0.1 * f.max()) == pytest.approx(0.1, rel=1e-12)


def test_table1_text(truth_pair, model_records):
    text = validate(truth_pair, model_records, label="truth").table1()
    assert "Calculated and measured maximum forces (truth)" in text
    assert "RMS deviation" in text and "M-2" in text


@pytest.mark.filterwarnings("ignore:derived from 2 tests:parashock.exceptions.DataWarning")
def test_leave_one_out_predicts_each_test_without_it(truth_pair, model_records):
    from parashock.averaging import derive
    from parashock.extraction import extract

    extractions = [extract(r, method="paper") for r in model_records]
    loo = leave_one_out(extractions, "mean", modes=("continuity",), by="record")
    predicted = loo.table["continuity:max_force_predicted"].to_numpy()
    # each row is the prediction of the pair derived from the other tests alone
    # (solved in a batch of one instead of three: equal to round-off)
    for k, record in enumerate(model_records):
        others = derive(extractions[:k] + extractions[k + 1 :]).functions
        alone = validate(others, [record], modes=("continuity",))
        assert predicted[k] == pytest.approx(
            alone.table["continuity:max_force_predicted"].iloc[0], rel=1e-9
        )
    assert loo.label == "mean, leave-one-test-out"


def test_a_row_without_a_measured_peak_shows_its_prediction(truth_pair):
    from parashock.io import parse_matrix

    text = (
        "test_id,nominal_diameter [ft],suspended_weight [lbf],snatch_velocity [ft/s],"
        "altitude [ft],filling_time [s],max_force [lbf]\n"
        "NEW-1,28,439,225,6075,,\n"
    )
    tests = parse_matrix(text, source="m.csv").records
    report = validate(truth_pair, tests)
    row = next(line for line in report.table1().splitlines() if line.startswith("NEW-1"))
    predicted = report.table["continuity:max_force_predicted"].iloc[0] / 4.4482216152605
    assert "failed" not in row
    assert f"- ({predicted:.4g} lbf)" in row
    # and a report without a label has no empty parentheses in its title
    assert report.table1().splitlines()[0] == "Calculated and measured maximum forces"
