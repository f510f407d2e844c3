"""Extraction on realistic records: sparse noisy film, own full-open area, t_f error.

Both extractions are checked against each record's own truth: the paper's (fast,
in the default run) and the joint fit of force and film (the default extraction,
37 s for the 32 records: behind the ``slow`` marker, which CI runs).

The records of ``datasets/usaf-realistic`` depart from the toolkit's model as real
data do (docs: the dataset's README): each canopy has its own Sp_max/S0 (0.36-0.48)
and C_Dp, the film has 3 % reading noise at 24-64 frames per second (5-294 frames a
fill), the load cell 1.5 % white and 1 % low-frequency noise, the recorded t_f a
3 % error. Their truth (truth.json) is independent of the shipped dataset's. The
area fit's smoothing (``DERIVATIVE_SMOOTHING``) was chosen on these records, so the
phi figures below are in sample for that one constant; an independent set (seed
2027, ``parashock synth --realistic --seed 2027``) gave a median of 0.050 and a worst
of 0.110.
"""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock.exceptions import ExtractionError
from parashock.extraction.areafit import fit_area
from parashock.io.fields import record_from_parts
from parashock.synth.generator import Draw, truth_inflow

pytestmark = pytest.mark.xdist_group("test_realistic")

DATASET = Path(__file__).resolve().parents[1] / "datasets" / "usaf-realistic"


def _truth():
    return {
        t["test_id"]: t for t in json.loads((DATASET / "truth.json").read_text())["tests"]
    }


@pytest.fixture(scope="module")
def realistic():
    truth = _truth()
    with warnings.catch_warnings():
        # force fits at the degree limit would warn; none of these records do
        warnings.simplefilter("error")
        records = ps.read_dataset(DATASET).records
        return [(r, ps.extract(r, method="paper"), truth[r.test_id]) for r in records]


@pytest.fixture(scope="module")
def joint():
    truth = _truth()
    records = ps.read_dataset(DATASET).records
    return [
        (r, ps.extract(r, method="joint", bands=True), truth[r.test_id]) for r in records
    ]


def _worst_errors(results):
    worst = []
    for _, e, truth in results:
        phi_true = truth_inflow(Draw(**truth["draw"]))(e.table["T"].to_numpy())
        window = _window(e.table)
        worst.append(np.max(np.abs(e.table["inflow_ratio"].to_numpy() - phi_true)[window]))
    return np.array(worst)


def _coverage(results):
    inside = []
    for _, e, truth in results:
        t = e.table
        phi_true = truth_inflow(Draw(**truth["draw"]))(t["T"].to_numpy())
        w = _window(t)
        low, high = t["inflow_ratio_low"].to_numpy(), t["inflow_ratio_high"].to_numpy()
        assert np.all(low <= high) and np.all(np.isfinite(low[w]))
        a_low, a_high = t["area_ratio_low"].to_numpy(), t["area_ratio_high"].to_numpy()
        assert np.all(a_low <= a_high)
        inside.append(np.mean((phi_true[w] >= low[w]) & (phi_true[w] <= high[w])))
    return float(np.mean(inside))


def _window(table):
    T = table["T"].to_numpy()
    return (T >= 0.2) & (T <= 0.95)


def test_every_realistic_record_is_extracted(realistic):
    assert len(realistic) == 32


def test_paper_phi_within_the_bounds_of_each_tests_truth(realistic):
    worst = _worst_errors(realistic)
    # bounds of the extraction's specification: median 0.06, worst 0.12 (measured
    # 0.058 and 0.115; in sample for the smoothing constant, see above)
    assert np.median(worst) <= 0.06
    assert np.max(worst) <= 0.12


@pytest.mark.slow
def test_joint_extraction_is_closer_to_the_truth_and_its_bands_cover_it(joint, realistic):
    worst = _worst_errors(joint)
    # measured: median 0.036, worst 0.083 (paper: 0.058, 0.115)
    assert np.median(worst) <= 0.045
    assert np.max(worst) <= 0.10
    assert np.median(worst) < np.median(_worst_errors(realistic))
    # calibrated on these records to 0.90 (options.COVARIANCE_CALIBRATION); at least 0.80
    assert 0.85 <= _coverage(joint) <= 0.95
    # the fit finds the filling time the film and force show, not the recorded one
    tf_errors = [
        e.settings["joint_filling_time"] / truth["filling_time"] - 1
        for _, e, truth in joint
    ]
    recorded = [
        r.conditions.filling_time / truth["filling_time"] - 1 for r, _, truth in joint
    ]
    # RMS: 1.5 % against the recorded t_f's 3.0 %
    assert np.sqrt(np.mean(np.square(tf_errors))) < 0.6 * np.sqrt(
        np.mean(np.square(recorded))
    )


def test_full_open_area_is_measured_from_the_film_plateau(realistic):
    errors = []
    for r, e, truth in realistic:
        d = e.diagnostics()
        if d["full_open_area_source"] != "film":
            continue
        errors.append(d["full_open_area_ratio"] / truth["draw"]["full_open_area_ratio"] - 1)
        # the record as read states none; the extraction's record carries the film's
        assert r.conditions.full_open_area_ratio is None
        assert e.record.conditions.full_open_area_ratio == d["full_open_area_ratio"]
    # the plateau's mean of 10-150 frames with 3 % noise, and a t_f 3 % off: 1 % RMS
    assert len(errors) >= 28
    assert np.sqrt(np.mean(np.square(errors))) < 0.015
    assert np.max(np.abs(errors)) < 0.05


def test_paper_bands_are_the_functions_own_and_nest_by_level(realistic):
    for r, plain, _ in realistic[::16]:
        wide = ps.extract(r, method="paper", bands=True)
        narrow = ps.extract(r, method="paper", bands=True, band_level=0.5)
        np.testing.assert_array_equal(
            plain.table["inflow_ratio"], wide.table["inflow_ratio"]
        )
        assert wide.settings["band_level"] == 0.9 and narrow.settings["band_level"] == 0.5
        # the same resamples (one seed): the 50 % band lies inside the 90 % one
        for name in ("area_ratio", "velocity_ratio", "inflow_ratio"):
            assert np.all(wide.table[f"{name}_low"] <= narrow.table[f"{name}_low"] + 1e-12)
            assert np.all(
                narrow.table[f"{name}_high"] <= wide.table[f"{name}_high"] + 1e-12
            )
            assert np.all(narrow.table[f"{name}_low"] <= narrow.table[f"{name}_high"])


@pytest.mark.slow
def test_paper_bands_cover_the_truth_at_their_level(realistic):
    banded = [(r, ps.extract(r, method="paper", bands=True), t) for r, _, t in realistic]
    # calibrated on these records to 0.90 (options.BOOTSTRAP_CALIBRATION; seed 2027: see
    # the README); the specification asks at least 0.80
    assert 0.85 <= _coverage(banded) <= 0.95


def test_short_fills_fit_below_the_sample_count_near_the_film_noise(realistic):
    short = [(r, e) for r, e, _ in realistic if e.area_fit.n_samples <= 9]
    assert len(short) >= 3
    for r, e in short:
        fit = e.area_fit
        assert fit.effective_dof < fit.n_samples - 1, r.test_id
        assert not fit.exact
        # 3 % film noise: the estimate within a factor 2 of it
        assert 0.015 <= fit.noise <= 0.06, (r.test_id, fit.noise)


def test_few_noisy_frames_alone_give_an_honest_noise_estimate():
    rng = np.random.default_rng(11)
    estimates = []
    for _ in range(40):
        T = np.sort(rng.uniform(0, 1, 6))
        T[0] = 0.0
        sp = 0.3 * np.exp(6 * (T - 1)) * (1 + rng.normal(0, 0.03, T.size))
        fit = fit_area(T, sp)
        assert fit.effective_dof < T.size - 1 and not fit.exact
        estimates.append(fit.noise)
    # noise = sqrt(RSS / (n - edf)) with 6 samples: its median within a factor 2
    assert 0.015 <= np.median(estimates) <= 0.06


def _sparse_record(record):
    """The record with its film frames up to t_f cut to the first three."""
    t, _ = record.area_trace()
    tf = record.conditions.filling_time
    early = t[t <= tf][3:]
    table = record.table.copy()
    table.loc[table["time"].isin(early), "projected_area"] = np.nan
    return record_from_parts(
        record.header, table, record.units, record.labels, source="sparse.csv"
    )


def test_fewer_than_four_frames_before_the_fill_ends_are_refused(tmp_path):
    sparse = _sparse_record(ps.read_record(DATASET / "028ft-439lb-225fps-RA.csv"))
    with pytest.raises(ExtractionError, match="at least 4 film frames .* found 3"):
        ps.extract(sparse)
    out = tmp_path / "out"
    path = tmp_path / "sparse.csv"
    ps.write_record(sparse, path)
    from parashock.cli import main

    assert main(["extract", str(path), "--out", str(out)]) == 2
    assert not out.exists() or not any(out.iterdir())


def test_joint_extraction_of_one_record_beats_the_paper_on_a_short_t_f(realistic):
    # the recorded t_f of this drop is 6 % long (the clip of its 3 % error)
    r, paper, truth = next(x for x in realistic if x[0].test_id == "100ft-4550lb-184fps-RA")
    joint = ps.extract(r, method="joint")
    assert joint.settings["extraction"] == "joint"
    tf_true = truth["filling_time"]
    assert r.conditions.filling_time / tf_true - 1 == pytest.approx(0.06, abs=0.01)
    assert joint.settings["joint_filling_time"] == pytest.approx(tf_true, rel=0.01)
    phi_true = truth_inflow(Draw(**truth["draw"]))(joint.table["T"].to_numpy())
    w = _window(joint.table)
    err_joint = np.max(np.abs(joint.table["inflow_ratio"].to_numpy() - phi_true)[w])
    err_paper = np.max(np.abs(paper.table["inflow_ratio"].to_numpy() - phi_true)[w])
    assert err_joint < 0.04 < 0.1 < err_paper  # measured 0.028 and 0.121
    assert np.all(np.diff(joint.table["area_ratio"].to_numpy()) >= -1e-9)
    assert joint.table["area_ratio"].iloc[-1] == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ps.exceptions.OptionsError, match="method"):
        ps.extract(r, method="film")


def test_records_fitted_together_are_fitted_as_alone(realistic):
    # lockstep: each record's joint fit depends on its own data only
    chosen = [r for r, _, _ in realistic if r.test_id.startswith(("005ft", "012ft-15"))]
    assert len(chosen) == 2
    sparse = _sparse_record(chosen[0])
    together = ps.extract_many([chosen[0], sparse, chosen[1]], errors="report")
    assert isinstance(together[1], ExtractionError) and "found 3" in str(together[1])
    for record, result in zip(chosen, (together[0], together[2]), strict=True):
        alone = ps.extract(record)
        np.testing.assert_array_equal(
            alone.table["inflow_ratio"].to_numpy(), result.table["inflow_ratio"].to_numpy()
        )
        assert alone.settings["joint_filling_time"] == result.settings["joint_filling_time"]
    with pytest.raises(ExtractionError, match="found 3"):
        ps.extract_many([chosen[0], sparse])
