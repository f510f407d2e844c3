"""The manufactured reference dataset: reproducibility, coverage, calibration."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock.synth.generator import MATRIX_PLANS, PLANS, calibration, generate_dataset

# the module-scoped fixtures are built once: every test of the module on one worker
pytestmark = pytest.mark.xdist_group("test_generator")

DATASET = Path(__file__).resolve().parents[1] / "datasets" / "usaf-synthetic"


@pytest.fixture(scope="module")
def dataset():
    # pytest runs with filterwarnings = error: reading must not warn
    return ps.read_dataset(DATASET)


@pytest.fixture(scope="module")
def truth():
    return json.loads((DATASET / "truth.json").read_text())


@pytest.mark.slow
def test_regeneration_is_byte_for_byte(tmp_path):
    # a wind-tunnel model, a test-44 repeat and a heavy-load drop
    ids = ["003ft-0.5lb-070fps-B", "028ft-439lb-225fps-C", "012ft-2000lb-300fps-A"]
    generate_dataset(tmp_path, only=ids)
    for test_id in ids:
        assert (tmp_path / f"{test_id}.csv").read_bytes() == (
            DATASET / f"{test_id}.csv"
        ).read_bytes(), test_id


def test_every_planned_test_is_shipped(dataset):
    assert len(dataset.records) >= 40
    assert sorted(r.test_id for r in dataset.records) == sorted(p.test_id for p in PLANS)
    (matrix,) = dataset.matrices
    assert [r.test_id for r in matrix.records] == [p.test_id for p in MATRIX_PLANS]
    assert sum(r.conditions.filling_time is None for r in matrix.records) == 4


def test_coverage_of_the_papers_range(dataset):
    records = dataset.records
    d0 = [r.conditions.nominal_diameter / 0.3048 for r in records]
    w = [r.conditions.suspended_weight / 4.4482216152605 for r in records]
    vs = [r.conditions.snatch_velocity / 0.3048 for r in records]
    assert min(d0) == pytest.approx(3) and max(d0) == pytest.approx(100)
    assert min(w) == pytest.approx(0.5) and max(w) >= 5400
    assert min(vs) == pytest.approx(50) and max(vs) == pytest.approx(360)
    tunnel = [r for r in records if r.conditions.trajectory == "fixed"]
    assert all(
        r.conditions.altitude == 0 and round(d0_ft) == 3
        for r in tunnel
        for d0_ft in [r.conditions.nominal_diameter / 0.3048]
    )
    assert len(tunnel) >= 8 and len(records) - len(tunnel) >= 30
    # the nine Table 1 conditions and test 44's, with repeats
    conditions = {
        (round(a), round(b, 1), round(c)) for a, b, c in zip(d0, w, vs, strict=True)
    }
    table1 = {
        (3, 0.5, 50),
        (3, 0.5, 70),
        (3, 0.5, 85),
        (28, 200, 225),
        (28, 200, 306),
        (64, 2200, 205),
        (64, 2200, 240),
        (100, 4550, 184),
        (100, 5410, 156),
    }
    assert table1 <= conditions and (28, 439, 225) in conditions
    t44 = [r for r in records if r.test_id.startswith("028ft-439lb-225fps")]
    assert len(t44) == 3 and all(r.header["altitude"] == "6075 ft" for r in t44)


def test_records_look_like_measurements(dataset):
    for record in dataset.records:
        t, f = record.force_trace()
        ta, sa = record.area_trace()
        rate = 1 / np.median(np.diff(t))
        frames = 1 / np.median(np.diff(ta))
        assert rate == pytest.approx(round(rate), rel=1e-6) and 500 <= round(rate) <= 2000
        assert 24 * 0.9 <= frames <= 64 * 1.1  # film frames on the load-cell clock
        assert ta[0] <= 0.05 * record.conditions.filling_time
        assert ta[-1] >= record.conditions.filling_time  # film beyond the fill


def test_calibration_against_published_facts(truth):
    cal = calibration(truth)
    # USAF test 44: t_f = 0.93 s; within 10 percent (truth and as recorded)
    assert cal["test44_count"] == 3
    assert cal["test44_filling_time_truth"] == pytest.approx(0.93, rel=0.10)
    assert cal["test44_filling_time_recorded"] == pytest.approx(0.93, rel=0.10)
    # heavy loads: Knacke's n = 8 for solid flat circular canopies; here 12 % below it
    # (tied to test 44's t_f in this model, see the dataset README)
    assert cal["heavy_count"] == 4
    assert cal["heavy_filling_distance_truth"] == pytest.approx(8.0, rel=0.15)
    # C_D0 = C_Dp Sp_max / S0 about 0.75
    mean, low, high = cal["drag_coefficient_nominal"]
    nominal = 1.786 * 0.420
    assert mean == pytest.approx(0.75, abs=0.01)
    assert nominal * 0.95 - 1e-9 <= low and high <= nominal * 1.05 + 1e-9


def test_recorded_filling_time_is_the_truth_measured(dataset, truth):
    by_id = {t["test_id"]: t for t in truth["tests"]}
    for record in dataset.records:
        t = by_id[record.test_id]
        assert record.conditions.filling_time == pytest.approx(t["filling_time"], rel=0.05)
        assert math.isclose(record.conditions.filling_time, t["filling_time_recorded"])
    # the measured peak is the true peak within the noise and the filter: white
    # noise of at most 1.5 % of the peak through a low-pass at fs/5 leaves ~1 %
    # (sigma), whose largest sample near the peak is a few sigma: 3 % RMS over the
    # records; single light-load records, whose sharp snatch peak the filter
    # attenuates, reach more (a 10 % bound)
    deviation = np.array(
        [
            record.max_force / (by_id[record.test_id]["max_force_lbf"] * 4.4482216152605)
            - 1
            for record in dataset.records
        ]
    )
    assert np.sqrt(np.mean(deviation**2)) <= 0.03
    assert np.max(np.abs(deviation)) <= 0.10
