"""A log read whole: its clock, the riser force it gives and the openings in it.

Owns :class:`FlightLog` and :func:`scan_log` (the log read, its clock, the force from
a load cell or from acceleration axes, the rows inside ``--window``, and the
openings found, :func:`~parashock.ingest.events.find_events`), the error for a log
with no opening, and the offset of the force measured before line stretch
(``--tare``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from parashock.exceptions import DataWarning, InputError, OptionsError, TableError
from parashock.ingest.events import (
    FREE_FALL_LEVEL,
    Event,
    find_events,
    format_events,
    log_floor,
)
from parashock.ingest.force import (
    ACCELERATION_KINDS,
    acceleration_axes,
    combined_acceleration,
    find_force_column,
    measured_force,
    riser_force,
)
from parashock.ingest.logs import RawTable, read_log
from parashock.ingest.sheet import header_and_conditions
from parashock.ingest.timebase import LINE_STRETCH_LEVEL, Clock, read_clock
from parashock.units import STANDARD_GRAVITY, parse_number_and_unit, to_si

__all__ = [
    "FlightLog",
    "scan_log",
    "scan",
    "SCAN_OPTIONS",
    "no_opening_error",
    "tared",
    "TARE_FREE_FALL",
    "TARE_MIN_FALL",
    "TARE_SPAN",
]

TARE_FREE_FALL = 0.2
"""An accelerometer's zero-g offset comes from a free fall: the samples before line
stretch read below this (median)... [g]"""

TARE_MIN_FALL = 0.1
"""...for at least this long... [s]"""

TARE_SPAN = 0.3
"""...over the first this long of the fall (0.3 s from rest: 2.9 m/s, a drag of 0.1 %
of the weight for a load of 55 m/s terminal speed). [s]"""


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

    Parameters are those of :func:`~parashock.ingest.importer.import_test`;
    ``conditions`` (or ``fields``) must give the suspended weight, which the
    detection's levels are relative to.

    Returns
    -------
    FlightLog
    """
    _, conditions_obj = header_and_conditions(conditions, fields, need_id=False)
    settings = {k: v for k, v in locals().items() if k in SCAN_OPTIONS}
    return scan(force, conditions_obj, **settings)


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


def scan(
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
    """A log read whole and its openings found, for conditions already read.

    The work of :func:`scan_log`, whose options it takes.
    """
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
        axes, columns, sign = acceleration_axes(
            table, acceleration_column, acceleration_unit
        )
        kind = acceleration_kind
        reading = combined_acceleration(axes, sign, kind)
        if kind == "specific-force" and len(axes) == 1 and np.percentile(reading, 99) <= 0:
            raise OptionsError(
                f"--acceleration-column {acceleration_column}: expected the axis along "
                "the riser, positive when it pulls (a specific force), found it "
                f"negative in 99 % of {table.source}: flip its sign"
            )
        newton = riser_force(reading, kind, conditions)
        names = ", ".join(f"'{c.name}'" for c in columns)
        how = (
            (f"'{columns[0].name}'" if sign > 0 else f"minus '{columns[0].name}'")
            if len(columns) == 1
            else f"the magnitude of {names}"
        )
        used = {c.name: a for c, a in zip(columns, axes, strict=True)}
    else:
        kind = "force"
        column = find_force_column(table, force_column)
        values, unit = measured_force(table, column, force_unit, force_scale)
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


def tared(log: FlightLog, e: Event):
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
        np.abs(combined_acceleration([x[quiet] for x in log.axes], log.sign))
        / STANDARD_GRAVITY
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
    force = log.weight / STANDARD_GRAVITY * combined_acceleration(axes, log.sign)
    shown = ", ".join(f"{o / STANDARD_GRAVITY:+.4f} g" for o in offsets)
    span = f"{log.reading(float(t[a]))} to {log.reading(float(t[end - 1]))}"
    start = (
        "the log starts in the fall: the load's speed there is unknown and its drag "
        "counts as offset"
        if a == 0
        else "the first of the fall, where the load's own drag is least"
    )
    return force, None, f"zero-g offsets {shown} from the free fall {span} ({start})"
