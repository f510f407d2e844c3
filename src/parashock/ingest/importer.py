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
    EventChoiceError,
    FileFormatError,
    InputError,
    MissingFieldError,
    OptionsError,
    TableError,
    UnitError,
    ValueRangeError,
)
from parashock.ingest.events import (
    FREE_FALL_LEVEL,
    MAX_FILLING_TIMES,
    SETTLE_TOLERANCE,
    Event,
    find_events,
    format_events,
    log_floor,
)
from parashock.ingest.film import Film, film_filling_time, read_film
from parashock.ingest.logs import RawTable, read_log
from parashock.ingest.timebase import LINE_STRETCH_LEVEL, Clock, read_clock
from parashock.io.fields import QUANTITY_FIELDS, conditions_from_fields
from parashock.io.record_csv import TestRecord, make_record
from parashock.units import (
    STANDARD_GRAVITY,
    from_si,
    parse_number_and_unit,
    parse_unit,
    to_si,
)

__all__ = [
    "TIME_ZEROS",
    "ACCELERATION_KINDS",
    "EventChoiceError",
    "FlightLog",
    "scan_log",
    "import_events",
    "read_test_sheet",
    "import_test",
    "import_campaign",
    "ImportResult",
    "ACCELERATION_UNITS",
    "read_manifest",
    "MANIFEST_OPTIONS",
]

TIME_ZEROS = ("snatch", "line-stretch", "keep")

ACCELERATION_KINDS = ("specific-force", "kinematic")
"""What an acceleration log holds: what an accelerometer reads (1 g hanging still,
about 0 g in free fall), or a measured dv/dt along the flight path."""

ACCELERATION_LIMIT = 1e5
"""The largest acceleration a log may read: beyond, no accelerometer on a load. [g]"""

TARE_FREE_FALL = 0.2
"""An accelerometer's zero-g offset comes from a free fall: the samples before line
stretch read below this (median)... [g]"""

TARE_MIN_FALL = 0.1
"""...for at least this long... [s]"""

TARE_SPAN = 0.3
"""...over the first this long of the fall (0.3 s from rest: 2.9 m/s, a drag of 0.1 %
of the weight for a load of 55 m/s terminal speed). [s]"""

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
_FORCE_WORDS = ("force", "load", "tension", "riser", "kraft", "zug")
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
    from parashock.ingest.logs import fold_name

    found = [
        c for n, c in table.columns.items() if fold_name(n.split("/")[-1]) in _FORCE_NAMES
    ]
    if not found:  # a force word inside a longer name: 'Riser load', 'Zugkraft'
        found = [
            c
            for n, c in table.columns.items()
            if any(w in fold_name(n.split("/")[-1]) for w in _FORCE_WORDS)
            and "payload" not in fold_name(n)
        ]
    if len(found) != 1:
        which = (
            "found " + ", ".join(f"'{c.name}'" for c in found) + ": take one with "
            "--force-column"
            if found
            else f"found none among {table.names()}: give --force-column or "
            "--acceleration-column (for an accelerometer's ax, ay, az)"
        )
        raise InputError(
            f"expected one force column (a name holding force, load, riser, tension "
            f"or Kraft), {which}",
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
        with np.errstate(over="ignore", invalid="ignore"):
            scaled = values * number
        if not np.isfinite(scaled[np.isfinite(values)]).all():
            raise OptionsError(
                f"--force-scale {force_scale}: the readings of '{column.name}' times it "
                f"overflow in {table.source}"
            )
        return scaled, scale_unit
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
    try:
        unit = parse_unit(unit, "force", field=column.name, source=table.source)
    except InputError:
        where = column.unit_source if column.unit == unit else "--force-unit"
        raise UnitError(
            f"expected a force unit (lbf, N, kN...), found '{unit}' (from the {where})",
            source=table.source,
            field=column.name,
        ) from None
    return values, unit


def _axes(table: RawTable, spec: str, unit_option) -> tuple[list[np.ndarray], list, float]:
    """The acceleration column(s) named by ``spec``, each in m/s^2.

    ``spec``: one column (``ax``), one with its sign flipped (``-ax``), or several
    (``ax,ay,az``). Returns ``(axes, columns, sign)``.
    """
    names = [n.strip() for n in str(spec).split(",") if n.strip()]
    if not names:
        raise OptionsError(f"--acceleration-column: expected a column name, found '{spec}'")
    sign = 1.0
    if len(names) == 1 and names[0].startswith("-"):
        sign, names = -1.0, [names[0][1:]]
    columns = [table.column(n, "--acceleration-column") for n in names]
    axes = []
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
                f"expected an acceleration unit (g, m/s^2, ft/s^2), found '{unit}' "
                f"(from the {column.unit_source})",
                source=table.source,
                field=column.name,
            )
        with np.errstate(over="ignore", invalid="ignore"):
            values = table.numbers(column) * ACCELERATION_UNITS[key]
        wild = np.abs(values) > ACCELERATION_LIMIT * STANDARD_GRAVITY
        if wild.any():
            k = int(np.argmax(wild))
            raise ValueRangeError(
                f"expected an acceleration within +-{ACCELERATION_LIMIT:g} g, found "
                f"{table.numbers(column)[k]!r} {unit}",
                source=table.source,
                line=int(table.lines[k]),
                field=column.name,
            )
        axes.append(values)
    return axes, columns, sign


def _combined(axes, sign, kind: str = "specific-force") -> np.ndarray:
    """One signed axis, or the magnitude of several. [m/s^2]

    For a ``kinematic`` log the magnitude of several axes is a deceleration (the
    load slows down while the canopy opens): it comes back negative.
    """
    if len(axes) == 1:
        return sign * axes[0]
    magnitude = np.sqrt(np.sum(np.square(axes), axis=0))
    return -magnitude if kind == "kinematic" else magnitude


def _riser_force(reading, kind, conditions, time=None, zero=None) -> np.ndarray:
    """The riser force from an acceleration log, along the flight path. [N]

    - ``specific-force`` (what an accelerometer reads): ``F = m_l |f| - q S_load``;
      the riser force and the load's drag are what the sensor feels, gravity is not
      (1 g hanging still, about 0 g in free fall), so the force does not depend on
      the trajectory angle.
    - ``kinematic`` (a measured dv/dt, from tracking or differentiation):
      ``F = m_l (g cos(theta) - a) - q S_load`` (Eq. 2 solved for the force).

    ``reading`` is the combined acceleration (:func:`_combined`): for ``kinematic``
    the magnitude of several axes is taken as a deceleration. The load's drag needs
    its speed: v_s at the snatch (row ``zero``) plus the integral of dv/dt from there
    (trapezoids; dv/dt = g cos(theta) - |f| for a specific force); without ``zero``
    or a ``load_drag_area`` it is left out.
    """
    m = conditions.suspended_mass
    g_cos = STANDARD_GRAVITY * math.cos(conditions.trajectory_angle)
    if kind == "specific-force":
        force = m * reading
        dv_dt = g_cos - reading
    else:
        force = m * (g_cos - reading)
        dv_dt = reading
    if conditions.load_drag_area and zero is not None:
        steps = np.diff(time) * 0.5 * (dv_dt[1:] + dv_dt[:-1])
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
        Rows of the event's crop before t = 0, dropped.
    tare_offset : float or None
        Removed load-cell offset, in the record's force unit (for a specific-force
        log: None; the zero-g offset of each axis is in the record's ``tare`` header
        key).
    filling_time_source : str
        ``"sheet"``, ``"option"``, ``"film"`` or ``"none"``.
    notices : list of str
        What the user should know (a force-only record, the clock taken, say).
    event : Event or None
        The opening the record holds.
    log : FlightLog or None
        The whole log as scanned (for :func:`~parashock.plots.log_plots.plot_log`).
    """

    record: TestRecord
    time_zero: float
    pre_trigger_rows: int
    tare_offset: float | None
    filling_time_source: str
    notices: list[str] = field(default_factory=list)
    event: Event | None = None
    log: FlightLog | None = None


@dataclass
class FlightLog:
    """A log read whole: its clock, the riser force it gives and the openings in it.

    Attributes
    ----------
    table : RawTable
    clock : Clock
    time : numpy.ndarray
        Log-clock time of each row (inside ``--window``). [s]
    force : numpy.ndarray
        The riser force without the load's drag. [N]
    kind : str
        ``"force"`` (a load cell), ``"specific-force"`` or ``"kinematic"``.
    weight : float
        The suspended weight. [N]
    events : list of Event
    rows : slice
        The rows of the table inside the window.
    how : str or None
        Which acceleration columns, for the record's notes.
    notices : list of str
    """

    table: RawTable
    clock: Clock
    time: np.ndarray
    force: np.ndarray
    kind: str
    weight: float
    events: list[Event]
    rows: slice
    how: str | None = None
    notices: list[str] = field(default_factory=list)
    axes: list[np.ndarray] | None = None
    sign: float = 1.0
    unit: str = "N"
    values: np.ndarray | None = None  # a load cell's force in its own unit
    duration: float | None = None  # the crop's length when given [s]

    def table_text(self) -> str:
        """The events as a table (``--list-events``)."""
        return format_events(
            self.events,
            clock=self.clock.reading if self.clock.reading(0.0) is not None else None,
            factor_unit="g" if self.kind != "force" else "W",
        )

    def reading(self, t: float) -> str:
        """``"63.412 s"``, with the log's own clock reading when it has one."""
        text = self.clock.reading(t)
        return f"{t:.3f} s" + (f" ({text})" if text else "")


def _resolution(t: np.ndarray) -> int:
    """Decimals that keep a millionth of the smallest sample interval."""
    step = float(np.min(np.diff(t))) if t.size > 1 else 1.0
    return max(0, int(math.ceil(-math.log10(step))) + 6)


def scan_log(
    force,
    conditions=None,
    *,
    force_column: str | None = None,
    acceleration_column: str | None = None,
    acceleration_unit: str | None = None,
    acceleration_kind: str = "specific-force",
    force_unit: str | None = None,
    force_scale: str | None = None,
    time_column: str | None = None,
    counter_column: str | None = None,
    sample_rate=None,
    log_start: str | None = None,
    sheet: str | None = None,
    window=None,
    duration=None,
    line_stretch_level: float = LINE_STRETCH_LEVEL,
    fields: dict[str, str] | None = None,
) -> FlightLog:
    """Read a whole log and find the openings in it (:func:`find_events`).

    Parameters are those of :func:`import_test`; ``conditions`` (or ``fields``)
    must give the suspended weight, which the detection's levels are relative to.

    Returns
    -------
    FlightLog
    """
    _, conditions_obj = _header_and_conditions(conditions, fields, need_id=False)
    settings = {k: v for k, v in locals().items() if k in SCAN_OPTIONS}
    return _scan(force, conditions_obj, **settings)


SCAN_OPTIONS = (
    "force_column",
    "acceleration_column",
    "acceleration_unit",
    "acceleration_kind",
    "force_unit",
    "force_scale",
    "time_column",
    "counter_column",
    "sample_rate",
    "log_start",
    "sheet",
    "window",
    "duration",
    "line_stretch_level",
)
"""The options of :func:`scan_log`: how a log is read and its openings found."""


def _scan(
    path,
    conditions,
    *,
    force_column=None,
    acceleration_column=None,
    acceleration_unit=None,
    acceleration_kind="specific-force",
    force_unit=None,
    force_scale=None,
    time_column=None,
    counter_column=None,
    sample_rate=None,
    log_start=None,
    sheet=None,
    window=None,
    duration=None,
    line_stretch_level=LINE_STRETCH_LEVEL,
) -> FlightLog:
    try:
        line_stretch_level = float(line_stretch_level)
    except (TypeError, ValueError):
        raise OptionsError(
            f"--line-stretch-level: expected a fraction, found '{line_stretch_level}'"
        ) from None
    if not 0 < line_stretch_level < 1:
        raise OptionsError(
            "--line-stretch-level: expected a fraction between 0 and 1 (of the snatch "
            f"peak's rise), found {line_stretch_level!r}"
        )
    if acceleration_kind not in ACCELERATION_KINDS:
        raise OptionsError(
            f"--acceleration-kind: expected one of {', '.join(ACCELERATION_KINDS)}, "
            f"found '{acceleration_kind}'"
        )
    table = read_log(path, sheet=sheet)
    clock = read_clock(
        table,
        time_column=time_column,
        sample_rate=sample_rate,
        start=log_start,
        counter_column=counter_column,
    )
    time = clock.time
    notices = list(clock.notes)
    axes, sign, how, values, unit = None, 1.0, None, None, "N"
    if acceleration_column:
        axes, columns, sign = _axes(table, acceleration_column, acceleration_unit)
        kind = acceleration_kind
        reading = _combined(axes, sign, kind)
        if kind == "specific-force" and len(axes) == 1 and np.percentile(reading, 99) <= 0:
            raise OptionsError(
                f"--acceleration-column {acceleration_column}: expected the axis along "
                "the riser, positive when it pulls (a specific force), found it "
                f"negative in 99 % of {table.source}: flip its sign"
            )
        newton = _riser_force(reading, kind, conditions)
        names = ", ".join(f"'{c.name}'" for c in columns)
        how = (
            (f"'{columns[0].name}'" if sign > 0 else f"minus '{columns[0].name}'")
            if len(columns) == 1
            else f"the magnitude of {names}"
        )
        used = {c.name: a for c, a in zip(columns, axes, strict=True)}
    else:
        kind = "force"
        column = _force_column(table, force_column)
        values, unit = _measured_force(table, column, force_unit, force_scale)
        newton = to_si(values, unit, "force")
        used = {column.name: values}
    _warn_unknown_units(table, set(used) | set(clock.columns))
    rows = slice(0, time.size)
    if window is not None:
        rows = _window_rows(window, clock, table)
    for name, raw in used.items():  # every row inside the window has its reading
        bad = ~np.isfinite(raw[rows])
        if bad.any():
            k = rows.start + int(np.argmax(bad))
            raise TableError(
                "expected a number in every row, found "
                + ("an empty cell" if np.isnan(raw[k]) else f"{raw[k]!r}"),
                source=table.source,
                line=int(table.lines[k]),
                field=name,
            )
    if not np.isfinite(newton[rows]).all():
        k = rows.start + int(np.argmax(~np.isfinite(newton[rows])))
        raise TableError(
            "expected a force that is finite in SI, found one that overflows",
            source=table.source,
            line=int(table.lines[k]),
            field=next(iter(used)),
        )
    t = time[rows]
    weight = conditions.suspended_mass * STANDARD_GRAVITY
    duration_s = None
    if duration is not None:
        number, text = parse_number_and_unit(str(duration), "time", field="--duration")
        duration_s = float(to_si(number, text, "time"))
        step = float(np.median(np.diff(time))) if time.size > 1 else 0.0
        if not (math.isfinite(duration_s) and duration_s >= 2 * step):
            raise OptionsError(
                f"--duration: expected a time of two samples ({2 * step:.4g} s) or more, "
                f"found '{duration}'"
            )
    events = find_events(
        t,
        newton[rows],
        weight,
        filling_time=conditions.filling_time,
        duration=duration_s,
        line_stretch_level=line_stretch_level,
        source=table.source,
    )
    return FlightLog(
        table, clock, t, newton[rows], kind, weight, events, rows, how, notices,
        None if axes is None else [a[rows] for a in axes], sign, unit,
        None if values is None else values[rows], duration_s,
    )  # fmt: skip


def _warn_unknown_units(table: RawTable, used: set[str]) -> None:
    """A unit pint does not know, in a column the import does not use: a warning."""
    from parashock.ingest.logs import is_unit

    odd = [
        c
        for n, c in table.columns.items()
        if n not in used and c.unit is not None and not is_unit(c.unit)
    ]
    if odd:
        warnings.warn(
            f"{table.source}: units no unit library knows, in columns the import does "
            "not use (left as they are): "
            + ", ".join(f"'{c.name}' [{c.unit}] ({c.unit_source})" for c in odd),
            DataWarning,
            stacklevel=4,
        )


def _window_rows(window, clock: Clock, table: RawTable) -> slice:
    try:
        start, end = window
    except (TypeError, ValueError):
        raise OptionsError(
            f"--window: expected two times START END, found {window!r}"
        ) from None
    a = clock.seconds(start, "--window")
    b = clock.seconds(end, "--window")
    if not b > a:
        raise OptionsError(f"--window: expected START before END, found {start} {end}")
    i = int(np.searchsorted(clock.time, a, side="left"))
    j = int(np.searchsorted(clock.time, b, side="right"))
    if j - i < 2:
        raise OptionsError(
            f"--window {start} {end}: expected rows of the log inside it, found "
            f"{j - i} (the log runs from {clock.time[0]:.3f} s to {clock.time[-1]:.3f} s "
            "on its clock)"
        )
    return slice(int(i), j)


def no_opening_error(log: FlightLog) -> InputError:
    """The error for a log with no opening in it: what the log holds instead."""
    s = log.force / log.weight
    floor = log_floor(log.time, s)
    low = float(np.mean(s < floor + FREE_FALL_LEVEL))
    what = "|f|" if log.kind != "force" else "F / W"
    return TableError(
        f"expected an opening (a low stretch, free fall or a slack riser, then a load "
        f"the canopy carries), found none in {log.time[-1] - log.time[0]:.3f} s of log: "
        f"{what} runs from {np.min(s):.3g} to {np.max(s):.3g} "
        f"{'g' if log.kind != 'force' else 'W'} (largest at "
        f"{log.reading(float(log.time[np.argmax(s)]))}), {low:.0%} of the samples low "
        f"(below {floor + FREE_FALL_LEVEL:.3g}); with --window, is the opening inside it?",
        source=log.table.source,
        field="force",
    )


def import_test(
    force,
    film=None,
    conditions=None,
    *,
    force_column: str | None = None,
    acceleration_column: str | None = None,
    acceleration_unit: str | None = None,
    acceleration_kind: str = "specific-force",
    force_unit: str | None = None,
    force_scale: str | None = None,
    time_column: str | None = None,
    counter_column: str | None = None,
    sample_rate=None,
    log_start: str | None = None,
    sheet: str | None = None,
    frame_rate=None,
    frame_zero: float = 0.0,
    time_zero: str = "snatch",
    line_stretch_level: float = LINE_STRETCH_LEVEL,
    tare: bool = False,
    event: int | None = None,
    window=None,
    duration=None,
    fields: dict[str, str] | None = None,
    details: bool = False,
):
    """Import one test's raw files as a record v1.

    The log may hold a whole flight: the openings in it are found
    (:func:`~parashock.ingest.events.find_events`), and the record holds one, from
    its own snatch to where the load has settled.

    Parameters
    ----------
    force : str or pathlib.Path
        The force (or acceleration) log: delimited text, ``.xlsx`` or ``.tdms``.
    film : str or pathlib.Path, optional
        The film table (:func:`~parashock.ingest.film.read_film`).
    conditions : str, pathlib.Path or dict, optional
        The TOML test sheet, or its keys as a dict of header text.
    force_column, acceleration_column : str, optional
        The force column (found by name when not given: a name holding force,
        load, riser, tension or Kraft), or the acceleration column(s) to compute it
        from: ``ax``, ``-ax`` or ``ax,ay,az``.
    acceleration_unit, force_unit : str, optional
        Units when the log's header gives none.
    acceleration_kind : {"specific-force", "kinematic"}, optional
        What the acceleration columns are: what an accelerometer reads (default:
        1 g hanging still, about 0 g in free fall; ``F = m_l |f| - q S_load``, one
        axis with its sign, positive when the riser pulls, or the magnitude of
        several), or a measured dv/dt along the path (``F = m_l (g cos(theta) - a)
        - q S_load``; the magnitude of several axes a deceleration).
    force_scale : str, optional
        Force per reading of a column in counts or volts (``"0.0125 lbf"``).
    time_column, counter_column, sample_rate, log_start :
        The log's clock (see :func:`~parashock.ingest.timebase.read_clock`).
    sheet : str, optional
        Worksheet of an ``.xlsx`` log.
    frame_rate, frame_zero :
        The film's frame rate and the frame at the log's clock zero.
    time_zero : {"snatch", "line-stretch", "keep"}, optional
        What becomes t = 0: the event's snatch-force peak (default, the format's
        T = 0), its line stretch (the first sample of the rise at
        ``line_stretch_level`` of the snatch peak), or the log's own zero (the
        first sample, for a clock of Unix time).
    line_stretch_level : float, optional
        Fraction of the snatch peak's rise that marks line stretch.
    tare : bool, optional
        Remove the offset measured before line stretch: a load cell's zero offset
        (the mean force there), or an accelerometer's zero-g offset on each axis,
        which only a free fall before line stretch gives (refused otherwise: hanging
        still, an accelerometer reads 1 g, which is no offset).
    event : int, optional
        The opening to import, 1-based in log order (needed when the log holds
        several).
    window : tuple, optional
        ``(start, end)``: look for openings only between these log-clock times
        (seconds, or the log's own clock text).
    duration : str, optional
        Crop the record this long after the snatch (``"3 s"``) instead of where the
        load settles.
    fields : dict, optional
        Header keys given as options; a key also in the sheet must agree with it.
    details : bool, optional
        Return an :class:`ImportResult` rather than the record alone.

    Returns
    -------
    TestRecord or ImportResult
    """
    header, conditions_obj = _header_and_conditions(conditions, fields)
    settings = {k: v for k, v in locals().items() if k in SCAN_OPTIONS}
    log = _scan(force, conditions_obj, **settings)
    chosen = _choose(log, event)
    result = _event_record(
        log, chosen, header, conditions_obj, film, frame_rate, frame_zero, time_zero,
        tare, str(force), suffix=None,
    )  # fmt: skip
    if not details:
        for notice in result.notices:
            warnings.warn(notice, DataWarning, stacklevel=2)
        return result.record
    return result


def import_events(force, conditions=None, *, fields=None, **options) -> list[ImportResult]:
    """Every opening of a whole-flight log, one record each.

    Each record's ``test_id`` is the sheet's with ``-1``, ``-2``, ... in log order.
    Options are those of :func:`import_test` (no film: a film table belongs to one
    event).

    Returns
    -------
    list of ImportResult
    """
    unknown = set(options) - set(SCAN_OPTIONS) - {"time_zero", "tare"}
    if unknown:
        raise OptionsError(
            "import_events: unexpected options "
            + ", ".join(sorted(unknown))
            + " (a film table belongs to one event: import it with event=N)"
        )
    header, conditions_obj = _header_and_conditions(conditions, fields)
    settings = {k: v for k, v in options.items() if k in SCAN_OPTIONS and v is not None}
    log = _scan(force, conditions_obj, **settings)
    if not log.events:
        raise no_opening_error(log)
    return [
        _event_record(
            log,
            e,
            header,
            conditions_obj,
            None,
            None,
            0.0,
            options.get("time_zero") or "snatch",
            bool(options.get("tare")),
            str(force),
            suffix=f"-{e.number}",
        )  # fmt: skip
        for e in log.events
    ]


def _choose(log: FlightLog, event) -> Event:
    if not log.events:
        raise no_opening_error(log)
    if event is None:
        if len(log.events) == 1:
            return log.events[0]
        when = ", ".join(f"{e.time_zero:.3f} s" for e in log.events)
        raise EventChoiceError(
            f"expected one opening, found {len(log.events)} (snatch at {when} on the "
            "log's clock): choose one with --event N, or --event all --out DIR",
            log.table_text(),
            source=log.table.source,
            field="--event",
        )
    if isinstance(event, str) and event.strip().lower() == "all":
        raise OptionsError(
            "--event all: one record per opening comes from import_events (the "
            "command line's --event all --out DIR), not import_test"
        )
    text = str(event).strip()
    if isinstance(event, bool) or not text.isdigit() or len(text) > 6:
        raise OptionsError(f"--event: expected a number or 'all', found '{event}'")
    number = int(text)
    if not 1 <= number <= len(log.events):
        raise OptionsError(
            f"--event: expected 1 to {len(log.events)} (the openings in "
            f"{log.table.source}), found {event}"
        )
    return log.events[number - 1]


def _event_record(
    log: FlightLog, e: Event, header, conditions, film, frame_rate, frame_zero,
    time_zero, tare, source, suffix,
) -> ImportResult:  # fmt: skip
    if time_zero not in TIME_ZEROS:
        raise OptionsError(
            f"--time-zero: expected one of {', '.join(TIME_ZEROS)}, found '{time_zero}'"
        )
    time = log.time
    notices = list(log.notices)
    offset, tare_note = None, None
    newton = log.force
    if tare:
        newton, offset, tare_note = _tared(log, e)
    if log.kind != "force" and conditions.load_drag_area:
        reading = newton / conditions.suspended_mass
        if log.kind == "kinematic":
            reading = STANDARD_GRAVITY * math.cos(conditions.trajectory_angle) - reading
        newton = _riser_force(reading, log.kind, conditions, time, e.snatch)
    unit = log.unit if log.kind == "force" else _record_force_unit(header)
    if log.kind == "force" and log.values is not None:
        values = log.values - (offset if offset is not None else 0.0)
    else:
        values = from_si(newton, unit, "force")
        if offset is not None and log.kind == "kinematic":
            offset = float(from_si(offset, unit, "force"))
    if time_zero == "keep":
        zero = max(e.start, int(np.searchsorted(time, 0.0)))
        t0 = 0.0
    else:
        zero = e.snatch if time_zero == "snatch" else e.stretch
        t0 = float(time[zero])
    t_record = time[zero : e.end] - t0
    f_record = values[zero : e.end]
    header = dict(header)
    if suffix:
        header["test_id"] = f"{header['test_id']}{suffix}"
    columns, header, tf_source = _with_film(
        header, film, frame_rate, frame_zero, t0, time, t_record, f_record, unit
    )
    header = _import_keys(header, log, e, film, time_zero, t0, zero, offset, unit)
    if tare_note:
        header["tare"] = tare_note
    record = make_record(header, columns, source=source)
    if tf_source == "none":
        notices.append(
            f"{record.test_id}: no film and no filling_time: written force-only; it "
            "cannot be extracted without a filling time"
        )
    if not e.settled and log.duration is None and e.end < time.size:
        notices.append(
            f"{record.test_id}: the load had not settled within "
            f"{SETTLE_TOLERANCE:.0%} of its weight when the crop ended, "
            f"{e.duration:.3f} s after the snatch (at the next long low stretch, or "
            f"{MAX_FILLING_TIMES:g} filling times); --duration sets the length"
        )
    return ImportResult(record, t0, zero - e.start, offset, tf_source, notices, e, log)


def _tared(log: FlightLog, e: Event):
    """The force with the offset measured before line stretch removed.

    A load cell's: the mean force from the crop's start to line stretch. An
    accelerometer's zero-g offset of each axis: the mean over the first
    :data:`TARE_SPAN` of the free fall, where the load is slowest and its own drag
    least (0.1 % of g at 0.3 s from rest); refused without a free fall.
    """
    t = log.time
    if log.kind in ("force", "kinematic"):
        if e.stretch <= e.start:
            raise TableError(
                "--tare needs pre-trigger samples (before line stretch), found none",
                source=log.table.source,
                field="force",
            )
        quiet = slice(e.start, e.stretch)
        offset = float(np.mean(log.force[quiet]))
        shown = offset if log.values is None else float(np.mean(log.values[quiet]))
        return log.force - offset, shown, None
    a, b = e.fall
    end = min(b, e.stretch, a + int(np.searchsorted(t[a:b], t[a] + TARE_SPAN)))
    quiet = slice(a, end)
    reading = (
        np.abs(_combined([x[quiet] for x in log.axes], log.sign)) / STANDARD_GRAVITY
        if end > a
        else np.array([np.inf])
    )
    level = float(np.median(reading))
    length = float(t[end - 1] - t[a]) if end > a else 0.0
    if level > TARE_FREE_FALL or length < TARE_MIN_FALL:
        where = f"{log.reading(float(t[a]))} to {log.reading(float(t[end - 1]))}"
        raise TableError(
            "--tare on a specific-force log: an accelerometer's zero is what it reads "
            f"at 0 g, which only a free fall gives; found {level:.3g} g (median) over "
            f"{length:.3g} s before the opening ({where}), where a free fall reads "
            f"below {TARE_FREE_FALL:g} g for {TARE_MIN_FALL:g} s or more (hanging still "
            "an accelerometer reads 1 g, which is no offset): leave --tare off",
            source=log.table.source,
            field="--tare",
        )
    offsets = [float(np.mean(x[quiet])) for x in log.axes]
    axes = [x - o for x, o in zip(log.axes, offsets, strict=True)]
    force = log.weight / STANDARD_GRAVITY * _combined(axes, log.sign)
    shown = ", ".join(f"{o / STANDARD_GRAVITY:+.4f} g" for o in offsets)
    span = f"{log.reading(float(t[a]))} to {log.reading(float(t[end - 1]))}"
    start = (
        "the log starts in the fall: the load's speed there is unknown and its drag "
        "counts as offset"
        if a == 0
        else "the first of the fall, where the load's own drag is least"
    )
    return force, None, f"zero-g offsets {shown} from the free fall {span} ({start})"


def _header_and_conditions(conditions, fields, need_id: bool = True):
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
        if need_id:
            raise MissingFieldError(
                "expected the key 'test_id' (in the test sheet or --test-id), found none",
                source=name,
                field="test_id",
            )
        header = {"test_id": "log", **header}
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
    before = film.time < t0 - 1e-12
    after = film.time > t0 + t_record[-1] + 1e-12  # past the event's crop
    keep = ~before & ~after
    if before.any():
        header["pre_trigger_frames"] = str(int(np.sum(before)))
    if after.any():
        header["frames_after_crop"] = str(int(np.sum(after)))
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


def _import_keys(header, log: FlightLog, e: Event, film, time_zero, t0, zero, offset, unit):
    header = dict(header)
    sources = f"log {Path(log.table.source).name}"
    if film is not None:
        sources += f"; film {Path(film).name}"
    header["imported_from"] = sources
    header["time_zero"] = {
        "snatch": f"snatch-force peak, at {log.reading(t0)} on the log's clock",
        "line-stretch": f"line stretch, at {log.reading(t0)} on the log's clock",
        "keep": "the log's own zero"
        + (f" ({log.clock.reading(0.0)})" if log.clock.epoch is not None else ""),
    }[time_zero]
    header["pre_trigger_rows"] = str(zero - e.start)
    clock = log.clock
    header["clock"] = clock.name + (
        f" (Unix time from {clock.reading(0.0)})" if clock.epoch is not None else ""
    )
    if len(log.events) > 1 or e.free_fall > 0:
        header["event"] = (
            f"{e.number} of {len(log.events)} in the log, cropped from "
            f"{log.reading(float(log.time[e.start]))} to "
            f"{log.reading(float(log.time[e.end - 1]))}"
            + (" (settled)" if e.settled else "")
        )
    if offset is not None:
        header["tare_offset"] = f"{offset!r} {unit}"
    if log.how is not None:
        drag = " - q S_load" if header.get("load_drag_area") else ""
        if log.kind == "specific-force":
            note = f"force from the load's specific force ({log.how}): F = m_l |f|{drag}"
        else:
            note = (
                f"force from the load's acceleration ({log.how}, a measured dv/dt): "
                f"F = m_l (g cos(theta) - a){drag}"
            )
        header["notes"] = f"{header['notes']}; {note}" if header.get("notes") else note
    return header


# ------------------------------------------------------------------------ campaign

#: Columns a manifest row may give, beside its files: the options of import_test.
MANIFEST_OPTIONS = (
    "force_column",
    "acceleration_column",
    "acceleration_unit",
    "acceleration_kind",
    "counter_column",
    "event",
    "duration",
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
    lines = read_text(path).splitlines()
    try:
        rows = list(csv.DictReader(lines))
    except csv.Error as exc:
        raise FileFormatError(
            f"expected a CSV table, found: {exc}", source=str(path)
        ) from None
    header = list(rows[0]) if rows else []
    if not rows or None in header or ("log" not in header and "force" not in header):
        raise FileFormatError(
            "expected a CSV with a 'log' column (and 'film', 'conditions'), found "
            + (", ".join(f"'{c}'" for c in header if c is not None) if rows else "no rows"),
            source=str(path),
        )
    known = {"log", "force", "film", "conditions", "test_id", *MANIFEST_OPTIONS}
    unknown = [c for c in header if c and c not in known]
    if unknown:
        raise FileFormatError(
            f"expected columns among {', '.join(sorted(known))}, found "
            + ", ".join(unknown),
            source=str(path),
            line=1,
        )
    out = []
    for number, row in enumerate(rows, start=2):
        if None in row:
            raise FileFormatError(
                f"expected at most {len(header)} cells (the header's), found "
                f"{len(header) + len(row[None])}",
                source=str(path),
                line=number,
            )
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
            try:
                cells["frame_zero"] = float(cells["frame_zero"])
            except ValueError:
                raise FileFormatError(
                    f"expected a frame number, found '{cells['frame_zero']}'",
                    source=str(path),
                    line=number,
                    field="frame_zero",
                ) from None
            if not math.isfinite(cells["frame_zero"]):
                raise FileFormatError(
                    f"expected a finite frame number, found '{cells['frame_zero']}'",
                    source=str(path),
                    line=number,
                    field="frame_zero",
                )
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
            text = str(exc)
            if isinstance(exc, EventChoiceError):
                text = text.replace(
                    "with --event N, or --event all --out DIR",
                    "in the row's 'event' column (a number)",
                )
            if not skip_bad:
                raise InputError(f"{manifest} line {line}: {text}") from None
            failures.append((line, text))
    ids = [r.test_id for r in records]
    twice = sorted({i for i in ids if ids.count(i) > 1})
    if twice:
        raise InputError(
            f"{manifest}: expected one row per test, found test ids twice: "
            + ", ".join(twice)
        )
    return records, failures
