"""Bad film readings and bad area cells: a named error, or frames dropped on request.

A film table's diameter readings (two or more across different axes of the canopy)
and a record's ``projected_area``/``projected_diameter`` cells must be finite and
positive once the canopy has been seen (zeros only before its first positive
reading), and a frame's readings must not differ far beyond the film's usual spread
(:data:`parashock.ingest.film.SPREAD_FACTOR`, :data:`~parashock.ingest.film.SPREAD_FLOOR`).
``--skip-bad-frames`` (``skip_bad_frames=``, a manifest column) drops such frames with
one warning that names each.
"""

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import find_dataset
from parashock.ingest import import_campaign, import_test, read_film
from parashock.ingest.film import SPREAD_FACTOR, SPREAD_FLOOR, relative_spread
from parashock.io import read_hdf5, write_hdf5
from parashock.io.record_csv import parse_record

pytestmark = pytest.mark.xdist_group("import")

CAMPAIGN = find_dataset("raw-campaign")
TEST_A = "028ft-439lb-225fps-A"
FILM_OPTIONS = {"frame_rate": "25.64 fps", "frame_zero": 1000}  # test A's manifest row
# the shipped films and their manifest rows (datasets/raw-campaign/tests.csv)
SHIPPED_FILMS = {
    "028ft-439lb-225fps-A-film.csv": "25.64 fps",
    "028ft-439lb-225fps-B-film.csv": "29.77 fps",
    "028ft-200lb-225fps-A-film.csv": "56.57 fps",
}


def _test_a(tmp_path: Path, changes=()) -> Path:
    """Test A's log, sheet and film copied to ``tmp_path``, film cells changed.

    ``changes``: ``(film line (1-based), cell index, new text)``. Returns the folder.
    """
    for suffix in (".txt", ".toml"):
        shutil.copy(CAMPAIGN / f"{TEST_A}{suffix}", tmp_path / f"{TEST_A}{suffix}")
    lines = (CAMPAIGN / f"{TEST_A}-film.csv").read_text().splitlines()
    for line, cell, text in changes:
        cells = lines[line - 1].split(",")
        cells[cell] = text
        lines[line - 1] = ",".join(cells)
    (tmp_path / "film.csv").write_text("\n".join(lines) + "\n")
    return tmp_path


def _cell(line: int, cell: int) -> str:
    """The text of a cell of test A's shipped film."""
    return (
        (CAMPAIGN / f"{TEST_A}-film.csv")
        .read_text()
        .splitlines()[line - 1]
        .split(",")[cell]
    )


# line 11 of test A's film is frame 1020: readings 38.97 in and 37.03 in


def test_no_frame_of_the_shipped_films_is_flagged():
    for name, rate in SHIPPED_FILMS.items():
        film = read_film(CAMPAIGN / name, frame_rate=rate, frame_zero=1000)
        rows = len((CAMPAIGN / name).read_text().splitlines()) - 1
        assert film.time.size == rows  # every frame kept, no warning (warnings: errors)
        skipped = read_film(
            CAMPAIGN / name, frame_rate=rate, frame_zero=1000, skip_bad_frames=True
        )
        np.testing.assert_array_equal(skipped.values, film.values)
        assert skipped.dropped == []
        # the margin: the shipped films' readings differ by 6 % at most (median
        # 4.5 %), the threshold is 50 % and 5 times the median
        r = relative_spread(film.raw_readings)
        assert np.max(r) < 0.07
        assert np.max(r) < SPREAD_FLOOR / 5
        assert np.max(r) < SPREAD_FACTOR * np.median(r)


def test_a_negative_reading_is_a_named_error(tmp_path):
    folder = _test_a(tmp_path, [(11, 2, "-2.071")])
    with pytest.raises(exc.ValueRangeError) as info:
        read_film(folder / "film.csv", **FILM_OPTIONS)
    error = info.value
    assert error.line == 11
    assert error.field == "projected_diameter_2"
    assert error.source.endswith("film.csv")
    message = str(error)
    assert "frame 1020" in message and "-2.071 in" in message
    assert "expected a diameter reading > 0" in message
    assert "--skip-bad-frames" in message


def test_a_zero_reading_after_the_canopy_is_seen_is_a_named_error(tmp_path):
    folder = _test_a(tmp_path, [(11, 1, "0")])
    with pytest.raises(exc.ValueRangeError) as info:
        read_film(folder / "film.csv", **FILM_OPTIONS)
    assert info.value.line == 11 and info.value.field == "projected_diameter_1"
    assert "frame 1020" in str(info.value) and "found 0 in" in str(info.value)


def test_zero_readings_before_the_canopy_is_first_seen_are_kept(tmp_path):
    # the first two frames read nothing yet: zeros, kept as zero diameters
    zeros = [(2, 1, "0"), (2, 2, "0"), (3, 1, "0"), (3, 2, "0")]
    folder = _test_a(tmp_path, zeros)
    lines = (folder / "film.csv").read_text().splitlines()
    film = read_film(folder / "film.csv", **FILM_OPTIONS)
    assert film.values[0] == 0.0 and film.values[1] == 0.0
    assert film.values[2] > 0
    assert film.time.size == len(lines) - 1


def test_one_zero_reading_beside_a_positive_one_is_a_named_error(tmp_path):
    # the first frame: one axis reads 0, the other 7.9 in: not "not yet seen"
    folder = _test_a(tmp_path, [(2, 1, "0")])
    with pytest.raises(exc.ValueRangeError) as info:
        read_film(folder / "film.csv", **FILM_OPTIONS)
    assert info.value.line == 2 and "frame 1011" in str(info.value)


def test_a_slipped_decimal_point_is_a_named_error_naming_the_reading(tmp_path):
    # 37.03 in written 3.703 in: the readings differ by 35 in, 165 % of their mean
    wrong = f"{float(_cell(11, 2)) / 10!r}"
    folder = _test_a(tmp_path, [(11, 2, wrong)])
    with pytest.raises(exc.ValueRangeError) as info:
        read_film(folder / "film.csv", **FILM_OPTIONS)
    error = info.value
    assert error.line == 11
    # of the two readings, the one far from the neighbouring frames' diameters
    assert error.field == "projected_diameter_2"
    message = str(error)
    assert "frame 1020" in message and wrong[:6] in message
    assert "differ by" in message and "50 %" in message


def test_a_reading_off_by_a_factor_of_two_is_flagged_a_spread_of_30_percent_is_not(
    tmp_path,
):
    # 38.97 in read as its radius: a relative spread of 2 (1 - 1/2) / (1 + 1/2) = 67 %
    half = f"{float(_cell(11, 1)) / 2!r}"
    folder = _test_a(tmp_path, [(11, 1, half)])
    with pytest.raises(exc.ValueRangeError) as info:
        read_film(folder / "film.csv", **FILM_OPTIONS)
    assert info.value.field == "projected_diameter_1"
    # readings of 1.35 : 1 (an oval canopy, 30 % apart): kept
    d = float(_cell(11, 2))
    folder = _test_a(tmp_path, [(11, 1, f"{d * 1.3529!r}")])
    film = read_film(folder / "film.csv", **FILM_OPTIONS)
    np.testing.assert_allclose(film.spread[9] / film.values[9], 0.30, atol=1e-3)


def test_skip_bad_frames_drops_them_with_one_warning_naming_each(tmp_path):
    folder = _test_a(tmp_path, [(11, 2, "-2.071"), (16, 1, "0"), (20, 2, "1.5")])
    with pytest.warns(exc.DataWarning) as caught:
        film = read_film(folder / "film.csv", skip_bad_frames=True, **FILM_OPTIONS)
    assert len(caught) == 1
    message = str(caught[0].message)
    for frame, line in ((1020, 11), (1025, 16), (1029, 20)):
        assert f"frame {frame} (line {line}" in message
    assert "3 bad frames" in message and "film.csv" in message
    whole = read_film(CAMPAIGN / f"{TEST_A}-film.csv", **FILM_OPTIONS)
    assert film.time.size == whole.time.size - 3
    kept = np.isin(whole.lines, film.lines)
    assert not kept[[9, 14, 18]].any() and kept.sum() == whole.time.size - 3
    np.testing.assert_array_equal(film.values, whole.values[kept])
    assert len(film.dropped) == 3


def test_import_test_skips_bad_frames_on_request_and_says_so_in_the_header(tmp_path):
    folder = _test_a(tmp_path, [(11, 2, "-2.071")])
    log, sheet = folder / f"{TEST_A}.txt", folder / f"{TEST_A}.toml"
    with pytest.raises(exc.ValueRangeError, match="frame 1020"):
        import_test(log, folder / "film.csv", sheet, tare=True, **FILM_OPTIONS)
    with pytest.warns(exc.DataWarning, match="frame 1020"):
        record = import_test(
            log, folder / "film.csv", sheet, tare=True, skip_bad_frames=True, **FILM_OPTIONS
        )
    shipped = CAMPAIGN / f"{TEST_A}-film.csv"
    good = import_test(log, shipped, sheet, tare=True, **FILM_OPTIONS)
    _, area = record.area_trace()
    _, area_good = good.area_trace()
    assert area.size == area_good.size - 1
    assert record.header["dropped_frames"].startswith("1 (--skip-bad-frames): frame 1020")
    assert "dropped_frames" not in good.header


@pytest.mark.filterwarnings("default::parashock.exceptions.DataWarning")  # shown
def test_the_command_line_refuses_a_bad_film_in_one_line_or_skips_it(tmp_path, capsys):
    folder = _test_a(tmp_path, [(11, 2, "-2.071")])
    args = ["import", "--force", str(folder / f"{TEST_A}.txt"), "--film"]
    args += [str(folder / "film.csv"), "--conditions", str(folder / f"{TEST_A}.toml")]
    args += ["--frame-rate", "25.64 fps", "--frame-zero", "1000", "--tare"]
    out = tmp_path / "out.csv"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "film.csv:11" in err[0] and "projected_diameter_2" in err[0]
    assert "frame 1020" in err[0] and "-2.071" in err[0]
    assert not out.exists()
    assert main([*args, "--skip-bad-frames", "--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0] and "frame 1020 (line 11" in err[0]
    assert ps.read_record(out).header["dropped_frames"].startswith("1 ")


def test_the_manifest_has_a_skip_bad_frames_column(tmp_path):
    folder = _test_a(tmp_path, [(11, 2, "-2.071")])
    head = "log,film,conditions,tare,frame_rate,frame_zero"
    row = f"{TEST_A}.txt,film.csv,{TEST_A}.toml,true,25.64 fps,1000"
    manifest = folder / "tests.csv"
    manifest.write_text(f"{head}\n{row}\n")
    with pytest.raises(exc.InputError, match=r"tests.csv line 2: .*frame 1020"):
        import_campaign(manifest)
    manifest.write_text(f"{head},skip_bad_frames\n{row},true\n")
    with pytest.warns(exc.DataWarning, match="frame 1020"):
        records, failures = import_campaign(manifest)
    assert len(records) == 1 and failures == []
    manifest.write_text(f"{head},skip_bad_frames\n{row},maybe\n")
    with pytest.raises(exc.FileFormatError) as info:
        import_campaign(manifest)
    assert info.value.line == 2 and info.value.field == "skip_bad_frames"
    assert "'maybe'" in str(info.value) and "true or false" in str(info.value)


@pytest.mark.filterwarnings("default::parashock.exceptions.DataWarning")  # shown
def test_the_command_line_option_reaches_the_manifest_rows(tmp_path, capsys):
    folder = _test_a(tmp_path, [(11, 2, "-2.071")])
    (folder / "tests.csv").write_text(
        "log,film,conditions,tare,frame_rate,frame_zero\n"
        f"{TEST_A}.txt,film.csv,{TEST_A}.toml,true,25.64 fps,1000\n"
    )
    args = ["import", "--manifest", str(folder / "tests.csv")]
    assert main([*args, "--out", str(tmp_path / "a.h5")]) == 2
    assert "frame 1020" in capsys.readouterr().err
    assert main([*args, "--skip-bad-frames", "--out", str(tmp_path / "b.h5")]) == 0
    assert "frame 1020" in capsys.readouterr().err


def test_an_area_film_is_held_to_the_same_rules(tmp_path):
    film = tmp_path / "area.csv"
    film.write_text("time [s],projected_area [ft^2]\n0.05,0\n0.06,1\n0.07,-4\n0.08,9\n")
    with pytest.raises(exc.ValueRangeError) as info:
        read_film(film)
    assert info.value.line == 4 and info.value.field == "projected_area"
    assert "time 0.07 s" in str(info.value) and "-4 ft^2" in str(info.value)
    film.write_text("time [s],projected_area [ft^2]\n0.05,0\n0.06,1\n0.07,0\n0.08,9\n")
    with pytest.raises(exc.ValueRangeError, match="time 0.07 s"):
        read_film(film)
    with pytest.warns(exc.DataWarning, match=r"1 bad frame\b.*time 0.07 s \(line 4"):
        kept = read_film(film, skip_bad_frames=True)
    np.testing.assert_array_equal(kept.values, [0.0, 1.0, 9.0])  # the leading zero kept


def test_a_non_finite_reading_is_a_named_error(tmp_path):
    # already refused by the log reader (kept here: the rule covers it)
    folder = _test_a(tmp_path, [(11, 2, "inf")])
    with pytest.raises(exc.TableError) as info:
        read_film(folder / "film.csv", skip_bad_frames=True, **FILM_OPTIONS)
    assert info.value.line == 11 and "finite" in str(info.value)


# -- a record's projected_area / projected_diameter cells --------------------------

RECORD = """# parashock record v1
# test_id: R-1
# nominal_diameter: 28 ft
# suspended_weight: 439 lbf
# snatch_velocity: 225 ft/s
# altitude: 6075 ft
# filling_time: 0.93 s
time [s],force [lbf],{column} [ft^2]
0.000,35.1,{first}
0.020,36.0,
0.040,37.2,{middle}
0.060,38.0,12.0
"""


def _record_text(first="10.2", middle="11.0", column="projected_area") -> str:
    return RECORD.format(first=first, middle=middle, column=column)


@pytest.mark.parametrize("column", ["projected_area", "projected_diameter"])
def test_a_zero_area_in_the_fill_is_a_named_error(column, tmp_path):
    text = _record_text(middle="0", column=column).replace(
        "[ft^2]", "[ft]" if column == "projected_diameter" else "[ft^2]"
    )
    path = tmp_path / "r.csv"
    path.write_text(text)
    for read in (ps.read_record, lambda p: parse_record(Path(p).read_text(), str(p))):
        with pytest.raises(exc.ValueRangeError) as info:  # bulk path, line path
            read(path)
        assert info.value.line == 11 and info.value.field == column
        assert "found 0" in str(info.value) and "line 9" in str(info.value)


def test_a_zero_area_before_the_canopy_is_first_seen_is_read():
    record = parse_record(_record_text(first="0"), "r.csv")
    t, area = record.area_trace()
    np.testing.assert_array_equal(t, [0.0, 0.04, 0.06])
    assert area[0] == 0.0 and area[1] > 0


def test_a_zero_area_in_an_hdf5_record_is_a_named_error(tmp_path):
    record = parse_record(_record_text(), "r.csv")
    table = record.table.copy()
    table.loc[2, "projected_area"] = 0.0
    write_hdf5([record.replace(table=table)], [], tmp_path / "r.h5")
    with pytest.raises(exc.ValueRangeError) as info:
        read_hdf5(tmp_path / "r.h5")
    assert info.value.field == "projected_area" and "found 0" in str(info.value)
    good = record.table.copy()
    good.loc[0, "projected_area"] = 0.0
    write_hdf5([record.replace(table=good)], [], tmp_path / "ok.h5")
    (back,), _ = read_hdf5(tmp_path / "ok.h5")
    assert back.table["projected_area"].iloc[0] == 0.0


@pytest.mark.parametrize("cell", ["nan", "inf", "-1"])
def test_non_finite_and_negative_area_cells_stay_refused(cell):
    with pytest.raises((exc.TableError, exc.ValueRangeError)) as info:
        parse_record(_record_text(middle=cell), "r.csv")
    assert info.value.line == 11 and info.value.field == "projected_area"


def test_the_shipped_records_read_as_before():
    # no shipped record has a zero area: the rule refuses none of them
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.PlausibilityWarning)
        for name in ("usaf-synthetic", "usaf-realistic"):
            dataset = ps.read_dataset(find_dataset(name))
            assert len(dataset.records) > 30
