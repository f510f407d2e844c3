"""What ``import`` says about a log with no data, and a unit of the wrong dimension.

A log (or film table) with a column header and no data rows says so; a unit of
another dimension is named with its dimension in words (``kNm``: an energy or
torque, force x length), wherever units are checked (:func:`parashock.units.parse_unit`).
"""

import shutil

import numpy as np
import pandas as pd
import pytest

from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import find_dataset
from parashock.ingest import import_test, read_film, read_log
from parashock.io.record_csv import parse_record
from parashock.units import dimension_in_words, parse_unit, ureg

pytestmark = pytest.mark.xdist_group("import")

CAMPAIGN = find_dataset("raw-campaign")
SHEET = CAMPAIGN / "028ft-439lb-225fps-A.toml"


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("header.csv", "time [s],force [lbf]\n"),
        ("header.txt", "time [s]\tforce [lbf]\n\n"),
        ("preamble.txt", "StartTime: 2020-11-16 12:46:12.268\nTime(s)\tLoad(lbf)\n"),
        ("units_row.csv", "Time;Load\ns;lbf\n"),
        ("one_column.csv", "force [lbf]\n"),
    ],
)
def test_a_log_with_a_header_and_no_data_rows_says_so(name, text, tmp_path):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(exc.TableError) as info:
        read_log(path)
    message = str(info.value)
    assert name in message
    assert "has a header and no data rows" in message
    assert "in the last rows" not in message
    header_line = text.rstrip("\n").count("\n") + 1 - ("s;lbf" in text)
    assert info.value.line == header_line


def test_a_workbook_with_a_header_and_no_data_rows_says_so(tmp_path):
    path = tmp_path / "header.xlsx"
    pd.DataFrame(columns=["time [s]", "force [lbf]"]).to_excel(path, index=False)
    with pytest.raises(exc.TableError, match="has a header and no data rows") as info:
        read_log(path)
    assert "header.xlsx" in str(info.value) and info.value.line == 1


@pytest.mark.parametrize("text", ["", "\n   \n\t\n"])
def test_an_empty_log_says_it_is_empty(text, tmp_path):
    path = tmp_path / "empty.csv"
    path.write_text(text)
    with pytest.raises(exc.TableError, match="found an empty file") as info:
        read_log(path)
    assert "empty.csv" in str(info.value)


def test_a_film_with_a_header_and_no_data_rows_says_so(tmp_path):
    path = tmp_path / "film.csv"
    path.write_text("frame,projected_diameter_1 [in],projected_diameter_2 [in]\n")
    with pytest.raises(exc.TableError, match="film.csv:1: .*has a header and no data rows"):
        read_film(path, frame_rate="25 fps")


def test_the_command_line_says_so_in_one_line(tmp_path, capsys):
    path = tmp_path / "header.csv"
    path.write_text("time [s],force [lbf]\n")
    out = tmp_path / "out.csv"
    args = ["import", "--force", str(path), "--conditions", str(SHEET), "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "header.csv:1" in err[0] and "has a header and no data rows" in err[0]


def test_a_log_with_rows_still_reads(tmp_path):
    # a header and two rows: a table (the check is for no rows at all)
    path = tmp_path / "two.csv"
    path.write_text("time [s],force [lbf]\n0,1\n0.01,2\n")
    table = read_log(path)
    np.testing.assert_array_equal(table.numbers(table.columns["force"]), [1.0, 2.0])


# -- a unit of another dimension, in words ----------------------------------------


@pytest.mark.parametrize(
    ("unit", "words"),
    [
        ("kNm", "an energy or torque, force x length"),
        ("kN*m", "an energy or torque, force x length"),
        ("J", "an energy or torque, force x length"),
        ("kPa", "a pressure or stress, force / area"),
        ("psi", "a pressure or stress, force / area"),
        ("g", "a mass"),
        ("s", "a time"),
        ("ft/s^2", "an acceleration, length / time^2"),
        ("W", "a power, energy / time"),
        ("lbf*s", "an impulse or momentum, force x time"),
        ("Hz", "a frequency or rate, 1 / time"),
        ("N/m", "a force per length or stiffness, force / length"),
        ("kg/s", "a mass flow, mass / time"),
        ("ft", "a length"),
        ("ft^2", "an area"),
        ("slug/ft^3", "a density"),
        ("dimensionless", "no dimension"),
        ("kg/s^3", "of dimension mass / time^3"),
        ("m^2*kg/s^3/K", "of dimension length^2 x mass / (time^3 x temperature)"),
    ],
)
def test_dimension_in_words(unit, words):
    assert dimension_in_words(ureg.parse_units(unit.replace("^", "**")).dimensionality) == (
        words
    )


def test_a_force_column_in_knm_is_named_an_energy_or_torque(tmp_path):
    t = np.arange(0.0, 2.0, 0.002)
    f = 0.1 + 20 * np.exp(-(((t - 0.5) / 0.02) ** 2)) + 10 * np.exp(-(((t - 1) / 0.2) ** 2))
    path = tmp_path / "knm.csv"
    path.write_text(
        "Time (s),Load (kNm)\n"
        + "".join(f"{a:.3f},{b:.4f}\n" for a, b in zip(t, f, strict=True))
    )
    with pytest.raises(exc.UnitError) as info:
        import_test(path, conditions=SHEET)
    message = str(info.value)
    assert "knm.csv" in message and info.value.field == "Load"
    assert "expected a force unit" in message
    assert "'kNm' (an energy or torque, force x length; from the header)" in message


def test_every_unit_check_names_the_dimension(tmp_path):
    with pytest.raises(exc.UnitError) as info:
        parse_unit("kNm", "force", field="force")
    assert "found 'kNm' (an energy or torque, force x length)" in str(info.value)
    with pytest.raises(exc.UnitError, match=r"found 'kPa' \(a pressure or stress"):
        parse_unit("kPa", "length")
    with pytest.raises(exc.UnitError, match=r"found 's' \(a time\)"):  # as before
        parse_unit("s", "length")
    record = (
        "# parashock record v1\n# test_id: R\n# nominal_diameter: 28 ft\n"
        "# suspended_weight: 439 lbf\n# snatch_velocity: 225 ft/s\n# altitude: 6075 ft\n"
        "time [s],force [kN*m]\n0,1\n0.1,2\n"
    )
    with pytest.raises(exc.UnitError, match=r"r.csv:7, field 'force'.*energy or torque"):
        parse_record(record, "r.csv")
    film = tmp_path / "film.csv"
    film.write_text("time [s],projected_area [ft^3]\n0.1,1\n0.2,2\n")
    with pytest.raises(exc.UnitError, match=r"found 'ft\^3' \(a volume\)"):
        read_film(film)


def test_an_unknown_force_unit_says_it_is_unknown(tmp_path):
    source = CAMPAIGN / "028ft-439lb-225fps-A.txt"
    log = tmp_path / "log.txt"
    shutil.copy(source, log)
    text = log.read_text().replace("Load (lbf)", "Load (blorbs)")
    log.write_text(text)
    with pytest.raises(exc.UnitError) as info:
        import_test(log, conditions=SHEET)
    assert "'blorbs' (an unknown unit; from the header)" in str(info.value)
