"""The command line: extract and predict (convert is covered with the record I/O)."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import PREDICT_44

import parashock as ps
from parashock.cli import build_parser, main
from parashock.forward.reference import solve
from parashock.io.record_write import record_from_result
from parashock.io.tables import write_functions
from parashock.options import ModelOptions

# the module-scoped fixtures are built once: every test of the module on one worker
pytestmark = pytest.mark.xdist_group("test_cli")

PREDICT = PREDICT_44


@pytest.fixture(scope="module")
def table(truth_pair, tmp_path_factory):
    path = tmp_path_factory.mktemp("f") / "pair.csv"
    write_functions(truth_pair, path)
    return path


@pytest.fixture(scope="module")
def records(truth_pair, tmp_path_factory):
    from conftest import USAF44

    folder = tmp_path_factory.mktemp("records")
    for i, scale in enumerate((1.0, 1.5)):
        c = USAF44.replace(suspended_mass=USAF44.suspended_mass * scale)
        run = solve(
            truth_pair,
            c,
            ModelOptions(mode="continuity"),
            t_eval=lambda tf: np.arange(0, 1.5 * tf, 1 / 1000),
        )
        ps.write_record(
            record_from_result(run, f"SYN-{i}", film_every=20), folder / f"{i}.csv"
        )
    return folder


def test_predict_json(table, capsys):
    assert main([*PREDICT, "--functions", str(table), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"max_force", "peak_time", "filling_time", "opening_force_factor"}
    assert out["max_force"]["unit"] == "lbf" and out["opening_force_factor"]["unit"] == ""
    # the same case through the API, converted independently (1 lbf = 4.4482216152605 N)
    from conftest import USAF44

    from parashock.atmosphere import air_density

    case = USAF44.replace(filling_time=None, air_density=air_density(6075 * 0.3048))
    reference = solve(ps.read_functions(table), case)
    lbf = 4.4482216152605
    assert out["max_force"]["value"] == pytest.approx(reference.max_force / lbf, rel=1e-9)


def test_predict_si_units_and_outputs(table, tmp_path, capsys):
    out, fig = tmp_path / "h.csv", tmp_path / "h.png"
    status = main(
        [
            *PREDICT,
            "--functions",
            str(table),
            "--json",
            "--units",
            "si",
            "--out",
            str(out),
            "--plot",
            str(fig),
            "--mode",
            "continuity",
        ]
    )
    assert status == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["max_force"]["unit"] == "N" and summary["mode"] == "continuity"
    text = out.read_text()
    assert text.startswith("# parashock history v1\n")
    assert "force [N]" in text and fig.stat().st_size > 10_000


def test_predict_imposed_filling_time(table, capsys):
    assert (
        main([*PREDICT, "--functions", str(table), "--json", "--filling-time", "0.93 s"])
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["filling_time"]["value"] == pytest.approx(0.93)
    assert summary["filling_time_source"] == "imposed"


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["--nominal-diameter", "28"], "--nominal-diameter"),
        (["--snatch-velocity", "225 ft"], "--snatch-velocity"),
        (["--suspended-weight", "-3 lbf"], "--suspended-weight"),
        (["--functions", "/nonexistent/table.csv"], "table.csv"),
    ],
)
def test_predict_bad_arguments_exit_2(table, args, word, capsys):
    argv = [*PREDICT, "--functions", str(table), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


def test_predict_without_table_or_required_value(capsys):
    assert main(PREDICT[:-2]) == 2  # no altitude or air density
    assert "altitude" in capsys.readouterr().err


def test_extract_writes_a_table_and_a_figure_per_record(records, tmp_path):
    out = tmp_path / "ex"
    assert main(["extract", str(records), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "SYN-0.csv",
        "SYN-0.png",
        "SYN-1.csv",
        "SYN-1.png",
    ]
    text = (out / "SYN-0.csv").read_text()
    assert text.startswith("# parashock extraction v1\n# test_id: SYN-0\n")
    header = next(line for line in text.splitlines() if not line.startswith("#"))
    assert header.split(",") == [
        "T",
        "force [lbf]",
        "velocity_ratio",
        "projected_area_ratio",
        "area_ratio",
        "inlet_diameter_ratio",
        "inlet_area_ratio",
        "volume_ratio",
        "volume_rate",
        "inflow_ratio",
        "blended",
        "area_ratio_low",
        "area_ratio_high",
        "velocity_ratio_low",
        "velocity_ratio_high",
        "inflow_ratio_low",
        "inflow_ratio_high",
    ]
    assert "# force_fit_degree:" in text and "# area_fit_rms:" in text
    # the default extraction: the joint fit, with its own t_f and the band level
    assert "# extraction: joint\n" in text and "# joint_filling_time:" in text
    assert "# band_level: 0.9\n" in text and "# full_open_area_source: film\n" in text
    table = pd.read_csv(out / "SYN-0.csv", comment="#")
    for name in ("area_ratio", "inflow_ratio"):
        assert (table[f"{name}_low"] <= table[f"{name}_high"]).all()


def test_extract_paper_without_bands_and_bad_levels(records, tmp_path, capsys):
    out = tmp_path / "ex"
    args = ["extract", str(records), "--out", str(out), "--no-plots", "--no-bands"]
    assert main([*args, "--extraction", "paper"]) == 0
    text = (out / "SYN-1.csv").read_text()
    assert "# extraction: paper\n" in text and "inflow_ratio_low" not in text
    b = tmp_path / "b"
    assert main(["extract", str(records), "--out", str(b), "--level", "1.5"]) == 2
    assert "--level" in capsys.readouterr().err
    assert not b.exists()
    bad = ["extract", str(records), "--out", str(tmp_path / "c"), "--extraction", "x"]
    with pytest.raises(SystemExit) as exc:
        main(bad)
    assert exc.value.code == 2


def test_extract_skips_a_force_only_record_with_a_notice(
    records, tmp_path, data_dir, capsys
):
    import shutil

    folder = tmp_path / "in"
    shutil.copytree(records, folder)
    # a force-only record next to the good ones: valid for validate, nothing to
    # extract, so it is skipped with a notice instead of stopping the folder
    force_only = (data_dir / "record_valid.csv").read_text()
    force_only = force_only.replace(",projected_area [ft^2]", "").replace(",10.2", "")
    force_only = force_only.replace(",11.0", "").replace("36.0,\n", "36.0\n")
    (folder / "f.csv").write_text(force_only)
    out = tmp_path / "ex"
    assert main(["extract", str(folder), "--out", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "skipped" in text and "f.csv" in text and "force only" in text
    assert sorted(p.name for p in out.iterdir()) == ["SYN-0.csv", "SYN-1.csv"]
    # a folder of force-only records alone has nothing to extract: exit 2
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "f.csv").write_text(force_only)
    assert main(["extract", str(alone), "--out", str(tmp_path / "ex2")]) == 2
    assert "no record could be extracted" in capsys.readouterr().err


def test_help_lists_only_real_commands():
    result = subprocess.run(
        [sys.executable, "-m", "parashock.cli", "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0
    for name in ("convert", "extract", "predict"):
        assert name in result.stdout


_LOADED = """
import sys
from parashock.cli.app import build_parser, main
try:
    {statement}
except SystemExit:
    pass
print(" ".join(sorted(m for m in sys.modules if m.startswith(("parashock.", "scipy")))))
"""


@pytest.mark.parametrize(
    ("statement", "absent"),
    [
        ("build_parser([])", ("parashock.ingest.events", "parashock.io", "scipy")),
        ("build_parser(['predict'])", ("parashock.ingest.events", "parashock.averaging")),
        ("build_parser(['import'])", ("parashock.averaging", "scipy.signal")),
        ("main(['--help'])", ("parashock.ingest", "parashock.averaging", "scipy")),
        ("main(['predict', '--bogus'])", ("parashock.ingest.events", "scipy.signal")),
    ],
)
def test_a_run_adds_only_its_commands_options(statement, absent):
    """The parser of one command's run loads no module that only others' options need
    (the whole-flight readers' scipy.signal took a second of every command's start)."""
    run = subprocess.run(
        [sys.executable, "-c", _LOADED.format(statement=statement)],
        capture_output=True,
        text=True,
        check=True,
    )
    loaded = set(run.stdout.split())
    assert "parashock.cli.app" in loaded  # the listing sees the parser's own modules
    assert not loaded & set(absent), sorted(loaded & set(absent))


def test_main_configures_the_command_it_runs(capsys):
    """Only the command given is configured, and it still parses its own options."""
    with pytest.raises(SystemExit) as stop:  # argparse's exit
        main([*PREDICT_44, "--not-an-option"])
    assert stop.value.code == 2
    assert "predict: error: unrecognized arguments: --not-an-option" in (
        capsys.readouterr().err
    )
    full, one = build_parser(), build_parser(["predict"])
    assert full.commands["predict"].format_help() == one.commands["predict"].format_help()
    assert "--force-column" not in one.commands["import"].format_help()
    assert "--force-column" in full.commands["import"].format_help()


def test_predict_gives_the_classic_estimates_beside_its_own(table, capsys):
    from conftest import USAF44

    from parashock.atmosphere import air_density
    from parashock.baselines import knacke, pflanz

    assert main([*PREDICT, "--functions", str(table), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["baselines"]
    case = USAF44.replace(filling_time=None, air_density=air_density(6075 * 0.3048))
    lbf = 4.4482216152605
    # no measured t_f: both take Knacke's filling distance, t_f = 8 D0 / v_s
    for name, method in (("pflanz", pflanz), ("knacke", knacke)):
        expected = method(case, filling_distance=8.0)
        item = out[name]
        assert item["max_force"]["unit"] == "lbf"
        assert item["max_force"]["value"] == pytest.approx(
            expected.max_force[0] / lbf, rel=1e-12
        )
        assert item["filling_time"]["value"] == pytest.approx(8 * 28 / 225, rel=1e-12)
        assert item["reduction_factor"] == pytest.approx(expected.reduction_factor[0])
    assert out["knacke"]["opening_force_coefficient"] == 1.7
    # the text form lists them under the model's estimate
    assert main([*PREDICT, "--functions", str(table), "--pflanz-exponent", "1"]) == 0
    text = capsys.readouterr().out
    assert "classic estimates:" in text and "pflanz" in text and "C_x = 1.7" in text


@pytest.mark.parametrize(
    ("option", "word"),
    [("--pflanz-exponent", "exponent n > 0"), ("--filling-distance", "filling distance")],
)
def test_predict_refuses_bad_classic_settings(table, capsys, option, word):
    assert main([*PREDICT, "--functions", str(table), option, "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


@pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning")
def test_a_solver_failure_on_valid_input_exits_1_with_its_reason(capsys):
    # a valid design whose canopy stops a 0.01 lbf load before it fills
    args = ["predict", "--nominal-diameter", "100 ft", "--suspended-weight", "0.01 lbf"]
    args += ["--snatch-velocity", "300 ft/s", "--altitude", "0 ft"]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "failed:" in err[0] and "stops the load" in err[0]
    # bad input stays exit 2
    assert main([*args[:4], "0.01 m", *args[5:]]) == 2


def test_option_errors_are_input_errors_and_value_errors():
    from parashock.exceptions import InputError, OptionsError

    with pytest.raises(OptionsError) as info:
        ModelOptions(mode="bogus")
    assert isinstance(info.value, InputError) and isinstance(info.value, ValueError)


def test_predict_refuses_a_weight_and_a_mass_that_disagree(table, capsys):
    args = [*PREDICT, "--functions", str(table), "--suspended-mass", "150 kg"]
    assert main(args) == 2  # 439 lbf is 199.1 kg
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--suspended-mass" in err[0] and "agree" in err[0]
    assert main([*PREDICT, "--functions", str(table), "--suspended-mass", "199.1 kg"]) == 0


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    return err[0]


def test_outputs_are_checked_before_anything_is_computed(table, records, tmp_path, capsys):
    base = [*PREDICT, "--functions", str(table)]
    # a folder where a file is expected
    assert main([*base, "--out", str(tmp_path)]) == 2
    assert "found a folder" in _one_line_error(capsys)
    # a figure into a folder that does not exist: nothing is written, not even --out
    ok, fig = tmp_path / "ok.csv", tmp_path / "nodir" / "h.png"
    assert main([*base, "--out", str(ok), "--plot", str(fig)]) == 2
    assert "nodir" in _one_line_error(capsys)
    assert not ok.exists()
    # validate: report and figures together
    report = tmp_path / "r.csv"
    figures = tmp_path / "nodir" / "figs"
    args = ["validate", str(records), "--functions", str(table), "--out", str(report)]
    assert main([*args, "--figures", str(figures)]) == 2
    assert "nodir" in _one_line_error(capsys)
    assert not report.exists()
    assert main([*args[:-1], str(tmp_path)]) == 2
    assert "found a folder" in _one_line_error(capsys)
    # extract into a dataset folder: its tables would be read as records next time
    assert main(["extract", str(records / "0.csv"), "--out", str(records)]) == 2
    assert "dataset folder" in _one_line_error(capsys)


def test_a_failing_output_leaves_no_other_output(table, tmp_path, monkeypatch):
    import parashock.plots.forward_plots as forward_plots

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(forward_plots, "plot_history", broken)
    ok = tmp_path / "ok.csv"
    with pytest.raises(RuntimeError, match="disk full"):
        main(
            [
                *PREDICT,
                "--functions",
                str(table),
                "--out",
                str(ok),
                "--plot",
                str(ok) + ".png",
            ]
        )
    assert list(tmp_path.iterdir()) == []  # no history, no temporary file


def test_predict_with_elastic_lines_smooths_the_step_at_t_f(table, capsys, tmp_path):
    base = [*PREDICT, "--functions", str(table), "--mode", "continuity", "--json"]
    assert main([*base, "--lines"]) == 2  # the canopy body needs a mass
    assert "--parachute-weight" in capsys.readouterr().err
    out = tmp_path / "h.csv"
    args = [*base, "--parachute-weight", "25 lbf", "--out", str(out)]
    assert main([*args, "--lines"]) == 0
    two = json.loads(capsys.readouterr().out)
    assert two["model"] == "two-body (elastic lines)"
    import pandas as pd

    h = pd.read_csv(out, comment="#")
    force = h.filter(like="force").iloc[:, 0].to_numpy()
    # the single-body history drops by the mass-flux term at t_f in one sample;
    # the lines spread it: no sample-to-sample drop above 10 % of F_max
    assert np.max(-np.diff(force)) < 0.1 * two["max_force"]["value"]
    assert main(args) == 0
    single = json.loads(capsys.readouterr().out)
    h1 = pd.read_csv(out, comment="#")
    f1 = h1.filter(like="force").iloc[:, 0].to_numpy()
    assert np.max(-np.diff(f1)) > 0.3 * single["max_force"]["value"]


def test_argument_and_unit_errors_name_the_command_and_the_kind(capsys):
    with pytest.raises(SystemExit) as info:  # argparse's own exit
        main(["predict", "--bogus"])
    assert info.value.code == 2
    assert capsys.readouterr().err.startswith("parashock predict: error: unrecognized")
    args = ["predict", "--suspended-weight", "439 lbf", "--snatch-velocity", "225 ft/s"]
    args += ["--altitude", "6075 ft", "--nominal-diameter"]
    assert main([*args, "28 s"]) == 2
    err = capsys.readouterr().err
    assert "expected a length unit" in err and "(a time)" in err
    assert main([*args, "28 ft", "--drag-coefficient", "1.7 m"]) == 2
    assert "expected a plain number (no unit)" in capsys.readouterr().err


def test_output_speaks_one_language(table, records, tmp_path, capsys):
    # counts agree in number, the modes have one spelling, the parachute's weight
    # is written in the units of the rest
    out = tmp_path / "one"
    assert main(["convert", str(records / "0.csv"), "--out", str(out)]) == 0
    out = capsys.readouterr().out
    assert "converted 1 record and 0 test matrices" in out and "wrote " in out
    report = tmp_path / "r.csv"
    assert main(["validate", str(records), "--functions", str(table), "--mode", "both",
                 "--out", str(report)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "prescribed_area dev." in text and "prescribed_area: RMS" in text
    history = tmp_path / "h.csv"
    args = [*PREDICT, "--functions", str(table), "--parachute-weight", "25 lbf"]
    assert main([*args, "--out", str(history)]) == 0
    assert "# parachute_weight: 25 lbf" in history.read_text()


def test_history_is_written_to_the_solvers_precision(table, tmp_path):
    import pandas as pd

    out = tmp_path / "h.csv"
    assert main([*PREDICT, "--functions", str(table), "--out", str(out)]) == 0
    rows = [line for line in out.read_text().splitlines() if not line.startswith("#")]
    numbers = [cell for row in rows[1:] for cell in row.split(",") if cell]
    digits = [
        len(c.lstrip("-").replace(".", "").split("e")[0].lstrip("0")) for c in numbers
    ]
    assert max(digits) <= 8  # never the 17 digits of a float's round-off
    # and the values read back as the solver's to 8 significant digits
    from conftest import USAF44

    from parashock.atmosphere import air_density

    case = USAF44.replace(filling_time=None, air_density=air_density(6075 * 0.3048))
    ref = solve(ps.read_functions(table), case)
    f = pd.read_csv(out, comment="#")["force [lbf]"].to_numpy()
    np.testing.assert_allclose(f * 4.4482216152605, ref.history["force"], rtol=1e-7)
