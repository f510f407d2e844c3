"""What ``import`` reports after one test: time zero, tare, the peaks, the filling time.

The numbers are the library's (:class:`parashock.ingest.ImportResult`); the command
line prints them.
"""

import re
import shutil

import numpy as np
import pytest

import parashock as ps
from parashock.cli import main
from parashock.data import find_dataset
from parashock.ingest import import_test

pytestmark = pytest.mark.xdist_group("import")

CAMPAIGN = find_dataset("raw-campaign")
TEST_A = "028ft-439lb-225fps-A"
LOG, FILM, SHEET = (
    CAMPAIGN / f"{TEST_A}.txt",
    CAMPAIGN / f"{TEST_A}-film.csv",
    CAMPAIGN / f"{TEST_A}.toml",
)
FILM_OPTIONS = {"frame_rate": "25.64 fps", "frame_zero": 1000, "tare": True}
LBF = 4.4482216152605


def _sheet_without_filling_time(tmp_path):
    text = SHEET.read_text()
    sheet = tmp_path / "sheet.toml"
    sheet.write_text("\n".join(s for s in text.splitlines() if "filling_time" not in s))
    return sheet


def test_the_result_carries_the_snatch_and_the_opening_force_peak():
    result = import_test(LOG, FILM, SHEET, details=True, **FILM_OPTIONS)
    t, f = result.record.force_trace()
    # t = 0 is the snatch: its force is the record's first sample
    assert result.snatch_time == 0.0
    assert result.snatch_force == f[0]
    # the opening-force peak: the record's largest force, what validate compares
    assert result.peak_force == pytest.approx(result.record.max_force, rel=0, abs=1e-9)
    assert result.peak_time == result.record.peak_time
    assert result.peak_time > 0.1 and result.peak_force > 3 * result.snatch_force
    assert result.filling_time == pytest.approx(0.97, rel=1e-12)
    assert result.filling_time_source == "sheet"
    assert result.dropped_frames == []


def test_with_line_stretch_as_time_zero_the_snatch_comes_after_it():
    options = {**FILM_OPTIONS, "time_zero": "line-stretch"}
    result = import_test(LOG, FILM, SHEET, details=True, **options)
    snatch = import_test(LOG, FILM, SHEET, details=True, **FILM_OPTIONS)
    # the snatch is on the log's clock where it was: t = 0 moved back by line stretch
    assert result.snatch_time == pytest.approx(
        snatch.time_zero - result.time_zero, abs=1e-9
    )
    assert 0 < result.snatch_time < 0.1
    assert result.snatch_force == pytest.approx(snatch.snatch_force, abs=1e-9)
    assert result.peak_time == pytest.approx(
        snatch.peak_time + result.snatch_time, abs=1e-6
    )


def test_the_filling_time_from_the_film_from_an_option_or_none(tmp_path):
    sheet = _sheet_without_filling_time(tmp_path)
    film = import_test(LOG, FILM, sheet, details=True, **FILM_OPTIONS)
    assert film.filling_time_source == "film"
    assert film.filling_time == film.record.conditions.filling_time
    assert 0.8 < film.filling_time < 1.1
    option = import_test(
        LOG, FILM, sheet, details=True, fields={"filling_time": "0.95 s"}, **FILM_OPTIONS
    )
    assert option.filling_time_source == "option"
    assert option.filling_time == pytest.approx(0.95, rel=1e-12)
    with pytest.warns(ps.exceptions.DataWarning, match="force-only"):
        none = import_test(LOG, None, sheet, tare=True)
    assert "filling_time" not in none.header
    result = import_test(LOG, None, sheet, tare=True, details=True)
    assert result.filling_time is None and result.filling_time_source == "none"


def _summary(capsys, args):
    assert main(args) == 0
    return capsys.readouterr().out.strip().splitlines()


def test_the_command_line_prints_the_peaks_and_the_filling_time(tmp_path, capsys):
    out = tmp_path / "a.csv"
    args = ["import", "--force", str(LOG), "--film", str(FILM), "--conditions", str(SHEET)]
    args += ["--frame-rate", "25.64 fps", "--frame-zero", "1000", "--tare"]
    args += ["--out", str(out)]
    lines = _summary(capsys, args)
    # the file written, then what was imported
    assert lines[0] == f"wrote {out}"
    assert lines[1] == (
        f"imported {TEST_A}: 1519 rows, t = 0 at 0.391 s on the log's clock, "
        "391 pre-trigger rows dropped, tare 43.82 lbf"
    )
    lines = lines[1:]
    result = import_test(LOG, FILM, SHEET, details=True, **FILM_OPTIONS)
    snatch = result.snatch_force / LBF
    peak = result.peak_force / LBF
    assert lines[1] == (
        f"  snatch {snatch:.5g} lbf at 0.000 s; opening-force peak {peak:.5g} lbf at "
        f"{result.peak_time:.3f} s; filling time 0.97 s (sheet)"
    )
    assert len(lines) == 2


def test_the_command_line_names_the_film_or_none_as_the_source(tmp_path, capsys):
    sheet = _sheet_without_filling_time(tmp_path)
    shutil.copy(LOG, tmp_path / "log.txt")
    base = ["import", "--force", str(tmp_path / "log.txt"), "--conditions", str(sheet)]
    film = [*base, "--film", str(FILM), "--frame-rate", "25.64 fps", "--frame-zero", "1000"]
    lines = _summary(capsys, [*film, "--out", str(tmp_path / "film.csv")])
    tf = ps.read_record(tmp_path / "film.csv").conditions.filling_time
    assert re.search(rf"; filling time {tf:.4g} s \(film\)$", lines[-1])
    lines = _summary(capsys, [*base, "--out", str(tmp_path / "none.csv")])
    assert lines[-1].endswith("; no filling time (no film, none on the sheet)")
    assert "opening-force peak" in lines[-1]
    lines = _summary(
        capsys, [*base, "--filling-time", "0.95 s", "--out", str(tmp_path / "option.csv")]
    )
    assert lines[-1].endswith("; filling time 0.95 s (option)")


def test_the_summary_is_in_the_record_force_unit(tmp_path, capsys):
    # a TDMS log: the force unit is its channel's
    log = CAMPAIGN / "028ft-200lb-225fps-A.tdms"
    sheet = CAMPAIGN / "028ft-200lb-225fps-A.toml"
    args = ["import", "--force", str(log), "--conditions", str(sheet), "--tare"]
    args += ["--force-column", "Loads/Riser", "--out", str(tmp_path / "r.csv")]
    lines = _summary(capsys, args)
    record = ps.read_record(tmp_path / "r.csv")
    unit = record.units["force"]
    match = re.search(rf"opening-force peak ([0-9.e+]+) {re.escape(unit)} at", lines[-1])
    assert match is not None
    np.testing.assert_allclose(
        float(match.group(1)), np.max(record.table["force"]), rtol=1e-4
    )
