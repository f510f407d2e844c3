"""Sweeps and Monte Carlo dispersions: specs, distributions, Dask execution, outputs."""

import os
import textwrap

import h5py
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import find_dataset, shipped_functions_path
from parashock.forward.batch import solve_batch
from parashock.io import read_matrix
from parashock.io.tables import read_functions
from parashock.options import ModelOptions
from parashock.sweeps import read_spec, sample, sweep
from tests.conftest import DISPERSION

pytestmark = pytest.mark.xdist_group("sweep")

PAIR = read_functions(shipped_functions_path("prescribed_area"))
NOMINAL = """
[nominal]
nominal_diameter = "35 ft"
suspended_weight = "600 lbf"
snatch_velocity = "250 ft/s"
altitude = "5000 ft"
"""


def _spec(tmp_path, body: str, cases=300, sampling="random", name="spec.toml"):
    path = tmp_path / name
    path.write_text(
        f'cases = {cases}\nseed = 11\nsampling = "{sampling}"\n'
        + NOMINAL
        + textwrap.dedent(body)
    )
    return path


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    spec = read_spec(_spec(tmp_path_factory.mktemp("spec"), DISPERSION))
    rows, summary = sweep(PAIR, spec=spec, chunk=64)
    return spec, rows, summary


def test_rows_equal_the_batch_solver(in_process):
    spec, rows, _ = in_process
    from parashock.atmosphere import air_density
    from parashock.conditions import Conditions

    # the cases built here, field by field, from the drawn quantities
    inputs = sample(spec)
    cases = [
        Conditions(
            nominal_diameter=d0,
            suspended_mass=w / 9.80665,
            snatch_velocity=v,
            air_density=float(air_density(h)),
            altitude=h,
        )
        for d0, w, v, h in zip(
            inputs["nominal_diameter"],
            inputs["suspended_weight"],
            inputs["snatch_velocity"],
            inputs["altitude"],
            strict=True,
        )
    ]
    batch = solve_batch(PAIR, cases, ModelOptions(), histories=False)
    np.testing.assert_array_equal(rows["max_force"], batch.max_force)
    np.testing.assert_array_equal(rows["filling_time"], batch.filling_time)
    assert (rows["status"] == "ok").all()
    assert list(rows["case"]) == list(range(300))


def test_identical_whatever_the_chunk_and_the_workers(in_process):
    spec, rows, _ = in_process
    again, _ = sweep(PAIR, spec=spec, chunk=1000)
    pd.testing.assert_frame_equal(again, rows)
    two, _ = sweep(PAIR, spec=spec, chunk=50, workers=2)
    pd.testing.assert_frame_equal(two, rows)


def test_submits_to_a_running_scheduler_by_address(in_process):
    from distributed import Client

    from parashock.cluster import local_cluster

    spec, rows, _ = in_process
    with local_cluster(1) as cluster:
        remote, _ = sweep(PAIR, spec=spec, chunk=100, scheduler=cluster.scheduler_address)
        # the package's workers keep glibc's trim threshold, and one BLAS thread
        with Client(cluster) as client:
            environ = client.run(lambda: dict(os.environ))
    pd.testing.assert_frame_equal(remote, rows)
    (worker,) = environ.values()
    assert "MALLOC_TRIM_THRESHOLD_" not in worker and worker["OMP_NUM_THREADS"] == "1"


def test_outputs_hold_the_rows(in_process, tmp_path):
    spec, rows, _ = in_process
    for suffix in ("parquet", "csv", "h5"):
        path = tmp_path / f"r.{suffix}"
        _, summary = sweep(PAIR, spec=spec, out=path, chunk=70)
        assert summary.path == path and summary.cases == 300
        if suffix == "parquet":
            pd.testing.assert_frame_equal(pd.read_parquet(path), rows)
        elif suffix == "csv":
            back = pd.read_csv(path)  # 17 significant digits: the doubles themselves
            np.testing.assert_array_equal(back["max_force"], rows["max_force"])
        else:
            with h5py.File(path) as h5:
                np.testing.assert_array_equal(h5["sweep/max_force"][:], rows["max_force"])


def test_summary_percentiles_and_influence(in_process):
    _, rows, summary = in_process
    force = rows["max_force"].to_numpy()
    assert summary.percentiles[99.0] == pytest.approx(np.percentile(force, 99))
    assert summary.worst["max_force"] == force.max()
    # F_max grows as v_s^2: the snatch velocity ranks first
    assert (
        max(summary.influence, key=lambda k: abs(summary.influence[k])) == "snatch_velocity"
    )


def test_a_design_table_sweeps_its_rows(tmp_path):
    matrix = read_matrix(find_dataset("usaf-synthetic") / "peak-only.csv")
    rows, _ = sweep(PAIR, matrix)
    conditions = [r.conditions for r in matrix.records]
    batch = solve_batch(PAIR, conditions, ModelOptions(), histories=False)
    np.testing.assert_array_equal(rows["max_force"], batch.max_force)
    assert list(rows["test_id"]) == [r.test_id for r in matrix.records]


# -------------------------------------------------------------- distributions


def test_each_distribution_has_its_moments(tmp_path):
    # 20,000 random draws: sample means within 4 standard errors
    body = """
    [vary.suspended_weight]
    distribution = "normal"
    mean = "600 lbf"
    std = "30 lbf"
    [vary.snatch_velocity]
    distribution = "uniform"
    low = "200 ft/s"
    high = "300 ft/s"
    [vary.altitude]
    distribution = "triangular"
    low = "0 ft"
    mode = "1000 ft"
    high = "4000 ft"
    [vary.drag_coefficient]
    distribution = "lognormal"
    median = 0.8
    sigma = 0.1
    [vary.nominal_diameter]
    distribution = "list"
    values = ["30 ft", "35 ft", "40 ft"]
    weights = [1, 2, 1]
    """
    n = 20_000
    draws = sample(read_spec(_spec(tmp_path, body, cases=n)))
    lbf, fps, ft = 4.4482216152605, 0.3048, 0.3048
    w = draws["suspended_weight"] / lbf
    assert abs(w.mean() - 600) < 4 * 30 / np.sqrt(n)
    assert w.std() == pytest.approx(30, rel=0.03)
    v = draws["snatch_velocity"] / fps
    assert abs(v.mean() - 250) < 4 * (100 / np.sqrt(12)) / np.sqrt(n)
    assert v.min() >= 200 - 1e-9 and v.max() <= 300 + 1e-9
    h = draws["altitude"] / ft
    mean, sd = stats.triang(0.25, loc=0, scale=4000).stats()
    assert abs(h.mean() - mean) < 4 * np.sqrt(sd) / np.sqrt(n)
    cd = draws["drag_coefficient"]
    assert np.median(cd) == pytest.approx(0.8, rel=0.01)
    assert np.log(cd).std() == pytest.approx(0.1, rel=0.03)
    share = (draws["nominal_diameter"] / ft).round(6).value_counts(normalize=True)
    assert share[35.0] == pytest.approx(0.5, abs=4 * np.sqrt(0.25 / n))


@pytest.mark.parametrize("sampling", ["lhs", "sobol"])
def test_quasi_random_samplings_fill_the_strata(tmp_path, sampling):
    body = """
    [vary.snatch_velocity]
    distribution = "uniform"
    low = "0 ft/s"
    high = "1 ft/s"
    """
    n = 256
    u = sample(read_spec(_spec(tmp_path, body, cases=n, sampling=sampling)))
    strata = np.floor(u["snatch_velocity"].to_numpy() / 0.3048 * n).astype(int)
    # a Latin hypercube (and a scrambled Sobol' set of 2^8 points) has one point in
    # each of the n equal strata of every coordinate
    assert sorted(strata) == list(range(n))


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("body", "word"),
    [
        ('[vary.snatch_velocity]\ndistribution = "gamma"\n', "gamma"),
        ('[vary.suspended_weight]\ndistribution = "normal"\nstd = "-3 lbf"\n', "> 0"),
        ('[vary.colour]\ndistribution = "uniform"\nlow = 1\nhigh = 2\n', "colour"),
        ('[vary.snatch_velocity]\ndistribution = "uniform"\nlow = "3 ft"\nhigh = "4 ft"\n',
         "velocity"),
        # a sigma of 1e999 (the long fuzz campaign's): inf, and the draws with it
        ('[vary.parachute_weight]\ndistribution = "lognormal"\nmedian = "20 lbf"\n'
         'sigma = 1e999\n', "finite sigma"),
        ('[vary.parachute_weight]\ndistribution = "lognormal"\nmedian = "20 lbf"\n'
         'sigma = 50\n', "sigma <= 5"),
    ],
)  # fmt: skip
def test_bad_spec_exits_2_and_writes_nothing(tmp_path, capsys, body, word):
    spec = _spec(tmp_path, body)
    out = tmp_path / "r.parquet"
    assert main(["sweep", "--monte-carlo", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert word in err and "spec.toml" in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_unreachable_scheduler_exits_2_and_writes_nothing(tmp_path, capsys, monkeypatch):
    # nothing listens on port 9: the client gives up after its timeout (2 s here)
    monkeypatch.setattr("parashock.cluster.SCHEDULER_TIMEOUT", "2s")
    spec = _spec(tmp_path, DISPERSION, cases=10)
    out = tmp_path / "r.csv"
    arguments = ["sweep", "--monte-carlo", str(spec), "--scheduler", "tcp://127.0.0.1:9"]
    code = main([*arguments, "--out", str(out)])
    assert code == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not out.exists()


def test_cli_sweep_prints_the_summary(tmp_path, capsys):
    spec = _spec(tmp_path, DISPERSION, cases=200)
    out, plot = tmp_path / "r.parquet", tmp_path / "r.png"
    assert (
        main(["sweep", "--monte-carlo", str(spec), "--out", str(out), "--plot", str(plot)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "P99.9" in printed and "worst case" in printed and "snatch_velocity" in printed
    frame = pd.read_parquet(out)
    assert "max_force" in frame and len(frame) == 200
    import json

    import pyarrow.parquet as pq

    units = json.loads(pq.read_schema(out).metadata[b"parashock_units"])
    assert units["max_force"] == "N" and units["snatch_velocity"] == "m/s"
    assert plot.stat().st_size > 10_000
    with pytest.raises(exc.OptionsError, match="chunk"):
        sweep(PAIR, spec=read_spec(spec), chunk=0)
