"""Raw test data to records: a force (or acceleration) log, a film table, a test sheet.

:func:`import_test` turns the files a test produces into a record v1: the log's
clock shifted to the snatch-force peak (or line stretch, or kept), pre-trigger rows
dropped and counted, the load-cell offset removed on request, the film's frames on
the same clock, the test sheet's keys as the header, and the filling time from the
sheet or, failing that, from the film. :func:`import_campaign` does it for every
row of a manifest.
"""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from parashock.exceptions import (
    DataWarning,
    FileFormatError,
    InputError,
    MissingFieldError,
    OptionsError,
    TableError,
    UnitError,
)
from parashock.ingest.film import Film, film_filling_time, read_film
from parashock.ingest.logs import RawTable, read_log
from parashock.ingest.timebase import (
    LINE_STRETCH_LEVEL,
    find_line_stretch,
    find_snatch,
    log_time,
    pre_trigger_level,
)
from parashock.io.fields import QUANTITY_FIELDS, conditions_from_fields
from parashock.io.record_csv import TestRecord, make_record
from parashock.units import STANDARD_GRAVITY, from_si, parse_number_and_unit, parse_unit

__all__ = [
    "TIME_ZEROS",
    "read_test_sheet",
    "import_test",
    "import_campaign",
    "ImportResult",
    "ACCELERATION_UNITS",
    "read_manifest",
    "MANIFEST_OPTIONS",
]

TIME_ZEROS = ("snatch", "line-stretch", "keep")

#: Units of acceleration a log may give, to m/s^2 (``g`` is standard gravity here,
#: never the gram).
ACCELERATION_UNITS = {
    "g": STANDARD_GRAVITY,
    "g0": STANDARD_GRAVITY,
    "gee": STANDARD_GRAVITY,
    "g_n": STANDARD_GRAVITY,
    "m/s^2": 1.0,
    "m/s2": 1.0,
    "m/s**2": 1.0,
    "ft/s^2": 0.3048,
    "ft/s2": 0.3048,
    "ft/s**2": 0.3048,
}

_FORCE_NAMES = ("force", "riserforce", "load", "loadcell", "tension", "f")
_COUNT_UNITS = {"counts", "count", "cnt", "adc", "raw", "v", "mv"}


# ----------------------------------------------------------------------- test sheet


def read_test_sheet(path) -> tuple[dict[str, str], dict[str, int]]:
    """The record header keys of a TOML test sheet, as header text, with their lines.

    Values are strings as a header writes them (``nominal_diameter = "28 ft"``);
    numbers are taken as written (``drag_coefficient = 0.75``) and refused later
    where the key needs a unit.

    Returns
    -------
    tuple
        ``(fields, lines)``: key -> text, key -> line in the file.
    """
    from parashock.io.csvtext import read_text

    path = Path(path)
    text = read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"expected TOML, found: {exc}", source=str(path)) from None
    lines = {}
    fields = {}
    for key, value in data.items():
        match = re.search(rf"^\s*{re.escape(key)}\s*=", text, flags=re.MULTILINE)
        line = text[: match.start()].count("\n") + 1 if match else None
        lines[key] = line
        if isinstance(value, dict | list):
            raise FileFormatError(
                f'expected a value ("28 ft"), found a {type(value).__name__}',
                source=str(path),
                line=line,
            )
        if isinstance(value, bool):
            value = "true" if value else "false"
        if isinstance(value, int | float) and key in QUANTITY_FIELDS:
            kind = QUANTITY_FIELDS[key]
            if kind not in ("dimensionless", "angle"):
                raise UnitError(
                    f'expected a quantity with its unit ("{value} <unit>", '
                    f"{_kind_unit(kind)}), found the number {value!r}",
                    source=str(path),
                    line=line,
                    field=key,
                )
        fields[key] = str(value).strip()
    return fields, lines


def _kind_unit(kind: str) -> str:
    from parashock.units import _WANTED

    return _WANTED[kind]


def _merge_fields(sheet, sheet_lines, options, source) -> dict[str, str]:
    fields = dict(sheet)
    for key, value in (options or {}).items():
        if value is None:
            continue
        value = str(value).strip()
        if key in sheet and sheet[key].strip() != value:
            raise OptionsError(
                f"conflicting values for '{key}': {source} line {sheet_lines.get(key)} "
                f"says '{sheet[key]}', the option --{key.replace('_', '-')} says '{value}'"
            )
        fields[key] = value
    return fields


# --------------------------------------------------------------------------- force


def _force_column(table: RawTable, name: str | None):
    if name is not None:
        return table.column(name, "--force-column")
    from parashock.ingest.logs import _fold

    found = [c for n, c in table.columns.items() if _fold(n.split("/")[-1]) in _FORCE_NAMES]
    if len(found) != 1:
        raise InputError(
            f"expected one force column (named force, load, riser force...), found "
            f"{len(found) or 'none'} among {table.names()}: give --force-column or "
            "--acceleration-column",
            source=table.source,
            field="force",
        )
    return found[0]


def _measured_force(table, column, force_unit, force_scale) -> tuple[np.ndarray, str]:
    """A force column in its unit (or readings times a scale) -> (values, unit)."""
    values = table.numbers(column)
    unit = column.unit
    if force_scale is not None:
        number, scale_unit = parse_number_and_unit(
            str(force_scale), "force", field="--force-scale"
        )
        return values * number, scale_unit
    if unit is not None and unit.strip().lower() in _COUNT_UNITS:
        raise UnitError(
            f"expected a force unit, found '{unit}': give --force-scale (force per "
            "reading, '0.0125 lbf')",
            source=table.source,
            field=column.name,
        )
    if force_unit is not None:
        given = parse_unit(str(force_unit), "force", field="--force-unit")
        if unit is not None and unit != given:
            raise OptionsError(
                f"--force-unit {given} conflicts with the unit '{unit}' of column "
                f"'{column.name}' in {table.source}"
            )
        unit = given
    if unit is None:
        raise UnitError(
            "expected a unit for the force ('force [lbf]' or --force-unit), found none",
            source=table.source,
            field=column.name,
        )
    unit = parse_unit(unit, "force", field=column.name, source=table.source)
    return values, unit


def _acceleration(table: RawTable, spec: str, unit_option) -> tuple[np.ndarray, str]:
    """The load's acceleration along its flight path (dv/dt). [m/s^2]

    ``spec``: one column (``ax``), one with its sign flipped (``-ax``), or several
    (``ax,ay,az``): their magnitude, taken as a deceleration (the load slows down
    while the canopy opens).
    """
    names = [n.strip() for n in spec.split(",") if n.strip()]
    sign = 1.0
    if len(names) == 1 and names[0].startswith("-"):
        sign, names = -1.0, [names[0][1:]]
    columns = [table.column(n, "--acceleration-column") for n in names]
    parts = []
    for column in columns:
        unit = column.unit or unit_option
        if unit is None:
            raise UnitError(
                "expected an acceleration unit (g, m/s^2, ft/s^2) in the header or "
                "--acceleration-unit, found none",
                source=table.source,
                field=column.name,
            )
        key = unit.strip().replace(" ", "")
        if key not in ACCELERATION_UNITS:
            raise UnitError(
                f"expected an acceleration unit (g, m/s^2, ft/s^2), found '{unit}'",
                source=table.source,
                field=column.name,
            )
        parts.append(table.numbers(column) * ACCELERATION_UNITS[key])
    if len(parts) == 1:
        how = f"'{names[0]}'" if sign > 0 else f"minus '{names[0]}'"
        return sign * parts[0], how
    magnitude = np.sqrt(np.sum(np.square(parts), axis=0))
    return -magnitude, "the magnitude of " + ", ".join(f"'{n}'" for n in names)


def _riser_force(acceleration, time, conditions, zero: int | None = None) -> np.ndarray:
    """F = m_l (g cos(theta) - a) - q S_load along the flight path. [N]

    The load's own drag needs its speed: v_s at the snatch (row ``zero``) plus the
    integral of the acceleration from there (trapezoids). Without ``zero`` (time
    zero not found yet) or a ``load_drag_area``, the drag is left out.
    """
    m = conditions.suspended_mass
    force = m * (STANDARD_GRAVITY * math.cos(conditions.trajectory_angle) - acceleration)
    if conditions.load_drag_area and zero is not None:
        steps = np.diff(time) * 0.5 * (acceleration[1:] + acceleration[:-1])
        v = np.r_[0.0, np.cumsum(steps)]
        v = conditions.snatch_velocity + v - v[zero]
        force = force - 0.5 * conditions.air_density * v * v * conditions.load_drag_area
    return force


# -------------------------------------------------------------------------- record


@dataclass
class ImportResult:
    """A record imported from raw files, and what was decided on the way.

    Attributes
    ----------
    record : TestRecord
    time_zero : float
        The log-clock time that became t = 0. [s]
    pre_trigger_rows : int
    tare_offset : float or None
        Removed load-cell offset, in the record's force unit.
    filling_time_source : str
        ``"sheet"``, ``"option"``, ``"film"`` or ``"none"``.
    notices : list of str
        What the user should know (a force-only record, say).
    """

    record: TestRecord
    time_zero: float
    pre_trigger_rows: int
    tare_offset: float | None
    filling_time_source: str
    notices: list[str] = field(default_factory=list)


def _time_zero(kind, time, force, level, source) -> tuple[int, int | None]:
    """(index of the row at t = 0, index of line stretch or None)."""
    if kind not in TIME_ZEROS:
        raise OptionsError(
            f"--time-zero: expected one of {', '.join(TIME_ZEROS)}, found '{kind}'"
        )
    pre = pre_trigger_level(force)  # once: a percentile of the whole log
    if kind == "keep":
        try:
            peak = find_snatch(force, pre_trigger=pre)
            stretch = find_line_stretch(force, peak, level, pre_trigger=pre)
        except TableError:
            stretch = None
        return int(np.searchsorted(time, 0.0)), stretch
    peak = find_snatch(force, source=source, pre_trigger=pre)
    stretch = find_line_stretch(force, peak, level, pre_trigger=pre)
    return (peak if kind == "snatch" else stretch), stretch


def _resolution(t: np.ndarray) -> int:
    """Decimals that keep a millionth of the smallest sample interval."""
    step = float(np.min(np.diff(t))) if t.size > 1 else 1.0
    return max(0, int(math.ceil(-math.log10(step))) + 6)


def import_test(
    force,
    film=None,
    conditions=None,
    *,
    force_column: str | None = None,
    acceleration_column: str | None = None,
    acceleration_unit: str | None = None,
    force_unit: str | None = None,
    force_scale: str | None = None,
    time_column: str | None = None,
    sample_rate=None,
    log_start: str | None = None,
    sheet: str | None = None,
    frame_rate=None,
    frame_zero: float = 0.0,
    time_zero: str = "snatch",
    line_stretch_level: float = LINE_STRETCH_LEVEL,
    tare: bool = False,
    fields: dict[str, str] | None = None,
    details: bool = False,
):
    """Import one test's raw files as a record v1.

    Parameters
    ----------
    force : str or pathlib.Path
        The force (or acceleration) log: delimited text, ``.xlsx`` or ``.tdms``.
    film : str or pathlib.Path, optional
        The film table (:func:`~parashock.ingest.film.read_film`).
    conditions : str, pathlib.Path or dict, optional
        The TOML test sheet, or its keys as a dict of header text.
    force_column, acceleration_column : str, optional
        The force column (found by name when not given), or the acceleration
        column(s) to compute it from: ``ax``, ``-ax`` or ``ax,ay,az``.
    acceleration_unit, force_unit : str, optional
        Units when the log's header gives none.
    force_scale : str, optional
        Force per reading of a column in counts or volts (``"0.0125 lbf"``).
    time_column, sample_rate, log_start :
        The log's clock (see :func:`~parashock.ingest.timebase.log_time`).
    sheet : str, optional
        Worksheet of an ``.xlsx`` log.
    frame_rate, frame_zero :
        The film's frame rate and the frame at the log's clock zero.
    time_zero : {"snatch", "line-stretch", "keep"}, optional
        What becomes t = 0: the snatch-force peak (default, the format's T = 0),
        line stretch (the first sample of the rise at ``line_stretch_level`` of the
        snatch peak), or the log's own zero.
    line_stretch_level : float, optional
        Fraction of the snatch peak's rise that marks line stretch.
    tare : bool, optional
        Remove the mean of the pre-trigger samples (before line stretch) from the
        force: the load cell's zero offset.
    fields : dict, optional
        Header keys given as options; a key also in the sheet must agree with it.
    details : bool, optional
        Return an :class:`ImportResult` rather than the record alone.

    Returns
    -------
    TestRecord or ImportResult
    """
    header, conditions_obj = _header_and_conditions(conditions, fields)
    table = read_log(force, sheet=sheet)
    time = log_time(
        table, time_column=time_column, sample_rate=sample_rate, start=log_start
    )
    if acceleration_column:
        acceleration, how = _acceleration(table, acceleration_column, acceleration_unit)
        values = _riser_force(acceleration, time, conditions_obj)  # drag: below
        unit = _record_force_unit(header)
        values = from_si(values, unit, "force")
    else:
        how = None
        values, unit = _measured_force(
            table, _force_column(table, force_column), force_unit, force_scale
        )
    finite = np.isfinite(values)
    if not finite.all():
        k = int(np.argmax(~finite))
        raise TableError(
            "expected a force in every row, found an empty cell",
            source=table.source,
            line=int(table.lines[k]),
        )
    zero, stretch = _time_zero(time_zero, time, values, line_stretch_level, table.source)
    if acceleration_column and conditions_obj.load_drag_area:
        values = from_si(
            _riser_force(acceleration, time, conditions_obj, zero), unit, "force"
        )
    offset = None
    if tare:
        quiet = values[:stretch] if stretch is not None else values[time < 0]
        if quiet.size == 0:
            raise TableError(
                "--tare needs pre-trigger samples (before line stretch), found none",
                source=table.source,
                field="force",
            )
        offset = float(np.mean(quiet))
        values = values - offset
    t0 = float(time[zero]) if time_zero != "keep" else 0.0
    t_record = time[zero:] - t0
    f_record = values[zero:]
    columns, header, tf_source = _with_film(
        header, film, frame_rate, frame_zero, t0, time, t_record, f_record, unit
    )
    notices = []
    header = _import_keys(header, table, film, time_zero, t0, zero, offset, unit, how)
    record = make_record(header, columns, source=str(force))
    if tf_source == "none":
        notices.append(
            f"{record.test_id}: no film and no filling_time: written force-only; it "
            "cannot be extracted without a filling time"
        )
    if not details:
        for notice in notices:
            warnings.warn(notice, DataWarning, stacklevel=2)
        return record
    return ImportResult(record, t0, zero, offset, tf_source, notices)


def _header_and_conditions(conditions, fields):
    if conditions is None:
        sheet, lines, name = {}, {}, "options"
    elif isinstance(conditions, dict):
        sheet, lines, name = {k: str(v) for k, v in conditions.items()}, {}, "conditions"
    else:
        sheet, lines = read_test_sheet(conditions)
        name = str(conditions)
    header = _merge_fields(sheet, lines, fields, name)
    header = (
        {"test_id": header.pop("test_id", ""), **header} if "test_id" in header else header
    )
    if not header.get("test_id", "").strip():
        raise MissingFieldError(
            "expected the key 'test_id' (in the test sheet or --test-id), found none",
            source=name,
            field="test_id",
        )
    return header, conditions_from_fields(header, source=name, lines=lines)


def _record_force_unit(header) -> str:
    weight = header.get("suspended_weight") or header.get("suspended_mass") or ""
    return "N" if re.search(r"\b(N|kN|kg|g)\b", weight) else "lbf"


def _with_film(
    header, film_path, frame_rate, frame_zero, t0, time, t_record, f_record, unit
):
    """The record's columns, its header, and where its filling time came from.

    The film's frames go on the log's rows or on rows of their own; the filling
    time comes from the film when the sheet has none.
    """
    header = dict(header)
    digits = _resolution(t_record)
    columns = {"time": ("s", np.round(t_record, digits)), "force": (unit, f_record)}
    tf_source = "sheet" if header.get("filling_time", "").strip() else "none"
    if film_path is None:
        return columns, header, tf_source
    film = read_film(film_path, frame_rate=frame_rate, frame_zero=frame_zero)
    _check_film_span(film, time)
    if tf_source == "none":
        t_fill, plateau, frames = film_filling_time(film.time, film.area_si())
        header["filling_time"] = f"{t_fill - t0:.4g} s"
        header["filling_time_source"] = (
            f"film (first time the area reaches its full-open plateau, the median of "
            f"{frames} frames)"
        )
        tf_source = "film"
    keep = film.time >= t0 - 1e-12
    if not keep.all():
        header["pre_trigger_frames"] = str(int(np.sum(~keep)))
    frame_t = np.round(film.time[keep] - t0, digits)
    all_t = np.union1d(columns["time"][1], frame_t)

    def placed(at, values):
        """``values`` on the rows of ``all_t`` at times ``at``, NaN elsewhere."""
        out = np.full(all_t.size, np.nan)
        out[np.searchsorted(all_t, at)] = values
        return out

    columns = {
        "time": ("s", all_t),
        "force": (unit, placed(columns["time"][1], f_record)),
        film.column: (film.unit, placed(frame_t, film.values[keep])),
    }
    if film.spread is not None:
        columns["projected_diameter_spread"] = (
            film.unit,
            placed(frame_t, film.spread[keep]),
        )
    return columns, header, tf_source


def _check_film_span(film: Film, time: np.ndarray) -> None:
    outside = (film.time < time[0] - 1e-9) | (film.time > time[-1] + 1e-9)
    if outside.any():
        k = int(np.argmax(outside))
        raise TableError(
            f"expected film frames within the log's time span ({time[0]:.6g} s to "
            f"{time[-1]:.6g} s on its clock), found one at {film.time[k]:.6g} s "
            "(is --frame-zero or --frame-rate right?)",
            source=film.source,
            line=int(film.lines[k]),
        )


def _import_keys(header, table, film, time_zero, t0, zero, offset, unit, how) -> dict:
    header = dict(header)
    sources = f"log {Path(table.source).name}"
    if film is not None:
        sources += f"; film {Path(film).name}"
    header["imported_from"] = sources
    header["time_zero"] = {
        "snatch": f"snatch-force peak, at {t0:.9g} s on the log's clock",
        "line-stretch": f"line stretch, at {t0:.9g} s on the log's clock",
        "keep": "the log's own zero",
    }[time_zero]
    header["pre_trigger_rows"] = str(zero)
    if offset is not None:
        header["tare_offset"] = f"{offset!r} {unit}"
    if how is not None:
        note = f"force from the load's acceleration ({how}): F = m_l (g cos(theta) - a)" + (
            " - q S_load" if header.get("load_drag_area") else ""
        )
        header["notes"] = f"{header['notes']}; {note}" if header.get("notes") else note
    return header


# ------------------------------------------------------------------------ campaign

#: Columns a manifest row may give, beside its files: the options of import_test.
MANIFEST_OPTIONS = (
    "force_column",
    "acceleration_column",
    "acceleration_unit",
    "force_unit",
    "force_scale",
    "time_column",
    "sample_rate",
    "log_start",
    "sheet",
    "frame_rate",
    "frame_zero",
    "time_zero",
    "tare",
)


def read_manifest(path) -> list[dict]:
    """The rows of a campaign manifest: ``log``, ``film``, ``conditions`` and options.

    Paths are relative to the manifest's folder; an empty cell is absent.
    """
    import csv

    from parashock.io.csvtext import read_text

    path = Path(path)
    rows = list(csv.DictReader(read_text(path).splitlines()))
    if not rows or "log" not in rows[0] and "force" not in rows[0]:
        raise FileFormatError(
            "expected a CSV with a 'log' column (and 'film', 'conditions'), found "
            + (", ".join(rows[0]) if rows else "no rows"),
            source=str(path),
        )
    known = {"log", "force", "film", "conditions", "test_id", *MANIFEST_OPTIONS}
    unknown = [c for c in rows[0] if c and c not in known]
    if unknown:
        raise FileFormatError(
            f"expected columns among {', '.join(sorted(known))}, found "
            + ", ".join(unknown),
            source=str(path),
            line=1,
        )
    out = []
    for number, row in enumerate(rows, start=2):
        cells = {k: v.strip() for k, v in row.items() if k and v and v.strip()}
        entry = {"line": number}
        for key in ("log", "force", "film", "conditions"):
            if key in cells:
                entry["force" if key == "log" else key] = path.parent / cells.pop(key)
        if "force" not in entry:
            raise FileFormatError(
                "expected a log file, found an empty cell",
                source=str(path),
                line=number,
                field="log",
            )
        if "tare" in cells:
            cells["tare"] = cells["tare"].lower() in ("1", "true", "yes")
        if "frame_zero" in cells:
            cells["frame_zero"] = float(cells["frame_zero"])
        if "test_id" in cells:
            entry["fields"] = {"test_id": cells.pop("test_id")}
        entry.update(cells)
        out.append(entry)
    return out


def import_campaign(manifest, *, skip_bad: bool = False, progress: bool = False, **options):
    """Import every test of a manifest.

    Parameters
    ----------
    manifest : str or pathlib.Path
        CSV with one row per test (:func:`read_manifest`).
    skip_bad : bool, optional
        Leave out a test whose files are bad and report it, rather than stop.
    progress : bool, optional
        Show a progress bar.
    **options
        Defaults for every row (a row's own cells win).

    Returns
    -------
    tuple
        ``(records, failures)``: the records, and ``(manifest line, message)`` of
        each test left out.
    """
    from tqdm import tqdm

    rows = read_manifest(manifest)
    records, failures = [], []
    bar = tqdm(
        rows, disable=None if progress else True, desc="import", unit="test", leave=False
    )
    for row in bar:
        line = row.pop("line")
        arguments = {**options, **row}
        try:
            records.append(import_test(**arguments))
        except InputError as exc:
            if not skip_bad:
                raise InputError(f"{manifest} line {line}: {exc}") from None
            failures.append((line, str(exc)))
    ids = [r.test_id for r in records]
    twice = sorted({i for i in ids if ids.count(i) > 1})
    if twice:
        raise InputError(
            f"{manifest}: expected one row per test, found test ids twice: "
            + ", ".join(twice)
        )
    return records, failures
