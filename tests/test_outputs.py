"""What a command writes: outputs of the right kind only, and a line for each file."""

import json

import pytest

from parashock.cli import main
from parashock.io.atomic import atomic_write_text, commit_outputs, watch_outputs
from tests.conftest import PREDICT_44, REPO


def test_an_output_of_another_kind_is_refused_and_nothing_is_touched(tmp_path, capsys):
    sheet = tmp_path / "drop17.toml"
    sheet.write_text("test_id = 'drop17'\n")
    assert main([*PREDICT_44, "--out", str(sheet)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0] and "(.csv)" in err[0] and ".toml" in err[0]
    assert sheet.read_text() == "test_id = 'drop17'\n"  # never written over
    assert main([*PREDICT_44, "--plot", str(tmp_path / "f.jpg")]) == 2
    err = capsys.readouterr().err
    assert "--plot" in err and ".png, .svg, .pdf" in err
    assert main([*PREDICT_44, "--out", str(tmp_path / "history")]) == 2
    assert "no extension" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drop17.toml"]


def test_every_file_written_is_reported(tmp_path, capsys):
    history, figure = tmp_path / "h.csv", tmp_path / "f.svg"
    assert main([*PREDICT_44, "--out", str(history), "--plot", str(figure)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert f"wrote {history}" in out and f"wrote {figure}" in out
    # with --json, stdout is the one JSON object; the file lines go to stderr
    assert main([*PREDICT_44, "--json", "--out", str(history)]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["status"] == "ok"
    assert captured.err.strip() == f"wrote {history}"
    folder = tmp_path / "dataset"
    record = REPO / "datasets" / "usaf-synthetic" / "028ft-439lb-225fps-A.csv"
    assert main(["convert", str(record), "--out", str(folder)]) == 0
    out = capsys.readouterr().out
    assert f"wrote 1 file to {folder}" in out and "converted 1 record" in out


def test_only_the_run_itself_is_reported_not_a_writer_inside_it(tmp_path):
    heard = []
    with watch_outputs(lambda files, folders: heard.append((files, folders))):
        # a writer that itself writes whole or not at all, to its temporary path
        commit_outputs(
            {tmp_path / "a.csv": lambda p: atomic_write_text(p, "x\n")},
            {tmp_path / "sub": {"b.txt": lambda p: p.write_text("y")}},
        )
    assert heard == [
        ([tmp_path / "a.csv"], {tmp_path / "sub": [tmp_path / "sub" / "b.txt"]})
    ]
    atomic_write_text(tmp_path / "c.txt", "z")  # outside: nobody listens
    assert len(heard) == 1


def test_a_failed_run_reports_nothing(tmp_path):
    heard = []

    def fail(path):
        raise OSError("disk full")

    with watch_outputs(lambda files, folders: heard.append(files)):
        with pytest.raises(OSError):
            commit_outputs(
                {tmp_path / "a.csv": lambda p: p.write_text("x"), tmp_path / "b": fail}
            )
    assert heard == [] and list(tmp_path.iterdir()) == []


def test_predict_names_every_missing_condition(capsys):
    assert main(["predict"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    for option in ("--nominal-diameter", "--suspended-weight", "--snatch-velocity"):
        assert option in err[0]
    assert "--altitude (or --air-density)" in err[0] and "found none" in err[0]
    assert main(["predict", "--nominal-diameter", "28 ft", "--altitude", "0 ft"]) == 2
    err = capsys.readouterr().err
    assert "--suspended-weight (or --suspended-mass) and --snatch-velocity" in err
    assert "--nominal-diameter," not in err


def test_a_force_fit_at_the_degree_cap_is_said_once_in_the_extraction_report(
    tmp_path, capsys
):
    import warnings

    record = REPO / "datasets" / "usaf-synthetic" / "003ft-0.5lb-085fps-B.csv"
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no FitWarning on the way
        args = ["extract", str(record), "--extraction", "paper", "--no-bands"]
        assert main([*args, "--no-plots", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    lines = [line for line in captured.out.splitlines() if "highest degree tried" in line]
    assert len(lines) == 1  # once, for the one record at the cap
    assert lines[0].startswith(
        "003ft-0.5lb-085fps-B: force fit: BIC chose the highest degree tried (60, "
    )
    assert "warning" not in captured.err
