"""Extraction of the input functions from one record, and its round trips."""

import numpy as np
import pytest

import parashock as ps
from parashock.exceptions import ExtractionError
from parashock.extraction import EXTRACTION_COLUMNS, extract
from parashock.forward.reference import solve
from parashock.io.record_write import make_record, record_from_result
from parashock.options import ModelOptions

# the module-scoped fixtures are built once: every test of the module on one worker
pytestmark = pytest.mark.xdist_group("test_extraction")

T_B = 0.15


def _load_cell(tf):
    return np.arange(0.0, 1.5 * tf, 1 / 2000)  # a 2 kHz load cell


@pytest.fixture(scope="module")
def continuity_record(truth_pair):
    from conftest import USAF44

    run = solve(truth_pair, USAF44, ModelOptions(mode="continuity"), t_eval=_load_cell)
    # film every 10th sample: 200 frames per second
    return run, record_from_result(run, "RT-continuity", film_every=10)


@pytest.fixture(scope="module")
def prescribed_record(truth_pair):
    from conftest import USAF44

    run = solve(truth_pair, USAF44, t_eval=_load_cell)
    return run, record_from_result(run, "RT-prescribed", film_every=10)


def test_continuity_round_trip_gives_back_phi_area_and_velocity(
    truth_pair, continuity_record
):
    run, record = continuity_record
    ex = extract(record, method="paper")
    T = ex.table["T"].to_numpy()
    h = run.history
    late = T >= T_B
    phi_error = np.max(np.abs(ex.table["inflow_ratio"][late] - truth_pair.inflow(T[late])))
    area_error = np.max(
        np.abs(ex.table["area_ratio"] - np.interp(T, h["T"], h["area_ratio"]))
    )
    v_true = np.interp(T, h["T"], h["velocity"]) / record.conditions.snatch_velocity
    v_error = np.max(np.abs(ex.table["velocity_ratio"] / v_true - 1))
    assert phi_error < 1e-2
    assert area_error < 1e-3
    assert v_error < 1e-3


def test_prescribed_round_trip_gives_back_area_and_filling_time(
    truth_pair, prescribed_record
):
    run, record = prescribed_record
    ex = extract(record, method="paper")
    T = ex.table["T"].to_numpy()
    assert np.max(np.abs(ex.table["area_ratio"] - truth_pair.area(T))) < 1e-3
    # the extracted phi returns the record's t_f through the continuity integral
    again = solve(ex.functions(), record.conditions.replace(filling_time=None))
    assert again.filling_time == pytest.approx(run.filling_time, rel=1e-4)


def test_paper_eq7_velocity_differs_under_gravity(prescribed_record):
    _, record = prescribed_record
    default = extract(record, method="paper")
    paper = extract(record, velocity="paper_eq7", method="paper")
    # horizontal deployment: the path bends down and gravity adds speed the paper's
    # form misses, so its velocity is lower at the end of the fill
    assert paper.table["velocity_ratio"].iloc[-1] < default.table["velocity_ratio"].iloc[-1]


def test_table_and_diagnostics(continuity_record):
    _, record = continuity_record
    ex = extract(record, method="paper")
    assert list(ex.table.columns) == list(EXTRACTION_COLUMNS)
    assert ex.table["blended"].sum() == 15 and ex.table["inflow_ratio"].iloc[0] == 1.0
    d = ex.diagnostics()
    assert d["area_fit_monotone"] and 2 <= d["force_fit_degree"] <= d["force_fit_cap"]
    # noise-free samples are taken as exact, and the fit leaves residual freedom
    assert d["area_fit_exact"] and d["area_fit_edf"] < d["area_fit_samples"]
    f = ex.functions()
    assert f.area(1.0) == pytest.approx(1.0)


def _header(**changes):
    header = {
        "test_id": "X",
        "nominal_diameter": "28 ft",
        "suspended_weight": "439 lbf",
        "snatch_velocity": "225 ft/s",
        "altitude": "6075 ft",
        "filling_time": "0.93 s",
    }
    header.update(changes)
    return {k: v for k, v in header.items() if v is not None}


def test_force_only_record_is_refused_by_the_inflow_step():
    t = np.linspace(0, 1.4, 300)
    record = make_record(
        _header(), {"time": ("s", t), "force": ("lbf", 1000 * np.sin(t) ** 2)}
    )
    with pytest.raises(ExtractionError, match="force only"):
        extract(record, method="paper")


def _ramp_record(end_time, **header):
    """A force ramp with film every tenth sample, up to ``end_time`` [s]."""
    t = np.linspace(0, end_time, 300)
    area = np.where(np.arange(300) % 10 == 0, 10 + 200 * t**2, np.nan)
    return make_record(
        _header(**header),
        {"time": ("s", t), "force": ("lbf", 1000 * t), "projected_area": ("ft^2", area)},
    )


def test_area_samples_must_reach_the_filling_time():
    with pytest.raises(ExtractionError, match="up to T = 1"):
        extract(_ramp_record(0.8))


def test_filling_time_is_required():
    with pytest.raises(ExtractionError, match="filling_time"):
        extract(_ramp_record(1.4, filling_time=None))


def test_matrix_row_is_refused(data_dir):
    row = ps.read_matrix(data_dir / "matrix_valid.csv").records[0]
    with pytest.raises(ExtractionError, match="force samples"):
        extract(row)


def test_pre_trigger_rows_are_left_out_of_the_fit_with_a_warning(continuity_record):
    import warnings

    import pandas as pd

    from parashock.exceptions import DataWarning

    _, record = continuity_record
    data = record.table.copy()
    # 50 rows of load-cell data before the snatch (time < 0), some with film
    pre = data.iloc[:50].copy()
    pre["time"] = pre["time"] - data["time"].iloc[50] - 1e-3
    shifted = pd.concat([pre, data], ignore_index=True)
    columns = {k: (record.units[k], shifted[k].to_numpy()) for k in shifted.columns}
    with_pre = make_record(record.header, columns, source="pre.csv")
    with pytest.warns(DataWarning, match="50 rows at negative time"):
        result = extract(with_pre, method="paper")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clean = extract(record, method="paper")
    # the rows before time zero change nothing of the extraction
    np.testing.assert_allclose(
        result.table["inflow_ratio"], clean.table["inflow_ratio"], rtol=1e-9
    )
