"""derive and validate on the command line, and the shipped unique functions."""

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import PREDICT_44

import parashock as ps
from parashock.cli import main
from parashock.data import SHIPPED_FUNCTIONS, shipped_functions_path
from parashock.io.tables import read_functions

DATASET = Path(__file__).resolve().parents[1] / "datasets" / "usaf-synthetic"
SUBSET = [
    "003ft-0.5lb-070fps-A",
    "028ft-439lb-225fps-A",
    "064ft-2200lb-205fps-A",
    "100ft-5410lb-156fps-A",
]


@pytest.fixture
def small(tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    for test_id in SUBSET:
        shutil.copy(DATASET / f"{test_id}.csv", folder)
    shutil.copy(DATASET / "peak-only.csv", folder)
    return folder


def test_derive_then_validate(small, tmp_path, capsys):
    table = tmp_path / "f.csv"
    assert (
        main(
            [
                "derive",
                str(small),
                "--method",
                "select",
                "--mode",
                "continuity",
                "--out",
                str(table),
                "--figure",
                str(tmp_path / "f.png"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "selected:" in out and (tmp_path / "f.png").stat().st_size > 10_000
    pair = read_functions(table)
    assert pair.metadata["method"] == "select" and pair.metadata["mode"] == "continuity"
    assert pair.metadata["tests"].split(", ") == SUBSET
    report = tmp_path / "r.csv"
    assert (
        main(
            [
                "validate",
                str(small),
                "--functions",
                str(table),
                "--mode",
                "both",
                "--out",
                str(report),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "Calculated and measured maximum forces" in text and "RMS deviation" in text
    frame = pd.read_csv(report)
    assert len(frame) == len(SUBSET) + 20  # records and the peak-only rows
    assert {"deviation [%]", "continuity_deviation [%]", "history_nrmse"} <= set(
        frame.columns
    )
    assert set(frame["kind"]) == {"record", "matrix"}


def test_malformed_record_stops_or_is_skipped(small, tmp_path, capsys):
    bad = small / "zz-bad.csv"
    text = (small / f"{SUBSET[0]}.csv").read_text().replace("# test_id: ", "# test_id: X")
    bad.write_text(text.replace("0.001,", "0.00x,", 1))
    table, report = tmp_path / "f.csv", tmp_path / "r.csv"
    paper = ["--extraction", "paper"]  # what is checked here is the input handling
    assert main(["derive", str(small), "--out", str(table), *paper]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "zz-bad.csv" in err[0]
    assert not table.exists()
    assert main(["derive", str(small), "--out", str(table), "--skip-bad", *paper]) == 0
    assert "skipped" in capsys.readouterr().out and table.exists()
    assert (
        main(["validate", str(small), "--functions", str(table), "--out", str(report)]) == 2
    )
    assert not report.exists()
    assert (
        main(
            [
                "validate",
                str(small),
                "--functions",
                str(table),
                "--out",
                str(report),
                "--skip-bad",
            ]
        )
        == 0
    )
    frame = pd.read_csv(report)
    skipped = frame[frame["kind"] == "skipped"]
    assert list(skipped["test_id"]) == ["zz-bad"] and "0.00x" in skipped["note"].iloc[0]


def test_leave_one_out_on_the_command_line(small, tmp_path, capsys):
    report = tmp_path / "loo.csv"
    assert (
        main(
            [
                "validate",
                str(small),
                "--loo",
                "mean",
                "--mode",
                "continuity",
                "--extraction",
                "paper",
                "--out",
                str(report),
            ]
        )
        == 0
    )
    # grouped by conditions by default; --loo-by record leaves one record out
    assert "leave-one-condition-out" in capsys.readouterr().out
    assert len(pd.read_csv(report)) == len(SUBSET)
    arguments = ["validate", str(small), "--loo", "mean", "--loo-by", "record"]
    arguments += ["--extraction", "paper"]
    assert main([*arguments, "--mode", "continuity", "--out", str(report)]) == 0
    assert "leave-one-test-out" in capsys.readouterr().out


def test_validate_reports_the_classic_methods_beside_the_model(small, tmp_path, capsys):
    from parashock.baselines import classic_estimates
    from parashock.extraction.fullopen import with_full_open_areas
    from parashock.io import read_dataset

    report, figures = tmp_path / "r.csv", tmp_path / "figs"
    args = ["validate", str(small), "--mode", "both", "--baselines", "--out", str(report)]
    assert main([*args, "--figures", str(figures)]) == 0
    text = capsys.readouterr().out
    assert "Pflanz: RMS deviation" in text and "Knacke: RMS deviation" in text
    frame = pd.read_csv(report)
    tests = with_full_open_areas(read_dataset(small))  # each test's Sp_max, as validate
    expected = classic_estimates([t.conditions for t in tests])
    lbf = 4.4482216152605
    for name in ("pflanz", "knacke"):
        np.testing.assert_allclose(
            frame[f"max_force_{name} [lbf]"], expected[name].max_force / lbf, rtol=1e-5
        )
        measured = frame["max_force_measured [lbf]"]
        np.testing.assert_allclose(
            frame[f"deviation_{name} [%]"],
            100 * (frame[f"max_force_{name} [lbf]"] - measured) / measured,
            atol=2e-3,  # percent; the report writes 6 significant digits
        )
    assert (figures / "opening-force-chart.png").stat().st_size > 10_000


def test_validate_and_predict_use_the_shipped_tables(small, tmp_path, capsys):
    assert all(shipped_functions_path(m) is not None for m in SHIPPED_FUNCTIONS)
    assert (
        main(["validate", str(small), "--mode", "both", "--out", str(tmp_path / "r.csv")])
        == 0
    )
    text = capsys.readouterr().out
    for path in SHIPPED_FUNCTIONS.values():
        assert path.name in text
    assert main([*PREDICT_44, "--json"]) == 0
    assert str(SHIPPED_FUNCTIONS["prescribed_area"]) in capsys.readouterr().out


@pytest.fixture(scope="module")
def shipped_extractions():
    """The dataset's extractions as the shipped tables were derived (the default)."""
    return ps.extract_many(ps.read_dataset(DATASET).records)


@pytest.mark.slow
@pytest.mark.xdist_group("shipped_tables")  # one worker: the extractions once
@pytest.mark.parametrize("mode", list(SHIPPED_FUNCTIONS))
def test_shipped_tables_regenerate(mode, tmp_path, shipped_extractions):
    """The shipped table is what its documented command makes from the dataset."""
    from parashock.data.__main__ import main as regenerate

    shipped = read_functions(SHIPPED_FUNCTIONS[mode])
    target = tmp_path / SHIPPED_FUNCTIONS[mode].name
    # the pair only: its interval data (30 more fits) are checked on one fold below
    args = [str(DATASET), "--out", str(tmp_path), "--mode", mode, "--no-intervals"]
    assert regenerate(args) == 0
    again = read_functions(target)
    # extraction and fit are deterministic; across platforms the least-squares
    # paths (each record's joint fit, then the fit of the pair) may differ in the
    # last digits: 1e-5, where the pair's own band is ~1e-2 wide
    np.testing.assert_allclose(again.area_ratio, shipped.area_ratio, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(
        again.inflow_ratio, shipped.inflow_ratio, rtol=1e-5, atol=1e-7
    )
    for key in ("method", "mode", "tests"):
        assert again.metadata[key] == shipped.metadata[key]
    # the stored fold of the first condition group (3 repeats of a 3 ft test) is the
    # fit derived without that group. A fold (40 tests) is less determined than the
    # pair: derived on a Dask worker (one BLAS thread, as the shipped folds are) or in
    # a process with two, it differs by 1.9e-4 (measured), against a band of ~1e-2
    from parashock.averaging import derive
    from parashock.intervals import Calibration
    from parashock.options import ModelOptions

    calibration = Calibration.from_table(shipped)
    others = [e for e, g in zip(shipped_extractions, calibration.fold_of, strict=True) if g]
    fold = derive(others, "fit", mode=mode, options=ModelOptions(mode=mode)).functions
    np.testing.assert_allclose(
        fold.area_ratio, calibration.folds[0].area_ratio, rtol=1e-3, atol=1e-7
    )
    np.testing.assert_allclose(
        fold.inflow_ratio, calibration.folds[0].inflow_ratio, rtol=1e-3, atol=1e-7
    )


def test_derive_weighs_the_mean_by_the_tests_bands(small, tmp_path, capsys):
    table = tmp_path / "w.csv"
    args = ["derive", str(small), "--extraction", "paper", "--out", str(table)]
    assert main([*args, "--weights", "inverse-variance"]) == 0
    weighted = read_functions(table)
    assert weighted.metadata["weights"] == "inverse-variance"
    assert main([*args[:-1], str(tmp_path / "e.csv")]) == 0
    equal = read_functions(tmp_path / "e.csv")
    # the weights move the mean, within the tests' range
    assert not np.allclose(weighted.inflow_ratio, equal.inflow_ratio)
    spread = equal.extra["inflow_ratio_std"].to_numpy()
    assert np.all(np.abs(weighted.inflow_ratio - equal.inflow_ratio) <= 3 * spread + 1e-12)
    assert (
        main(
            [
                *args[:-1],
                str(tmp_path / "m.csv"),
                "--method",
                "median",
                "--weights",
                "inverse-variance",
            ]
        )
        == 2
    )
    assert "--weights" in capsys.readouterr().err
    assert not (tmp_path / "m.csv").exists()
