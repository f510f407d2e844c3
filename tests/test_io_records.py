"""Record, matrix and dataset I/O: the record format, its errors, round trips."""

import math
import shutil
import subprocess
import sys
import warnings
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import parashock as ps
from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import find_dataset
from parashock.io import read_hdf5, write_hdf5
from parashock.io.record_csv import _parse_record_fast, parse_record
from parashock.io.record_write import format_record

DATA = Path(__file__).parent / "data"
BAD = DATA / "records_bad"

# Every way a record can be wrong, the error it must give, and a word the one-line
# message must contain (the field, or what was found).
BAD_RECORDS = [
    ("no_header.csv", exc.HeaderError, "first line"),
    ("missing_required_key.csv", exc.MissingFieldError, "nominal_diameter"),
    ("value_without_unit.csv", exc.UnitError, "nominal_diameter"),
    ("wrong_dimension.csv", exc.UnitError, "snatch_velocity"),
    ("negative_diameter.csv", exc.ValueRangeError, "nominal_diameter"),
    ("zero_weight.csv", exc.ValueRangeError, "suspended_weight"),
    ("negative_velocity.csv", exc.ValueRangeError, "snatch_velocity"),
    ("non_numeric_cell.csv", exc.TableError, "3x.0"),
    ("time_not_increasing.csv", exc.TableError, "strictly increasing"),
    ("duplicate_column.csv", exc.TableError, "twice"),
    ("unknown_column_unit.csv", exc.UnitError, "blorb"),
    ("empty_table.csv", exc.TableError, "found none"),
    ("binary_garbage.csv", exc.FileFormatError, "binary"),
    ("truncated.csv", exc.TableError, "truncated"),
    ("not_hdf5.h5", exc.FileFormatError, "HDF5"),
    ("unsupported_version.csv", exc.HeaderError, "v7"),
    ("duplicate_header_key.csv", exc.HeaderError, "nominal_diameter"),
    ("column_without_unit.csv", exc.UnitError, "force"),
    ("column_wrong_dimension.csv", exc.UnitError, "time"),
    ("time_cell_empty.csv", exc.TableError, "time"),
    ("malformed_header_line.csv", exc.HeaderError, "no colon"),
    ("missing_time_column.csv", exc.MissingFieldError, "time"),
    ("header_only.csv", exc.TableError, "end of file"),
    ("altitude_out_of_range.csv", exc.ValueRangeError, "altitude"),
    ("negative_area.csv", exc.ValueRangeError, "projected_area"),
    ("matrix_missing_velocity.csv", exc.MissingFieldError, "snatch_velocity"),
    ("matrix_no_unit.csv", exc.UnitError, "nominal_diameter"),
]


def test_every_fixture_is_covered():
    assert sorted(p.name for p in BAD.iterdir()) == sorted(
        name for name, _, _ in BAD_RECORDS
    )


@pytest.mark.parametrize(("name", "error", "word"), BAD_RECORDS)
def test_bad_record_gives_named_error(name, error, word):
    with pytest.raises(error) as info:
        ps.read_dataset(BAD / name)
    message = str(info.value)
    assert name in message  # names the file
    assert word in message
    assert "\n" not in message


def test_errors_name_the_line():
    with pytest.raises(exc.TableError) as info:
        ps.read_record(BAD / "non_numeric_cell.csv")
    assert info.value.line == 10  # 7 header lines + column row + first data row
    assert info.value.field == "force"
    with pytest.raises(exc.TableError) as info:
        ps.read_record(BAD / "time_not_increasing.csv")
    assert info.value.line == 11


@pytest.mark.parametrize(("name", "error", "word"), BAD_RECORDS)
def test_cli_exits_2_with_one_line(name, error, word, tmp_path, capsys):
    # in-process: an exception escaping main() would fail the test (a traceback)
    status = main(["convert", str(BAD / name), "--out", str(tmp_path / "out.h5")])
    captured = capsys.readouterr()
    assert status == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert name in lines[0] and word in lines[0]
    assert list(tmp_path.iterdir()) == []  # no partial output left behind


@pytest.mark.parametrize("name", ["binary_garbage.csv", "not_hdf5.h5", "truncated.csv"])
def test_cli_subprocess_prints_no_traceback(name, tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "parashock.cli",
            "convert",
            str(BAD / name),
            "--out",
            str(tmp_path / "out.h5"),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.stderr


def test_valid_record_reads():
    record = ps.read_record(DATA / "record_valid.csv")
    c = record.conditions
    assert record.test_id == "GOOD-1"
    assert c.nominal_diameter == pytest.approx(28 * 0.3048, rel=1e-15)
    assert c.suspended_mass == pytest.approx(439 * 4.4482216152605 / 9.80665, rel=1e-15)
    assert c.snatch_velocity == pytest.approx(225 * 0.3048, rel=1e-15)
    assert c.filling_time == 0.93
    # defaults of the record format
    assert c.line_length == c.nominal_diameter
    assert c.parachute_mass == 0
    assert c.trajectory_angle == pytest.approx(math.pi / 2)
    assert c.load_drag_area == 0
    assert c.drag_coefficient == 1.786
    # standard atmosphere at 6075 ft = 1851.66 m: 1.0216 kg/m^3 (ICAO table: 1.0217 at
    # 1850 m, 1.0206 at 1860 m interpolated -> 1.02163)
    assert c.air_density == pytest.approx(1.0216, abs=2e-4)
    t, f = record.force_trace()
    np.testing.assert_allclose(
        f, np.array([35.1, 36.0, 37.2]) * 4.4482216152605, rtol=1e-15
    )
    t, s = record.area_trace()
    np.testing.assert_array_equal(t, [0.0, 0.04])  # the empty cell is a missing value
    np.testing.assert_allclose(s, np.array([10.2, 11.0]) * 0.3048**2, rtol=1e-15)


def test_aliases_fps_and_pound_weight(tmp_path):
    text = (DATA / "record_valid.csv").read_text()
    text = text.replace("225 ft/s", "225 fps").replace("439 lbf", "439 lb")
    record = parse_record(text, source="alias")
    reference = ps.read_record(DATA / "record_valid.csv").conditions
    assert record.conditions.snatch_velocity == pytest.approx(
        reference.snatch_velocity, rel=1e-15
    )
    assert record.conditions.suspended_mass == pytest.approx(
        reference.suspended_mass, rel=1e-15
    )


def test_air_density_given_overrides_altitude():
    text = (
        (DATA / "record_valid.csv")
        .read_text()
        .replace("# altitude: 6075 ft", "# air_density: 0.002 slug/ft^3")
    )
    record = parse_record(text, source="rho")
    assert record.conditions.air_density == pytest.approx(0.002 * 515.378818, rel=1e-8)


def test_two_fields_for_one_quantity_must_agree():
    valid = (DATA / "record_valid.csv").read_text()
    # 439 lbf is 199.13 kg: a mass that agrees (0.01 %) is accepted, and used
    agree = valid.replace("# altitude:", "# suspended_mass: 199.1 kg\n# altitude:")
    assert parse_record(agree, source="a").conditions.suspended_mass == 199.1
    wrong = valid.replace("# altitude:", "# suspended_mass: 210 kg\n# altitude:")
    with pytest.raises(
        exc.ConditionsError, match="'suspended_mass' and 'suspended_weight'"
    ):
        parse_record(wrong, source="w.csv")
    # the standard atmosphere at 6075 ft is 0.001978 slug/ft^3
    near = valid.replace("# altitude:", "# air_density: 0.00198 slug/ft^3\n# altitude:")
    assert parse_record(near, source="n").conditions.air_density == pytest.approx(
        0.00198 * 515.378818, rel=1e-8
    )
    far = valid.replace("# altitude:", "# air_density: 0.0021 slug/ft^3\n# altitude:")
    with pytest.raises(exc.ConditionsError, match="'air_density' and 'altitude'") as info:
        parse_record(far, source="f.csv")
    assert "f.csv" in str(info.value) and "0.5 %" in str(info.value)


def test_unknown_keys_are_kept():
    text = (
        (DATA / "record_valid.csv")
        .read_text()
        .replace("# filling_time", "# camera: 64 fps high speed\n# filling_time")
    )
    record = parse_record(text, source="k")
    assert record.header["camera"] == "64 fps high speed"
    assert list(record.header)[-2:] == ["camera", "filling_time"]


def _exact_si_version(text: str) -> str:
    """Write the valid record in SI with exact decimal conversions (ft = 0.3048 m,
    lbf = 4.4482216152605 N), independently of pint."""
    ft = Decimal("0.3048")
    lbf = Decimal("4.4482216152605")
    replacements = {
        "28 ft": f"{28 * ft} m",
        "439 lbf": f"{439 * lbf} N",
        "225 ft/s": f"{225 * ft} m/s",
        "6075 ft": f"{6075 * ft} m",
    }
    head, table = text.split("time [s]", 1)
    for old, new in replacements.items():
        head = head.replace(old, new)
    rows = ["time [s],force [N],projected_area [m^2]"]
    for line in table.splitlines()[1:]:
        t, f, s = line.split(",")
        rows.append(
            ",".join([t, str(Decimal(f) * lbf), str(Decimal(s) * ft * ft) if s else ""])
        )
    return head + "\n".join(rows) + "\n"


def test_si_and_imperial_records_agree():
    imperial = ps.read_record(DATA / "record_valid.csv")
    si = parse_record(
        _exact_si_version((DATA / "record_valid.csv").read_text()), source="si"
    )
    for name in (
        "nominal_diameter",
        "suspended_mass",
        "snatch_velocity",
        "air_density",
        "filling_time",
        "altitude",
    ):
        assert getattr(si.conditions, name) == pytest.approx(
            getattr(imperial.conditions, name), rel=1e-12
        ), name
    for column in ("time", "force", "projected_area"):
        np.testing.assert_allclose(
            si.data[column].to_numpy(), imperial.data[column].to_numpy(), rtol=1e-12
        )


def test_matrix_reads_with_empty_cells():
    matrix = ps.read_matrix(DATA / "matrix_valid.csv")
    assert [r.test_id for r in matrix.records] == ["M-1", "M-2", "M-3"]
    m1, m2, m3 = matrix.records
    assert m1.max_force == pytest.approx(3100 * 4.4482216152605)
    assert m2.conditions.filling_time is None
    assert m3.max_force is None
    assert m3.conditions.nominal_diameter == pytest.approx(64 * 0.3048)


def test_dataset_from_folder_files_and_h5(tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    shutil.copy(DATA / "record_valid.csv", folder / "a.csv")
    shutil.copy(DATA / "matrix_valid.csv", folder / "m.csv")
    dataset = ps.read_dataset(folder)
    assert [r.test_id for r in dataset] == ["GOOD-1", "M-1", "M-2", "M-3"]
    ps.write_dataset(dataset, tmp_path / "set.h5")
    again = ps.read_dataset([tmp_path / "set.h5"])
    assert again.records == dataset.records
    assert again.matrices == dataset.matrices
    ps.write_dataset(again, tmp_path / "back")
    back = ps.read_dataset(tmp_path / "back")
    assert back.records == dataset.records and back.matrices == dataset.matrices
    assert sorted(p.name for p in (tmp_path / "back").iterdir()) == ["GOOD-1.csv", "m.csv"]


def test_duplicate_test_ids_are_refused(tmp_path):
    shutil.copy(DATA / "record_valid.csv", tmp_path / "a.csv")
    shutil.copy(DATA / "record_valid.csv", tmp_path / "b.csv")
    with pytest.raises(exc.InputError, match="unique test ids"):
        ps.read_dataset(tmp_path)


def test_skip_bad_lists_bad_files(tmp_path):
    shutil.copy(DATA / "record_valid.csv", tmp_path / "a.csv")
    shutil.copy(BAD / "truncated.csv", tmp_path / "b.csv")
    dataset = ps.read_dataset(tmp_path, skip_bad=True)
    assert [r.test_id for r in dataset] == ["GOOD-1"]
    assert len(dataset.skipped) == 1 and dataset.skipped[0][0].endswith("b.csv")


# ---------------------------------------------------------------- convert safety


def _convert(*args):
    return subprocess.run(
        [sys.executable, "-m", "parashock.cli", "convert", *map(str, args)],
        capture_output=True,
        text=True,
    )


def test_convert_never_writes_over_an_input(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    shutil.copy(DATA / "record_valid.csv", folder / "a.csv")
    ps.write_dataset(ps.read_dataset(DATA / "matrix_valid.csv"), tmp_path / "a.h5")
    shutil.copy(DATA / "record_valid.csv", tmp_path / "GOOD-1.csv")

    def snapshot():
        return {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}

    before = snapshot()
    attempts = [
        ([folder, tmp_path / "a.h5"], tmp_path / "a.h5"),  # the input .h5 itself
        ([folder, tmp_path / "a.h5"], folder),  # into an input folder
        ([folder], folder / "a.csv"),  # an input file as the output
        ([tmp_path / "GOOD-1.csv"], tmp_path),  # would write GOOD-1.csv over itself
    ]
    for inputs, out in attempts:
        result = _convert(*inputs, "--out", out)
        assert result.returncode == 2, result.stderr
        assert "not an input" in result.stderr
    assert snapshot() == before


def test_convert_failure_leaves_no_partial_output(tmp_path):
    good = tmp_path / "in"
    good.mkdir()
    shutil.copy(DATA / "record_valid.csv", good / "a.csv")
    shutil.copy(BAD / "non_numeric_cell.csv", good / "z.csv")
    out = tmp_path / "out"
    result = _convert(good, "--out", out)
    assert result.returncode == 2
    assert not out.exists()
    result = _convert(good, "--out", tmp_path / "o.h5")
    assert result.returncode == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]


def test_convert_round_trip_through_cli(tmp_path):
    assert (
        _convert(
            DATA / "record_valid.csv", DATA / "matrix_valid.csv", "--out", tmp_path / "x.h5"
        ).returncode
        == 0
    )
    assert _convert(tmp_path / "x.h5", "--out", tmp_path / "d").returncode == 0
    a = ps.read_dataset([DATA / "record_valid.csv", DATA / "matrix_valid.csv"])
    b = ps.read_dataset(tmp_path / "d")
    assert a.records == b.records and a.matrices == b.matrices


def test_interrupted_write_leaves_nothing(tmp_path, monkeypatch):
    dataset = ps.read_dataset(DATA / "record_valid.csv")
    import h5py

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(h5py.Group, "create_dataset", broken)
    with pytest.raises(OSError):
        write_hdf5(dataset.records, dataset.matrices, tmp_path / "x.h5")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------- property-based round trips

_UNITS = {
    "nominal_diameter": ["ft", "m", "in"],
    "suspended_weight": ["lbf", "N", "lb"],
    "snatch_velocity": ["ft/s", "m/s", "fps", "knot"],
    "altitude": ["ft", "m"],
    "filling_time": ["s", "ms"],
    "suspension_line_length": ["ft", "m"],
    "parachute_weight": ["lbf", "N"],
    "trajectory_angle": ["deg", "rad"],
}
_text = (
    st.text(
        alphabet=st.characters(blacklist_categories=("Cc", "Cs", "Zl", "Zp")),
        min_size=1,
        max_size=30,
    )
    .map(str.strip)
    .filter(bool)
)
_positive = st.floats(min_value=1e-3, max_value=1e4, allow_nan=False)


@st.composite
def records(draw):
    header = {"test_id": draw(_text)}
    for key in ("nominal_diameter", "suspended_weight", "snatch_velocity"):
        header[key] = f"{draw(_positive)!r} {draw(st.sampled_from(_UNITS[key]))}"
    header["altitude"] = (
        f"{draw(st.floats(0, 15000))!r} {draw(st.sampled_from(['ft', 'm']))}"
    )
    for key in ("filling_time", "suspension_line_length", "parachute_weight"):
        if draw(st.booleans()):
            header[key] = f"{draw(_positive)!r} {draw(st.sampled_from(_UNITS[key]))}"
    if draw(st.booleans()):
        header["trajectory_angle"] = f"{draw(st.floats(0, 3.14))!r} rad"
    for i in range(draw(st.integers(0, 3))):
        header[f"extra_{i}"] = draw(_text)
    n = draw(st.integers(1, 40))
    steps = draw(st.lists(st.floats(1e-4, 1.0), min_size=n, max_size=n))
    time = np.cumsum(steps) - steps[0]
    force = draw(st.lists(st.floats(-1e5, 1e5, allow_nan=False), min_size=n, max_size=n))
    area = draw(st.lists(st.one_of(st.none(), st.floats(0, 1e4)), min_size=n, max_size=n))
    area = [math.nan if a is None else a for a in area]
    # a zero area only before the first area > 0 (no canopy to see yet)
    seen = next((k for k, a in enumerate(area) if a > 0), len(area))
    area = [math.nan if a == 0 and k > seen else a for k, a in enumerate(area)]
    columns = {
        "time": (draw(st.sampled_from(["s", "ms"])), time),
        "force": (draw(st.sampled_from(["lbf", "N", "kN"])), np.array(force)),
        "projected_area": (draw(st.sampled_from(["ft^2", "m^2"])), np.array(area)),
    }
    return ps.make_record(header, columns, source="hypothesis")


# any valid record, plausible or not
@pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning")
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(record=records())
def test_any_record_round_trips_through_csv(record):
    again = parse_record(format_record(record), source="again")
    assert again == record
    assert again.conditions == record.conditions


# any valid record, plausible or not
@pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning")
@settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(record=records())
def test_any_record_round_trips_through_hdf5(record, tmp_path):
    path = tmp_path / "r.h5"
    write_hdf5([record], [], path)
    (again,), matrices = read_hdf5(path)
    assert again == record and matrices == []
    assert again.conditions == record.conditions
    np.testing.assert_array_equal(again.data["force"], record.data["force"])


# any valid record, plausible or not
@pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning")
@settings(max_examples=150, deadline=None)
@given(blob=st.binary(max_size=300))
def test_garbage_gives_a_named_error(blob):
    try:
        parse_record(blob.decode("latin-1"), source="garbage")
    except exc.ParashockError:
        pass


# any valid record, plausible or not
@pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning")
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(record=records())
def test_bulk_reader_agrees_with_the_line_by_line_reader(record):
    # the bulk reader (bytes, pandas' C parser) against the line-by-line one (str,
    # Python's float): the same record, bit for bit
    text = format_record(record)
    assert _parse_record_fast(text.encode(), "bulk") is not None  # the bulk path ran
    bulk = parse_record(text.encode(), source="bulk")
    assert bulk == record and bulk.conditions == record.conditions


def test_bulk_reader_agrees_on_every_shipped_record():
    for path in sorted(find_dataset("usaf-synthetic").glob("*.csv")):
        raw = path.read_bytes()
        if not raw.startswith(b"# parashock record"):
            continue
        bulk = _parse_record_fast(raw, str(path))
        assert bulk is not None, path.name
        assert bulk == parse_record(raw.decode(), source=str(path)), path.name


ROWS = "time [s],force [lbf],projected_area [ft^2]\n0,1,\n0.1,2,0.5\n"


@pytest.mark.parametrize(
    ("rows", "word"),
    [
        ("0.2,3\n", "truncated"),  # a row short of a cell
        ("0.2,3,1,4\n", "truncated"),  # a cell too many
        ("0.2,1e999,\n", "finite"),  # overflow to inf
        ("0.2,nan,\n", "nan"),
        ("0.2,3,-1\n", "projected_area"),
        ("0.05,3,\n", "strictly increasing"),
        (",3,\n", "time"),
        ("0.2,3;0,\n", "3;0"),
    ],
)
def test_rows_the_bulk_reader_refuses_get_the_line_by_line_error(rows, word, tmp_path):
    head = (DATA / "record_valid.csv").read_text().split("time [")[0]
    path = tmp_path / "bad.csv"
    path.write_text(head + ROWS + rows)
    with pytest.raises(exc.InputError) as info:
        ps.read_record(path)
    message = str(info.value)
    assert word in message
    assert f"bad.csv:{len((head + ROWS).splitlines()) + 1}" in message  # the line


def test_comment_lines_inside_the_table_are_skipped(tmp_path):
    head = (DATA / "record_valid.csv").read_text().split("time [")[0]
    path = tmp_path / "comment.csv"
    path.write_text(head + ROWS + "# a note\n0.2,3,\n")
    record = ps.read_record(path)
    np.testing.assert_array_equal(record.table["force"], [1, 2, 3])


def test_implausible_values_warn_with_the_field_and_the_range(tmp_path, capsys):
    valid = (DATA / "record_valid.csv").read_text()
    cases = {
        "nominal_diameter": valid.replace("28 ft", "250 ft"),
        "snatch_velocity": valid.replace("225 ft/s", "2250 ft/s"),
        "suspended_weight": valid.replace("439 lbf", "0.001 lbf"),
        "time": valid.replace("time [s]", "time [ms]"),  # seconds written as ms
    }
    for field, text in cases.items():
        with pytest.warns(exc.PlausibilityWarning, match=f"field '{field}'.*plausible"):
            parse_record(text, source=f"{field}.csv")
    # on the command line: one line of warning, or with --strict an error (exit 2)
    path = tmp_path / "big.csv"
    path.write_text(cases["nominal_diameter"])
    out = tmp_path / "big.h5"
    with warnings.catch_warnings():
        warnings.simplefilter("default", exc.PlausibilityWarning)
        assert main(["convert", str(path), "--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning:" in err[0] and "1-200 ft" in err[0]
    assert main(["convert", str(path), "--out", str(tmp_path / "b2.h5"), "--strict"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error:" in err[0] and "nominal_diameter" in err[0]
    assert not (tmp_path / "b2.h5").exists()
    # the shipped dataset is plausible throughout
    with warnings.catch_warnings():
        warnings.simplefilter("error", exc.PlausibilityWarning)
        ps.read_dataset(Path(__file__).resolve().parents[1] / "datasets" / "usaf-synthetic")
