"""One test per defect of issue 25, each on its minimal input built here.

Each asserts what README.md promises: a ``ParashockError`` (an ``InputError`` for bad
input) whose message names the file or the field, no warning of another library, no
log line of npTDMS, no hang (20 s), finite results, and through the command line exit
2 (or 1 for a failure on valid input) with exactly one stderr line.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock.cli import main
from parashock.exceptions import InputError, ParashockError, UnitError
from parashock.ingest import import_test, read_film, read_log, read_manifest
from tests.conftest import PREDICT_44

from .harness import (
    REGRESSION_LIMIT,
    REPO,
    check_batch,
    check_extraction,
    check_film,
    check_functions,
    check_intervals,
    check_raw_table,
    check_record,
    problems,
    run_case,
)

pytestmark = pytest.mark.xdist_group("fuzz-regressions")

SYNTH = REPO / "datasets" / "usaf-synthetic"
CAMPAIGN = REPO / "datasets" / "raw-campaign"
RAW = REPO / "tests" / "data" / "raw"
SHEET = RAW / "fixture.toml"
TABLE = REPO / "src" / "parashock" / "data" / "unique_functions.csv"
FORCES = [0, 0, 0, 0, 5, 10, 8, 4, 6, 12, 20, 15]  # the fixture logs' force [lbf]
RECORD = """# parashock record v1
# test_id: R-1
# nominal_diameter: 28 ft
# suspended_weight: 439 lbf
# snatch_velocity: 225 ft/s
# altitude: 6075 ft
# filling_time: 0.93 s
time [s],force [lbf],projected_area [ft^2]
0.000,35.1,10.2
0.020,36.0,
0.040,37.2,11.0
"""
PREDICT = PREDICT_44


# ---------------------------------------------------------------------- helpers


def _held(call, check=None):
    """The outcome of ``call``, failing on anything but a ParashockError or a result
    that passes ``check`` (and on any foreign warning, log line or hang)."""
    outcome = run_case(call, check, limit=REGRESSION_LIMIT, what="regression")
    found = problems(outcome)
    assert not found, "\n".join(found)
    return outcome


def _named_error(call, kind=InputError, words=()):
    """``call`` raises ``kind`` whose message holds every one of ``words``."""
    outcome = _held(call)
    assert isinstance(outcome.error, kind), (
        f"expected {kind.__name__}, found {outcome.error!r} (result {outcome.value!r})"
    )
    message = str(outcome.error)
    for word in words:
        assert word in message, f"{word!r} not in the message {message!r}"
    return outcome.error


def _cli(argv, capfd):
    """``(exit status, non-warning stderr lines, stdout)`` of ``main(argv)``."""

    def call():
        try:
            return main([str(a) for a in argv])
        except SystemExit as exc:
            return exc.code

    outcome = _held(call)
    out, err = capfd.readouterr()
    assert outcome.error is None, f"main raised {outcome.error!r}"
    assert "Traceback" not in err, err
    command = str(argv[0])
    lines = [s for s in err.splitlines() if s.strip()]
    others = [s for s in lines if not s.startswith(f"parashock {command}: warning:")]
    return outcome.value, others, out


def _cli_error(argv, capfd, words=(), codes=(2,), out=None):
    code, lines, _ = _cli(argv, capfd)
    assert code in codes, (code, lines)
    assert len(lines) == 1, f"expected one stderr line, found {lines}"
    for word in words:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"
    if out is not None:
        assert not Path(out).exists()
    return lines[0]


def _write(path: Path, text, encoding="utf-8") -> Path:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding=encoding)
    return path


def _log(header: str, times=None) -> str:
    times = times if times is not None else [i / 100 for i in range(len(FORCES))]
    return header + "\n" + "".join(f"{t},{f}\n" for t, f in zip(times, FORCES, strict=True))


def _record_with(path: Path, old: str, new: str) -> Path:
    assert old in RECORD
    return _write(path, RECORD.replace(old, new))


def _small_record() -> str:
    return (SYNTH / "003ft-2lb-120fps-A.csv").read_text()


def _with_force_column(text: str, value) -> str:
    """The record with every force cell replaced by ``value(old cell)``."""
    lines = text.splitlines()
    out = []
    table = False
    for line in lines:
        if line.startswith("#"):
            out.append(line)
        elif not table:
            out.append(line)
            table = True
        else:
            cells = line.split(",")
            cells[1] = value(cells[1])
            out.append(",".join(cells))
    return "\n".join(out) + "\n"


def _table_with(tmp_path: Path, change) -> Path:
    """The shipped function table with ``change(lines)`` applied to its text lines."""
    lines = TABLE.read_text().splitlines()
    change(lines)
    return _write(tmp_path / "functions.csv", "\n".join(lines) + "\n")


def _intervals_with(tmp_path: Path, change) -> Path:
    def edit(lines):
        k = next(i for i, s in enumerate(lines) if s.startswith("# intervals: "))
        record = json.loads(lines[k][len("# intervals: ") :])
        change(record)
        lines[k] = "# intervals: " + json.dumps(record)

    return _table_with(tmp_path, edit)


def _cell(lines, column: str, T: float, value: str):
    header = next(i for i, s in enumerate(lines) if s.startswith("T,"))
    names = lines[header].split(",")
    j = names.index(column)
    for i in range(header + 1, len(lines)):
        cells = lines[i].split(",")
        if abs(float(cells[0]) - T) < 1e-9:
            cells[j] = value
            lines[i] = ",".join(cells)
            return
    raise AssertionError(f"no row T = {T}")


def _usaf44():
    from parashock.conditions import Conditions

    return Conditions(
        nominal_diameter=28 * 0.3048,
        suspended_mass=439 * 4.4482216152605 / 9.80665,
        snatch_velocity=225 * 0.3048,
        air_density=1.0216378,
    )


def _tdms(path: Path, properties=None, samples: int = 400) -> Path:
    from nptdms import ChannelObject, TdmsWriter

    t = np.arange(samples) / 1000
    force = 50 + 400 * np.sin(np.clip(t - 0.1, 0, None) * 8) ** 2
    props = {"unit_string": "lbf", "wf_increment": 0.001, "wf_start_offset": 0.0}
    props.update(properties or {})
    props = {k: v for k, v in props.items() if v is not None}
    with TdmsWriter(path) as writer:
        writer.write_segment([ChannelObject("Loads", "Riser", force, properties=props)])
    return path


# ------------------------------------------- 1. exceptions that are not the package's


def test_manifest_of_three_bytes_is_a_named_error(tmp_path, capfd):
    manifest = _write(tmp_path / "tests.csv", b"\n#\n")
    _named_error(lambda: read_manifest(manifest), words=("tests.csv",))
    out = tmp_path / "ds"
    _cli_error(
        ["import", "--manifest", manifest, "--out", out], capfd, ["tests.csv"], out=out
    )


@pytest.mark.parametrize("value", ["abc", "25.64 fps", "inf", "nan"])
def test_manifest_frame_zero_that_is_not_a_frame_number(tmp_path, value):
    folder = tmp_path / "campaign"
    folder.mkdir()
    manifest = _write(
        folder / "tests.csv",
        f"log,conditions,frame_zero\n{RAW / 'clock.csv'},{SHEET},{value}\n",
    )
    _named_error(lambda: read_manifest(manifest), words=("tests.csv", "frame_zero"))


def test_manifest_cell_beyond_the_csv_field_limit(tmp_path):
    manifest = _write(
        tmp_path / "tests.csv", f"log,notes\n{RAW / 'clock.csv'},{'x' * 200_000}\n"
    )
    _named_error(lambda: ps.import_campaign(manifest), words=("tests.csv",))


def test_manifest_path_too_long_for_the_file_system(tmp_path, capfd):
    manifest = _write(tmp_path / "tests.csv", f"log,conditions\n{'x' * 5000}.csv,{SHEET}\n")
    _named_error(lambda: ps.import_campaign(manifest), words=("tests.csv",))
    out = tmp_path / "ds"
    _cli_error(
        ["import", "--manifest", manifest, "--out", out], capfd, ["tests.csv"], out=out
    )


@pytest.mark.parametrize(
    ("header", "options", "column"),
    [
        ("Zeit [in],Kraft [lbf]", {"time_column": "Zeit"}, "Zeit"),
        ("time [degC],force [lbf]", {}, "time"),
        ("Zeit [degC],Kraft [lbf]", {"time_column": "Zeit"}, "Zeit"),
        ("time [m**],force [lbf]", {}, "time"),
    ],
)
def test_log_clock_with_a_unit_of_another_dimension(
    tmp_path, capfd, header, options, column
):
    log = _write(tmp_path / "log.csv", _log(header))
    _named_error(
        lambda: import_test(log, conditions=SHEET, **options),
        UnitError,
        ("log.csv", column),
    )
    argv = ["import", "--force", log, "--conditions", SHEET, "--out", tmp_path / "r.csv"]
    if options:
        argv += ["--time-column", options["time_column"]]
    _cli_error(argv, capfd, ["log.csv", column], out=tmp_path / "r.csv")


@pytest.mark.parametrize("unit", ["in", "degC"])
def test_whole_seconds_column_with_a_unit_of_another_dimension(tmp_path, unit):
    text = (RAW / "seconds_index.csv").read_text().replace("Second", f"Second [{unit}]", 1)
    log = _write(tmp_path / "log.csv", text)
    _named_error(
        lambda: import_test(log, conditions=SHEET), UnitError, ("log.csv", "Second")
    )


def test_unit_m_star_star_is_a_unit_error(tmp_path):
    # pint's AssertionError on 'm**', in every place a unit is read
    record = _record_with(tmp_path / "a.csv", "force [lbf]", "force [m**]")
    _named_error(lambda: ps.read_record(record), UnitError, ("a.csv", "force"))
    header = _record_with(tmp_path / "b.csv", "28 ft", "28 m**")
    _named_error(lambda: ps.read_record(header), UnitError, ("b.csv", "nominal_diameter"))
    log = _write(tmp_path / "log.csv", _log("time [s],Load [m**]"))
    _named_error(lambda: import_test(log, conditions=SHEET), UnitError, ("log.csv", "Load"))
    film = _write(tmp_path / "film.csv", "time [s],projected_area [m**]\n0,1\n0.01,2\n")
    _named_error(lambda: read_film(film), UnitError, ("film.csv", "projected_area"))
    matrix = (REPO / "tests" / "data" / "matrix_valid.csv").read_text()
    matrix = _write(tmp_path / "m.csv", matrix.replace("[ft/s]", "[m**]"))
    _named_error(lambda: ps.read_matrix(matrix), UnitError, ("m.csv", "snatch_velocity"))
    tdms = _tdms(tmp_path / "x.tdms", {"unit_string": "m**"})
    _named_error(
        lambda: import_test(tdms, conditions=SHEET, force_column="Loads/Riser"),
        UnitError,
        ("x.tdms", "Riser"),
    )


def _damaged_tdms(tmp_path: Path) -> list[Path]:
    whole = _tdms(tmp_path / "whole.tdms")
    data = whole.read_bytes()
    paths = []
    for k, cut in enumerate((8, 28, 100, len(data) // 2, len(data) - 3)):
        paths.append(_write(tmp_path / f"cut{k}.tdms", data[:cut]))
    # the waveform's increment without its start offset: npTDMS's time_track KeyError
    paths.append(_tdms(tmp_path / "no_offset.tdms", {"wf_start_offset": None}))
    paths.append(_tdms(tmp_path / "text_offset.tdms", {"wf_start_offset": "abc"}))
    return paths


def test_damaged_tdms_is_one_named_error(tmp_path):
    for path in _damaged_tdms(tmp_path):
        outcome = _held(lambda path=path: read_log(path), check_raw_table)
        if outcome.error is not None:  # read with its time base, or refused by name
            assert isinstance(outcome.error, InputError), (path.name, outcome.error)
            assert path.name in str(outcome.error), str(outcome.error)


def test_damaged_tdms_import_prints_one_line(tmp_path):
    path = _damaged_tdms(tmp_path)[3]  # half a file: npTDMS logs about its last segment
    out = tmp_path / "r.csv"
    name = "parashock import: "
    run = subprocess.run(
        [sys.executable, "-m", "parashock", "import", "--force", str(path)]
        + ["--conditions", str(SHEET), "--force-column", "Loads/Riser", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = [s for s in run.stderr.splitlines() if s.strip()]
    assert all(s.startswith(name) for s in lines), lines  # no npTDMS log line
    assert run.returncode in (0, 2), run.stderr
    if run.returncode == 2:
        errors = [s for s in lines if not s.startswith(name + "warning:")]
        assert len(errors) == 1 and path.name in errors[0], lines
        assert not out.exists()


def test_tiny_nominal_diameter_is_refused(tmp_path):
    record = _record_with(tmp_path / "r.csv", "28 ft", "1e-300 ft")
    _named_error(lambda: ps.read_record(record), words=("r.csv", "nominal_diameter"))


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("28 ft", "1e200 ft", "nominal_diameter"),
        ("28 ft", "1e160 ft", "nominal_diameter"),
        ("225 ft/s", "1e200 ft/s", "snatch_velocity"),
        ("0.93 s", "1e300 s", "filling_time"),
    ],
)
def test_header_value_that_overflows_in_the_model_is_refused(tmp_path, old, new, field):
    record = _record_with(tmp_path / "r.csv", old, new)
    _named_error(lambda: ps.read_record(record), words=("r.csv", field))


@pytest.mark.parametrize("value", ["0", "0.0", "-0"])
def test_record_with_a_constant_force_extracts_or_fails_by_name(tmp_path, capfd, value):
    folder = tmp_path / "ds"
    folder.mkdir()
    path = _write(folder / "c.csv", _with_force_column(_small_record(), lambda _: value))
    record = ps.read_record(path)
    outcome = _held(lambda: ps.extract(record), check_extraction)
    assert outcome.error is None or isinstance(outcome.error, ParashockError)
    out = tmp_path / "ex"
    code, lines, _ = _cli(
        ["extract", folder, "--out", out, "--no-plots", "--no-bands"], capfd
    )
    assert code in (0, 1, 2)
    if code:
        assert len(lines) == 1 and not out.exists(), lines


@pytest.mark.parametrize(
    "change",
    [
        lambda r: r["fold_of"].__setitem__(0, 99),
        lambda r: r["fold_of"].__setitem__(0, -31),
        lambda r: r.__setitem__("fold_of", r["fold_of"][:5]),
        lambda r: r.__setitem__("residuals", {q: v[:3] for q, v in r["residuals"].items()}),
        lambda r: r.__setitem__("groups", 1),
        lambda r: r.__setitem__("fold_of", [[k] for k in r["fold_of"]]),
    ],
    ids=[
        "fold-99",
        "fold-negative",
        "folds-short",
        "residuals-short",
        "one-group",
        "nested",
    ],
)
def test_mangled_fold_list_in_a_function_table(tmp_path, capfd, change):
    from parashock.intervals import Calibration
    from parashock.options import ModelOptions

    table = _intervals_with(tmp_path, change)

    def call():
        functions = ps.read_functions(table)
        calibration = Calibration.from_table(functions, source=str(table))
        return calibration.intervals([_usaf44()], 0.9, ModelOptions())

    _named_error(call, words=("functions.csv",))
    _cli_error([*PREDICT, "--functions", table, "--json"], capfd, ["functions.csv"])


def test_column_number_beyond_the_integer_digit_limit(tmp_path, capfd):
    log = RAW / "paren_units.csv"
    digits = "9" * 5000
    _named_error(
        lambda: import_test(log, conditions=SHEET, force_column=digits),
        words=("paren_units.csv",),
    )
    out = tmp_path / "r.csv"
    argv = ["import", "--force", log, "--conditions", SHEET, "--force-column", digits]
    _cli_error([*argv, "--out", out], capfd, ["--force-column"], out=out)


# --------------------------------------- 2. non-finite values where finite are promised


def test_force_that_overflows_in_si_is_refused(tmp_path):
    record = _record_with(tmp_path / "r.csv", "35.1", "1e308")
    _named_error(lambda: ps.read_record(record), words=("r.csv", "force"))
    _named_error(lambda: ps.read_dataset(tmp_path), words=("r.csv", "force"))
    log = _write(tmp_path / "log.csv", _log("t(s),F(lbf)").replace(",20\n", ",1e308\n"))
    _named_error(lambda: import_test(log, conditions=SHEET), words=("log.csv",))


def test_film_area_that_overflows_in_si_is_refused(tmp_path):
    film = _write(
        tmp_path / "film.csv",
        "time [s],projected_area [ft^2]\n0.05,1\n0.06,1e308\n0.07,4\n",
    )
    _named_error(lambda: read_film(film), words=("film.csv",))
    diameters = _write(
        tmp_path / "d.csv",
        "time [s],projected_diameter [ft]\n0.05,1\n0.06,1e200\n0.07,4\n",
    )
    _named_error(lambda: read_film(diameters), words=("d.csv",))


def _validated(folder: Path, tmp_path: Path, capfd):
    """The report's rows of ``validate folder``, or None when it refused by name."""
    import pandas as pd

    out = tmp_path / f"{folder.name}-report.csv"
    code, lines, _ = _cli(["validate", folder, "--out", out], capfd)
    if code:
        assert code == 2 and len(lines) == 1 and not out.exists(), (code, lines)
        return None
    return pd.read_csv(out)


def _forces_hold(report) -> None:
    failed = report.filter(like="failure").fillna("").astype(str).agg("".join, axis=1)
    ok = (failed.str.strip() == "").to_numpy()
    for column in [c for c in report.columns if c.startswith("max_force")]:
        values = report[column].to_numpy(dtype=float)
        assert np.all(np.isfinite(values[ok]) & (values[ok] > 0)), (column, values)


def test_validate_reports_no_infinite_measured_force(tmp_path, capfd):
    folder = tmp_path / "records"
    folder.mkdir()
    _record_with(folder / "huge.csv", "35.1", "1e308")  # inf in SI
    report = _validated(folder, tmp_path, capfd)
    if report is not None:
        _forces_hold(report)


def test_validate_reports_no_zero_force_without_a_failure(tmp_path, capfd):
    folder = tmp_path / "matrix"
    folder.mkdir()
    _write(
        folder / "m.csv",
        "test_id,nominal_diameter [ft],suspended_weight [lbf],snatch_velocity [ft/s],"
        "altitude [ft],max_force [lbf]\n"
        "M-1,120,5,600,0,1000\nM-2,1,20000,20,60000,1000\nM-3,120,5,20,60000,1000\n"
        "M-4,1,5,600,0,1000\nM-5,28,439,225,6075,1e308\n",
    )
    report = _validated(folder, tmp_path, capfd)
    if report is not None:
        _forces_hold(report)


def test_function_table_cell_of_minus_1e12_is_not_a_success(tmp_path, capfd):
    table = _table_with(tmp_path, lambda lines: _cell(lines, "inflow_ratio", 0.01, "-1e12"))

    def call():
        functions = ps.read_functions(table)
        return ps.solve_batch(functions, [_usaf44()], errors="report", histories=False)

    outcome = _held(call, check_batch)  # refused at reading, or a failure: no success
    if outcome.error is not None:
        assert isinstance(outcome.error, InputError) and "functions.csv" in str(
            outcome.error
        )
    code, lines, out = _cli([*PREDICT, "--functions", table, "--json"], capfd)
    assert code in (1, 2) and len(lines) == 1, (code, lines, out)


@pytest.mark.parametrize(
    ("column", "T", "value"),
    [("area_ratio", 0.5, "0.0001"), ("area_ratio", 0.3, "-0.2"), ("area_ratio", 0.9, "0")],
)
def test_function_table_with_a_negative_or_non_monotone_area_is_refused(
    tmp_path, column, T, value
):
    table = _table_with(tmp_path, lambda lines: _cell(lines, column, T, value))
    _named_error(lambda: ps.read_functions(table), words=("functions.csv", "area_ratio"))


@pytest.mark.parametrize(
    "change",
    [
        lambda r: r.__setitem__(
            "residuals", {q: [None] * len(v) for q, v in r["residuals"].items()}
        ),
        lambda r: r.__setitem__(
            "residuals", {q: [1e308] * len(v) for q, v in r["residuals"].items()}
        ),
    ],
    ids=["no-residuals", "residuals-1e308"],
)
def test_cv_plus_interval_is_never_zero_to_infinity(tmp_path, capfd, change):
    from parashock.intervals import Calibration
    from parashock.options import ModelOptions

    table = _intervals_with(tmp_path, change)

    def call():
        functions = ps.read_functions(table)
        calibration = Calibration.from_table(functions, source=str(table))
        return calibration.intervals([_usaf44()], 0.9, ModelOptions())

    outcome = _held(call, check_intervals)  # refused by name, or finite bounds
    if outcome.error is not None:
        assert "functions.csv" in str(outcome.error)
    code, lines, out = _cli([*PREDICT, "--functions", table, "--json"], capfd)
    if code == 0:
        summary = json.loads(out)
        for key in ("max_force", "filling_time", "peak_time"):
            interval = summary.get(f"{key}_interval")
            if interval is not None:  # else "interval": the reason there is none
                assert np.isfinite([interval["low"], interval["high"]]).all(), interval
                assert 0 < interval["low"] <= interval["high"], interval
    else:
        assert code == 2 and len(lines) == 1 and "functions.csv" in lines[0], lines


# ------------------------------------------------------------------------ 3. hangs


def test_paper_extraction_with_a_snatch_velocity_of_1e_320(tmp_path):
    text = _small_record().replace("120 ft/s", "1e-320 ft/s")
    path = _write(tmp_path / "r.csv", text)

    def call():
        return ps.extract(ps.read_record(path), method="paper")

    outcome = _held(call, check_extraction)
    assert isinstance(outcome.error, ParashockError), outcome.error
    assert "snatch" in str(outcome.error) or "velocity" in str(outcome.error)


@pytest.mark.parametrize(
    "line",
    ["1," * 500_000, "1 " * 50_000, "1;" * 100_000, "1\t" * 60_000],
    ids=["1MB-commas", "100kB-spaces", "200kB-semicolons", "120kB-tabs"],
)
def test_film_of_one_long_line(tmp_path, line):
    film = _write(tmp_path / "film.csv", line)
    _named_error(lambda: read_film(film, frame_rate="25 fps"), words=("film.csv",))


def test_film_with_a_long_line_inside(tmp_path):
    lines = (CAMPAIGN / "028ft-439lb-225fps-A-film.csv").read_text().splitlines()
    lines.insert(5, "a" * 100_000)
    film = _write(tmp_path / "film.csv", "\n".join(lines) + "\n")
    _named_error(
        lambda: read_film(film, frame_rate="25.64 fps", frame_zero=1000),
        words=("film.csv",),
    )


# -------------------------------------------------------- 4. warnings that escape


@pytest.mark.parametrize("spike", ["1e300", "-1e300", "1e250"])
def test_force_spike_of_absurd_size_raises_no_runtime_warning(tmp_path, spike):
    count = iter(range(10**6))
    text = _with_force_column(_small_record(), lambda c: spike if next(count) == 40 else c)
    path = _write(tmp_path / "r.csv", text)

    def call():
        return ps.extract(ps.read_record(path), method="paper")

    _held(call, check_extraction)


@pytest.mark.parametrize(
    "line",
    [
        "# parachute_weight: 1e308 lbf",
        "# load_drag_area: 1e308 ft^2",
        "# drag_coefficient: 1e308",
        "# suspension_line_length: 1e308 ft",
        "# full_open_area: 1e308 ft^2",
        "# trajectory_angle: 1e308 deg",
    ],
)
def test_header_value_of_1e308_raises_no_runtime_warning(tmp_path, line):
    path = _record_with(tmp_path / "r.csv", "# filling_time", f"{line}\n# filling_time")
    functions = ps.read_functions(TABLE)

    def call():
        record = ps.read_record(path)
        return record, ps.solve_batch(functions, [record.conditions], errors="report")

    outcome = _held(call, lambda r: check_record(r[0]) + check_batch(r[1]))
    if outcome.error is not None:
        key = line[2:].split(":")[0]
        assert isinstance(outcome.error, InputError) and key in str(outcome.error)


def test_record_rows_with_more_cells_than_the_header(tmp_path):
    text = RECORD.replace(
        "time [s],force [lbf],projected_area [ft^2]", "time [s],force [lbf]"
    )
    path = _write(tmp_path / "r.csv", text)
    _named_error(lambda: ps.read_record(path), words=("r.csv",))


def test_numpy_warnings_never_reach_stderr_as_raw_text(tmp_path):
    folder = tmp_path / "ds"
    folder.mkdir()
    count = iter(range(10**6))
    text = _with_force_column(
        _small_record(), lambda c: "1e300" if next(count) == 40 else c
    )
    _write(folder / "spike.csv", text)
    out = tmp_path / "ex"
    run = subprocess.run(
        [sys.executable, "-m", "parashock", "extract", str(folder), "--out", str(out)]
        + ["--extraction", "paper", "--no-plots", "--no-bands"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode in (0, 1, 2), run.stderr
    lines = [s for s in run.stderr.splitlines() if s.strip()]
    # one line each, the command's own: not Python's "file.py:12: RuntimeWarning: ..."
    # followed by the source line
    assert all(s.startswith("parashock extract: ") for s in lines), lines
    assert not re.search(r"\.py:\d+: \w*Warning: ", run.stderr), run.stderr


# ------------------------------------------------------------ 5. messages without a place


@pytest.mark.parametrize(
    "options",
    [
        ["--suspension-line-length", "0.5 ft"],
        ["--suspension-line-length", "1e-3 ft"],
        ["--suspension-line-length", "3 ft", "--full-open-area", "0.5"],
    ],
)
def test_predict_canopy_geometry_error_names_a_field(capfd, options):
    line = _cli_error([*PREDICT, *options], capfd)
    names = ("suspension-line-length", "nominal-diameter", "full-open-area")
    fields = [n for name in names for n in (f"--{name}", name.replace("-", "_"))]
    assert any(f in line for f in fields), line


# ------------------------------------------------ what the model returns outside its range


def _random_designs(n: int, seed: int = 25):
    """Designs over the range of issue 25's draw (D0 1-120 ft, W 5-20,000 lbf, v_s
    20-600 ft/s, 0-60,000 ft)."""
    from parashock.atmosphere import air_density
    from parashock.conditions import Conditions

    rng = np.random.default_rng(seed)

    def spread(low, high):  # log-uniform: as many light large canopies as heavy small
        return np.exp(rng.uniform(np.log(low), np.log(high), n))

    d0 = spread(1, 120) * 0.3048
    mass = spread(5, 20_000) * 4.4482216152605 / 9.80665
    v = spread(20, 600) * 0.3048
    rho = [air_density(h) for h in rng.uniform(0, 60_000, n) * 0.3048]
    return [
        Conditions(nominal_diameter=a, suspended_mass=b, snatch_velocity=c, air_density=r)
        for a, b, c, r in zip(d0, mass, v, rho, strict=True)
    ]


@pytest.fixture(scope="module")
def random_batch():
    functions = ps.read_functions(TABLE)
    outcome = _held(
        lambda: ps.solve_batch(
            functions, _random_designs(400), errors="report", histories=False
        )
    )
    return outcome.value


def test_solve_batch_marks_a_peak_at_snatch(random_batch):
    assert not check_batch(random_batch)
    at_snatch = [
        k
        for k in range(len(random_batch))
        if k not in random_batch.failures
        and random_batch.peak_time[k] <= 1e-9 * random_batch.filling_time[k]
    ]
    assert at_snatch, "the draw holds no case that peaks at snatch: the test is void"
    for k in at_snatch:
        assert random_batch.status(k).startswith("extrapolated"), (
            k,
            random_batch.status(k),
        )


def test_solve_batch_marks_fills_over_100_s(random_batch):
    long_fills = [
        k
        for k in range(len(random_batch))
        if k not in random_batch.failures and random_batch.filling_time[k] > 100.0
    ]
    assert long_fills, "the draw holds no fill over 100 s: the test is void"
    for k in long_fills:
        status = random_batch.status(k)
        assert status.startswith("extrapolated"), (k, random_batch.filling_time[k], status)


def test_all_the_fixture_inputs_still_read(tmp_path):
    # the regressions above are only meaningful if the unmutated inputs read cleanly
    assert not check_record(
        _held(lambda: ps.read_record(SYNTH / "003ft-2lb-120fps-A.csv")).value
    )
    assert not check_functions(_held(lambda: ps.read_functions(TABLE)).value)
    film = CAMPAIGN / "028ft-439lb-225fps-A-film.csv"
    value = _held(lambda: read_film(film, frame_rate="25.64 fps", frame_zero=1000)).value
    assert not check_film(value)
    value = _held(lambda: read_log(_tdms(tmp_path / "ok.tdms"))).value
    assert not check_raw_table(value) and value.time is not None
