"""Import of raw test data: logs, film tables and test sheets become records.

Two kinds of check. Small hand-written fixtures (tests/data/raw), one per way a
logger writes its file, against a record written by hand from the same numbers.
And round trips: shipped records written out as raw files the way acquisition
systems and film readers do (parashock.synth.rawlogs), imported, and compared with
the originals.
"""

import warnings
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import find_dataset
from parashock.ingest import find_snatch, import_test, read_log
from parashock.synth.rawlogs import COUNTS_SCALE, STYLES, write_raw_test
from parashock.units import to_si

RAW = Path(__file__).parent / "data" / "raw"
SHEET = RAW / "fixture.toml"
LBF = 4.4482216152605

pytestmark = pytest.mark.xdist_group("import")

# (fixture, options): each is read back to tests/data/raw/expected.csv
FIXTURES = [
    ("preamble.txt", {}),  # preamble lines, tab, 'Time (s)'
    ("paren_units.csv", {}),  # 't(s)', 'F(lbf)'
    ("units_row.csv", {}),  # units in a row of their own, an empty column
    ("decimal_comma.csv", {}),  # semicolons, decimal commas, trailing delimiters
    ("clock.csv", {}),  # 12:46:12.268
    ("datetime.csv", {}),  # 2020-11-11 13:25:02.320
    ("seconds_index.csv", {}),  # whole seconds + sample index in the second
    ("three_axis.csv", {"acceleration_column": "ax,ay,az"}),  # |f|, specific force
    ("one_axis.csv", {"acceleration_column": "ax"}),  # one axis along the riser
    # the same numbers as a measured dv/dt: one axis, sign flipped (on this horizontal
    # path g cos(theta) = 0, so F = m_l ax either way)
    ("one_axis.csv", {"acceleration_column": "-ax", "acceleration_kind": "kinematic"}),
]


@pytest.mark.parametrize(("name", "options"), FIXTURES)
def test_fixture_logs_give_the_expected_record(name, options):
    expected = ps.read_record(RAW / "expected.csv")
    result = import_test(RAW / name, conditions=SHEET, details=True, **options)
    record = result.record
    for key, value in expected.header.items():
        assert record.header[key] == value, key
    t, f = record.force_trace()
    t_exp, f_exp = expected.force_trace()
    # times: written to 2-3 decimals, differences of clock readings: 1e-9 s
    np.testing.assert_allclose(t, t_exp, rtol=0, atol=1e-9)
    # force: the fixture's numbers (acceleration to 4 decimals times 10 lbf: exact
    # to 1e-9 lbf in floating point)
    np.testing.assert_allclose(f, f_exp, rtol=0, atol=1e-9 * LBF)
    assert result.pre_trigger_rows == 5
    assert record.header["pre_trigger_rows"] == "5"
    if "acceleration_column" in options:
        kinematic = options.get("acceleration_kind") == "kinematic"
        assert ("dv/dt" if kinematic else "specific force") in record.header["notes"]


def test_preamble_lines_are_kept_and_units_read():
    table = read_log(RAW / "preamble.txt")
    assert table.preamble["StartTime"] == "2020-11-16 12:46:12.268"
    assert list(table.columns) == ["Time", "Load"]
    assert table.columns["Load"].unit == "lbf"


def test_line_stretch_and_keep_time_zeros():
    line = import_test(RAW / "paren_units.csv", conditions=SHEET, time_zero="line-stretch")
    # the first sample at or above 10 % of the 10 lbf snatch peak: 5 lbf at 0.04 s
    assert line.force_trace()[1][0] == pytest.approx(5 * LBF)
    assert line.header["pre_trigger_rows"] == "4"
    keep = import_test(RAW / "paren_units.csv", conditions=SHEET, time_zero="keep")
    assert keep.force_trace()[0][0] == 0.0 and keep.header["pre_trigger_rows"] == "0"


# ------------------------------------------------------------------- round trips


def _first_is_snatch(record) -> bool:
    """Whether the record's t = 0 is its first local maximum (the format's T = 0);
    in 8 of the 43 shipped records noise puts the maximum a few samples later."""
    f = record.force_trace()[1]
    return bool(np.argmax(f[:10]) == 0)


@pytest.fixture(scope="module")
def shipped():
    folder = find_dataset("usaf-synthetic")
    records = []
    for path in sorted(folder.glob("*.csv")):
        if path.read_text().startswith("# parashock record"):
            record = ps.read_record(path)
            if record.has_area and _first_is_snatch(record):
                records.append(record)
    # small, medium and large canopies, one style each pass
    return [records[0], records[len(records) // 2], records[-1]]


@pytest.mark.parametrize("style", STYLES)
def test_raw_files_round_trip_to_the_record(style, shipped, tmp_path):
    for seed, original in enumerate(shipped):
        raw = write_raw_test(original, tmp_path / str(seed), style=style, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            result = import_test(raw.log, raw.film, raw.sheet, details=True, **raw.options)
        record = result.record
        t0, f0 = original.force_trace()
        t1, f1 = record.force_trace()
        dt = float(np.median(np.diff(t0)))
        # time zero within one sample of the snatch on the log's clock
        assert abs(result.time_zero - raw.pre_trigger) <= dt
        assert t1.size == t0.size
        np.testing.assert_allclose(t1, t0, rtol=0, atol=1e-9)
        # force to the written precision after the tare: 10 significant digits, or
        # one count for the counts log (half a count of rounding in each sample and
        # up to half a count in the tare, the mean of rounded pre-trigger counts)
        resolution = COUNTS_SCALE * LBF if style == "semicolon" else 0.0
        tolerance = resolution + 1e-9 * np.max(np.abs(f0))
        np.testing.assert_allclose(f1, f0, rtol=0, atol=tolerance + 1e-12)
        if not style.startswith("accel"):
            assert result.tare_offset == pytest.approx(
                raw.offset * (LBF if style == "comma" else 1),
                rel=1e-8,  # written to 10 digits
                abs=COUNTS_SCALE if style == "semicolon" else 0.0,
            )
        # the film: frames at 24-64 fps, the mean of two diameter readings in inches;
        # the area is the original's at the frame times (linear between its frames);
        # record times are rounded to 1e-6 of the sample interval (<= 2e-9 s here),
        # and the area grows by at most ~20 % per 10 ms: 1e-7 relative
        ta, area = record.area_trace()
        t_true, a_true = original.area_trace()
        np.testing.assert_allclose(area, np.interp(ta, t_true, a_true), rtol=1e-7)
        assert "projected_diameter_spread" in record.table
        # every header key of the original, unchanged (an acceleration log adds a note)
        for key, value in original.header.items():
            if key == "notes" and style.startswith("accel"):
                assert record.header[key].startswith(value)
            else:
                assert record.header[key] == value, key
        assert int(record.header["pre_trigger_rows"]) == result.pre_trigger_rows


def test_acceleration_log_gives_back_the_force(shipped, tmp_path):
    # F = m_l (g cos(theta) - a): to 0.5 % of F_max (here: to rounding, 1e-9)
    original = shipped[1]
    raw = write_raw_test(original, tmp_path, style="accel", seed=4)
    record = import_test(raw.log, raw.film, raw.sheet, **raw.options)
    f0, f1 = original.force_trace()[1], record.force_trace()[1]
    assert np.max(np.abs(f1 - f0)) <= 0.005 * np.max(f0)
    assert np.max(np.abs(f1 - f0)) <= 1e-8 * np.max(f0)


@pytest.mark.parametrize(
    "options",
    [
        {"acceleration_column": "ax"},
        {"acceleration_column": "-ax", "acceleration_kind": "kinematic"},
    ],
)
def test_load_drag_is_taken_off_an_acceleration_log(options):
    # at the snatch the load moves at v_s: F(0) drops by exactly 1/2 rho v_s^2 CDA
    plain = import_test(RAW / "one_axis.csv", conditions=SHEET, **options)
    drag = import_test(
        RAW / "one_axis.csv",
        conditions=SHEET,
        fields={"load_drag_area": "2 ft^2"},
        **options,
    )
    c = drag.conditions
    q_s = 0.5 * c.air_density * c.snatch_velocity**2 * c.load_drag_area
    difference = plain.force_trace()[1][0] - drag.force_trace()[1][0]
    assert difference == pytest.approx(q_s, rel=1e-12)


def test_filling_time_from_the_film(shipped, tmp_path):
    original = shipped[1]
    raw = write_raw_test(original, tmp_path, style="comma", seed=2, drop_filling_time=True)
    result = import_test(raw.log, raw.film, raw.sheet, details=True, **raw.options)
    assert result.filling_time_source == "film"
    assert result.record.header["filling_time_source"].startswith("film")
    # the film's frames are 16-42 ms apart: the plateau is reached within a frame or
    # two of the recorded t_f (the generator's film approaches it gently)
    tf = result.record.conditions.filling_time
    assert tf == pytest.approx(original.conditions.filling_time, rel=0.06)


def test_force_only_without_film_or_filling_time(tmp_path):
    sheet = tmp_path / "t.toml"
    sheet.write_text(SHEET.read_text().replace('filling_time = "0.05 s"\n', ""))
    with pytest.warns(exc.DataWarning, match="cannot be extracted"):
        record = import_test(RAW / "paren_units.csv", conditions=sheet)
    assert not record.has_area and record.conditions.filling_time is None


def test_imported_record_reads_back_unchanged(tmp_path):
    out = tmp_path / "r.csv"
    assert main(["import", "--force", str(RAW / "clock.csv"), "--conditions",
                 str(SHEET), "--out", str(out)]) == 0  # fmt: skip
    again = ps.read_record(out)
    direct = import_test(RAW / "clock.csv", conditions=SHEET)
    assert again == direct


def test_campaign_manifest_to_folder_and_hdf5(shipped, tmp_path):
    rows = [
        "log,film,conditions,frame_rate,frame_zero,tare,force_column,force_scale,time_column"
    ]
    for seed, (original, style) in enumerate(
        zip(shipped, ("tab", "semicolon", "tdms"), strict=True)
    ):
        raw = write_raw_test(original, tmp_path / "raw", style=style, seed=seed)
        o = raw.options
        rows.append(
            ",".join(
                [
                    raw.log.name,
                    raw.film.name,
                    raw.sheet.name,
                    o["frame_rate"],
                    str(o["frame_zero"]),
                    "true",
                    o.get("force_column", ""),
                    o.get("force_scale", ""),
                    o.get("time_column", ""),
                ]
            )
        )
    manifest = tmp_path / "raw" / "tests.csv"
    manifest.write_text("\n".join(rows) + "\n")
    assert main(["import", "--manifest", str(manifest), "--out", str(tmp_path / "ds")]) == 0
    assert (
        main(["import", "--manifest", str(manifest), "--out", str(tmp_path / "c.h5")]) == 0
    )
    folder = ps.read_dataset(tmp_path / "ds")
    h5 = ps.read_dataset(tmp_path / "c.h5")
    assert sorted(r.test_id for r in folder.records) == sorted(r.test_id for r in shipped)
    assert sorted(r.test_id for r in h5.records) == sorted(r.test_id for r in shipped)


# --------------------------------------------------------------------- bad input


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _bad_cases(tmp_path):
    log = RAW / "paren_units.csv"
    untimed = _write(tmp_path / "untimed.csv", "Force [lbf]\n" + "0\n" * 4 + "5\n10\n4\n")
    backwards = _write(
        tmp_path / "backwards.csv", "time [s],force [lbf]\n0,0\n0.01,1\n0.005,2\n0.02,3\n"
    )
    flat = _write(
        tmp_path / "flat.csv",
        "time [s],force [lbf]\n" + "".join(f"{i / 100},{-i}\n" for i in range(12)),
    )
    far_film = _write(tmp_path / "far.csv", "time [s],projected_area [ft^2]\n0.05,1\n9,2\n")
    no_area = _write(tmp_path / "noarea.csv", "time [s],brightness [1]\n0.05,1\n0.06,2\n")
    no_unit = _write(tmp_path / "nounit.toml", SHEET.read_text().replace('"5 ft"', "5"))
    tdms = tmp_path / "tdms"
    raw_tdms = write_raw_test(
        ps.read_record(find_dataset("usaf-synthetic") / "028ft-200lb-225fps-A.csv"),
        tdms,
        style="tdms",
    )
    return [
        (["--force", str(untimed)], "sample-rate", "untimed.csv"),
        (["--force", str(backwards)], "strictly increasing", "backwards.csv:4"),
        (["--force", str(flat)], "snatch-force peak", "searched"),
        (["--force", str(log), "--film", str(far_film)], "time span", "far.csv:3"),
        (["--force", str(log), "--film", str(no_area)], "projected_area", "noarea.csv"),
        (["--force", str(log), "--conditions", str(no_unit)], "unit", "nominal_diameter"),
        (
            ["--force", str(raw_tdms.log), "--force-column", "Loads/Load"],
            "Loads/Riser",
            ".tdms",
        ),
        (["--force", str(log), "--nominal-diameter", "6 ft"], "conflicting", "5 ft"),
    ]


def test_bad_input_gives_a_named_error_exit_2_and_writes_nothing(tmp_path, capsys):
    for arguments, word, where in _bad_cases(tmp_path):
        out = tmp_path / "out.csv"
        if "--conditions" not in arguments:
            arguments = [*arguments, "--conditions", str(SHEET)]
        code = main(["import", *arguments, "--out", str(out)])
        err = capsys.readouterr().err.strip()
        assert code == 2, (arguments, err)
        assert word in err and where in err, err
        assert len(err.splitlines()) == 1 and "Traceback" not in err
        assert not out.exists()


def test_snatch_peak_found_on_noisy_pre_trigger():
    # a load cell with 0.3 % noise before the line loads: no noise wiggle is taken
    rng = np.random.default_rng(1)
    quiet = 0.3 + rng.normal(0, 0.003, 400)
    rise = np.linspace(0.3, 1.3, 8)[1:]
    after = 1.3 - 0.8 * np.linspace(0, 1, 31)[1:] ** 0.5
    opening = 0.5 + 9 * np.sin(np.linspace(0, np.pi, 300)) + rng.normal(0, 0.003, 300)
    force = np.r_[quiet, rise, after, opening]
    assert find_snatch(force) == 400 + rise.size - 1  # the top of the rise


def test_numbers_in_a_sheet_need_their_unit(tmp_path):
    sheet = _write(tmp_path / "s.toml", SHEET.read_text().replace('"10 lbf"', "10"))
    with pytest.raises(exc.UnitError, match="suspended_weight"):
        import_test(RAW / "paren_units.csv", conditions=sheet)


def test_unit_of_the_acceleration_g_is_gravity_not_gram():
    record = import_test(RAW / "one_axis.csv", conditions=SHEET, acceleration_column="ax")
    assert record.force_trace()[1].max() == pytest.approx(to_si(20.0, "lbf", "force"))


F_FIXTURE = [0, 0, 0, 0, 5, 10, 8, 4, 6, 12, 20, 15]


def _expected_force():
    return ps.read_record(RAW / "expected.csv").force_trace()[1]


@pytest.mark.parametrize(
    ("header", "rows", "options"),
    [
        # white space between columns, force unit from the option
        ("time_s   force", [f"{i / 100:.2f}   {f}" for i, f in enumerate(F_FIXTURE)],
         {"force_unit": "lbf", "time_column": "time_s"}),
        # no time column: the sample rate makes the clock
        ("Load [lbf]", [str(f) for f in F_FIXTURE], {"sample_rate": "100 Hz"}),
    ],
)  # fmt: skip
def test_white_space_force_unit_and_sample_rate(header, rows, options, tmp_path):
    path = _write(tmp_path / "log.dat", "\n".join([header, *rows]) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", exc.DataWarning)  # time_s: read as seconds
        record = import_test(path, conditions=SHEET, **options)
    t, f = record.force_trace()
    np.testing.assert_allclose(f, _expected_force(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(t, np.arange(7) / 100, rtol=0, atol=1e-12)


def test_workbook_sheet_by_name(shipped, tmp_path):
    raw = write_raw_test(shipped[0], tmp_path, style="xlsx", seed=1)
    record = import_test(raw.log, raw.film, raw.sheet, sheet="Run 1", **raw.options)
    assert record.test_id == shipped[0].test_id
    with pytest.raises(exc.MissingFieldError, match="'Run 1'"):
        import_test(raw.log, raw.film, raw.sheet, sheet="Run 2", **raw.options)


def test_film_in_seconds_on_the_log_clock(tmp_path):
    film = _write(
        tmp_path / "film.csv", "time [ms],projected_area [ft^2]\n50,1.0\n70,4.0\n90,9.0\n"
    )
    record = import_test(RAW / "paren_units.csv", film, SHEET)
    t, area = record.area_trace()
    # the log's snatch is at 0.05 s on its clock: frames at 0, 0.02 and 0.04 s
    np.testing.assert_allclose(t, [0.0, 0.02, 0.04], atol=1e-12)
    np.testing.assert_allclose(area, np.array([1.0, 4.0, 9.0]) * 0.3048**2, rtol=1e-12)


def test_skip_bad_goes_past_a_bad_test(tmp_path, capsys):
    good = RAW / "paren_units.csv"
    bad = _write(tmp_path / "bad.csv", "time [s],force [lbf]\n0,1\n0.01,0.5\n0.005,2\n")
    manifest = _write(
        tmp_path / "tests.csv",
        f"log,conditions\n{good},{SHEET}\n{bad},{SHEET}\n",
    )
    out = tmp_path / "ds"
    assert main(["import", "--manifest", str(manifest), "--out", str(out)]) == 2
    assert not out.exists()  # nothing written when one test is bad
    capsys.readouterr()
    assert (
        main(["import", "--manifest", str(manifest), "--out", str(out), "--skip-bad"]) == 0
    )
    printed = capsys.readouterr().out
    assert "skipped" in printed and "line 3" in printed and "imported 1 record" in printed
    assert [p.name for p in out.iterdir()] == ["FIX-1.csv"]
