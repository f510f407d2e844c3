"""A record's column headers: ``force [lbf]`` and ``Force (lbf)`` alike, written ``[lbf]``.

The record reader takes the header forms ``import`` takes for a record's columns
(the unit in brackets or in parentheses); the writer always writes brackets; a
header without a unit is refused with the header to write instead.
"""

from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock import exceptions as exc
from parashock.cli import main
from parashock.io.csvtext import parse_label
from parashock.io.record_csv import parse_record
from parashock.io.record_write import format_record

HEADER = """# parashock record v1
# test_id: R-1
# nominal_diameter: 28 ft
# suspended_weight: 439 lbf
# snatch_velocity: 225 ft/s
# altitude: 6075 ft
# filling_time: 0.93 s
"""
ROWS = "0.000,35.1,10.2\n0.020,36.0,\n0.040,37.2,11.0\n"
BRACKETS = "time [s],force [lbf],projected_area [ft^2]\n"


def _readers(text: str, tmp_path: Path):
    """The record read by the bulk path (a file's bytes) and the line-by-line path."""
    path = tmp_path / "r.csv"
    path.write_text(text)
    return ps.read_record(path), parse_record(text, str(path))


@pytest.mark.parametrize(
    "columns",
    [
        "Time (s),Force (lbf),Projected_Area (ft^2)\n",
        "time(s),force(lbf),projected_area(ft^2)\n",
        "Time (s),force [lbf],area (ft^2)\n",
        '"Time (s)","Force (lbf)","Projected area (ft^2)"\n',
    ],
)
def test_units_in_parentheses_read_as_in_brackets(columns, tmp_path):
    expected = parse_record(HEADER + BRACKETS + ROWS, "expected.csv")
    for record in _readers(HEADER + columns + ROWS, tmp_path):
        assert list(record.table.columns) == ["time", "force", "projected_area"]
        assert record.units == {"time": "s", "force": "lbf", "projected_area": "ft^2"}
        for name in ("time", "force", "projected_area"):
            np.testing.assert_array_equal(
                record.data[name].to_numpy(), expected.data[name].to_numpy()
            )


def test_a_record_read_with_parentheses_is_written_in_brackets(tmp_path):
    columns = "Time (s),Force (lbf),Projected_Area (ft^2)\n"
    _, record = _readers(HEADER + columns + ROWS, tmp_path)
    text = format_record(record)
    header = next(line for line in text.splitlines() if not line.startswith("#"))
    assert header == "Time [s],Force [lbf],Projected_Area [ft^2]"
    assert "(" not in header
    again = parse_record(text, "again.csv")
    assert again == record


def test_the_command_line_converts_a_record_with_parentheses(tmp_path, capsys):
    path = tmp_path / "r.csv"
    path.write_text(HEADER + "Time (s),Force (lbf),Projected_Area (ft^2)\n" + ROWS)
    assert main(["convert", str(path), "--out", str(tmp_path / "out")]) == 0
    written = (tmp_path / "out" / "R-1.csv").read_text()
    assert "Time [s],Force [lbf],Projected_Area [ft^2]" in written


@pytest.mark.parametrize(
    ("column", "advice"),
    [
        ("Force", "write it as 'Force [lbf]'"),
        ("time", "write it as 'time [s]'"),
        ("projected_area", "write it as 'projected_area [ft^2]'"),
        ("dp", "write it as 'dp [ft]'"),
        ("temperature", "write it as 'temperature [unit]'"),
    ],
)
def test_a_header_with_no_unit_says_how_to_write_it(column, advice):
    with pytest.raises(exc.UnitError) as info:
        parse_label(column, "r.csv", 8)
    message = str(info.value)
    assert advice in message
    assert f"found '{column}' with no unit" in message
    assert info.value.line == 8 and info.value.field == column


def test_a_record_whose_force_header_has_no_unit_says_how_to_write_it(tmp_path):
    text = HEADER + "time [s],Force,projected_area [ft^2]\n" + ROWS
    for read in (
        lambda: ps.read_record(_write(tmp_path / "r.csv", text)),
        lambda: parse_record(text, "r.csv"),
    ):
        with pytest.raises(exc.UnitError) as info:
            read()
        assert "r.csv:8" in str(info.value)
        assert "write it as 'Force [lbf]' (or 'Force (lbf)')" in str(info.value)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("label", "expected"),
    [
        ("force [lbf]", ("force", "lbf")),
        ("Force (lbf)", ("Force", "lbf")),
        ("ax(g)", ("ax", "g")),
        ("force (filtered) [lbf]", ("force (filtered)", "lbf")),  # brackets win
        (" time  ( ms ) ", ("time", " ms ")),
        ("extra []", ("extra", "")),
    ],
)
def test_parse_label_forms(label, expected):
    name, _, unit = parse_label(label, "r.csv", 8)
    assert (name, unit) == expected


@pytest.mark.parametrize("label", ["(lbf)", "[lbf]", " ( s )"])
def test_a_unit_with_no_name_is_refused(label):
    with pytest.raises(exc.TableError, match="expected a column name before"):
        parse_label(label, "r.csv", 8)


def test_an_unknown_unit_in_parentheses_is_named(tmp_path):
    text = HEADER + "time (s),force (blorb),projected_area (ft^2)\n" + ROWS
    with pytest.raises(exc.UnitError, match="blorb"):
        parse_record(text, "r.csv")
