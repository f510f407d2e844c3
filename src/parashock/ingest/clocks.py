"""The clock of a raw log: the time of every row, and which of its columns gave it.

Owns :class:`Clock` and :func:`read_clock`: a numeric column with its unit, a clock
string or a date-time, whole seconds plus a sample index within the second, a TDMS
waveform's own time track, or nothing (then the sample rate makes it); of several
candidate columns, the first that is strictly increasing; a clock of Unix time made
relative to its first sample. The reading of the cells' text is
:mod:`~parashock.ingest.clocktext`'s.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from parashock.exceptions import (
    DataWarning,
    InputError,
    MissingFieldError,
    OptionsError,
    TableError,
    UnitError,
)
from parashock.ingest.clocktext import clock_seconds, increasing, parse_rate, text_times
from parashock.ingest.rawtables import RawTable, fold_name
from parashock.units import NUMBER_PATTERN, parse_unit, to_si

_SECONDS = re.compile(rf"^({NUMBER_PATTERN})\s*(s)?$")

__all__ = [
    "TIME_NAMES",
    "EPOCH_THRESHOLD",
    "EPOCH_LIMIT",
    "Clock",
    "read_clock",
    "log_time",
]

TIME_NAMES = (
    "time",
    "t",
    "elapsed",
    "elapsedtime",
    "reltime",
    "relativetime",
    "timestamp",
    "datetime",
    "date/time",
    "clock",
)
"""Column names (folded: lower case, no spaces or underscores) taken as the clock."""

_SECOND_NAMES = ("second", "seconds", "sec", "wholeseconds")
_INDEX_NAMES = (
    "sample",
    "sampleindex",
    "index",
    "sampleinsecond",
    "subsample",
    "fraction",
    "counter",
    "subsecond",
    "tick",
    "ticks",
)

EPOCH_THRESHOLD = 1e8
"""A numeric clock whose first reading exceeds this many seconds (3.2 years) counts
seconds since an epoch (Unix time): it is made relative to its first sample. [s]"""


def _find(table: RawTable, names) -> str | None:
    for name in table.columns:
        if fold_name(name) in names:
            return name
    return None


@dataclass
class Clock:
    """The time of every row of a log, and which of its clocks gave it.

    Attributes
    ----------
    time : numpy.ndarray
        Strictly increasing times on the log's clock. [s]
    name : str
        What gave them, for messages (``"'ChipTime'"``, ``"'Time' + 'Fraction'"``).
    epoch : float or None
        Unix time of ``time == 0`` when the clock counts seconds since the epoch
        (then ``time`` starts at 0 at the first sample). [s]
    day : pandas.Timestamp or None
        The midnight that date-time text counts from (text clocks).
    origin : float
        Seconds since midnight (or ``day``) of ``time == 0``, for text clocks. [s]
    notes : list of str
        What the user should know (another clock passed over, say).
    columns : tuple of str
        The columns that gave the clock.
    """

    time: np.ndarray
    name: str
    epoch: float | None = None
    day: object = None
    origin: float | None = None
    notes: list[str] = field(default_factory=list)
    columns: tuple[str, ...] = ()

    def reading(self, t: float) -> str | None:
        """The log's own clock at log time ``t``, as text to the ms (or None)."""
        if self.epoch is not None:
            stamp = pd.Timestamp(self.epoch, unit="s", tz="UTC") + pd.Timedelta(seconds=t)
            return stamp.round("ms").strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"
        if self.origin is None:
            return None
        seconds = self.origin + t
        if self.day is not None:
            stamp = self.day + pd.Timedelta(seconds=seconds)
            return stamp.round("ms").strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
        stamp = pd.Timestamp(0) + pd.Timedelta(seconds=seconds % 86400.0)
        return stamp.round("ms").strftime("%H:%M:%S.%f")[:-3]

    def seconds(self, text, option: str) -> float:
        """Log time of a time given as seconds or as the log's own clock. [s]

        ``"63.5"`` and ``"63.5 s"`` are seconds on the log's clock (as the events
        table prints them); ``"12:46:30.5"``, a date-time or a Unix time are the
        log's own clock readings.
        """
        value = str(text).strip()
        match = _SECONDS.match(value)
        if match:
            number = float(match.group(1))
            if self.epoch is not None and number > EPOCH_THRESHOLD:
                return number - self.epoch
            return number
        try:
            if self.epoch is not None:
                if not re.match(r"^\d{4}-\d{2}-\d{2}", value):  # a clock: the log's day
                    day = pd.Timestamp(self.epoch, unit="s").strftime("%Y-%m-%d")
                    value = f"{day} {value}"
                stamp = pd.Timestamp(value)
                stamp = stamp.tz_localize("UTC") if stamp.tzinfo is None else stamp
                return stamp.timestamp() - self.epoch
            if self.origin is not None:
                given = pd.Series([value], dtype="string")
                reading = float(clock_seconds(given, self.day)[0][0])
                if np.isfinite(reading):
                    return reading - self.origin
        except (ValueError, TypeError):
            pass
        raise OptionsError(
            f"{option}: expected seconds on the log's clock ('63.5') or its clock "
            f"reading ('12:46:30.500'), found '{text}'"
        )


def log_time(
    table: RawTable,
    *,
    time_column: str | None = None,
    sample_rate=None,
    start: str | None = None,
    counter_column: str | None = None,
) -> np.ndarray:
    """The time of every row of a log on its own clock (:func:`read_clock`). [s]"""
    return read_clock(
        table,
        time_column=time_column,
        sample_rate=sample_rate,
        start=start,
        counter_column=counter_column,
    ).time


def _clock_candidates(table: RawTable) -> list[str]:
    """Columns that may be the clock, in order of preference.

    By name, in the order of :data:`TIME_NAMES`, then any other whose name holds
    'time' or 'clock'.
    """
    named = [n for key in TIME_NAMES for n in table.columns if fold_name(n) == key]
    others = [
        n
        for n in table.columns
        if n not in named and ("time" in fold_name(n) or "clock" in fold_name(n))
    ]
    return list(dict.fromkeys(named + others))


def read_clock(
    table: RawTable,
    *,
    time_column: str | None = None,
    sample_rate=None,
    start: str | None = None,
    counter_column: str | None = None,
) -> Clock:
    """The log's clock: the time of every row, and which column gave it.

    Parameters
    ----------
    table : RawTable
        The log.
    time_column : str, optional
        The clock's column (default: found by name, :data:`TIME_NAMES` first, then
        any name with 'time' or 'clock' in it; of several, the first that is
        strictly increasing: a chip's clock over a PC's receive clock that repeats
        its stamps over a batch).
    sample_rate : str or float, optional
        Samples per second: makes the clock when there is no time column, or gives
        the rate of a sample counter within whole seconds.
    start : str, optional
        Clock or date-time that text times are measured from (default: the first
        sample).
    counter_column : str, optional
        A sample counter within the whole seconds of the time column
        (default: found by name, ``Fraction``, ``Sample``, ``Counter``..., when the
        time column holds whole seconds that repeat).

    Returns
    -------
    Clock
        An epoch clock (Unix seconds) is made relative to its first sample.
    """
    rate = None if sample_rate is None else parse_rate(sample_rate, "--sample-rate")
    if time_column is None and counter_column is None and table.time is not None:
        time = increasing(np.asarray(table.time, dtype=float), table, "time track")
        return Clock(time, "the channels' time track")
    if counter_column is not None:
        counter = table.column(counter_column, "--counter-column").name
        whole = time_column or _find(table, _SECOND_NAMES) or _find(table, TIME_NAMES)
        if whole is None:
            raise MissingFieldError(
                "expected a column of whole seconds for --counter-column (or "
                f"--time-column), found columns {table.names()}",
                source=table.source,
                field="time",
            )
        return _epoch(
            _seconds_and_index(
                table, table.column(whole, "--time-column").name, counter, rate
            ),
            table,
        )
    if time_column is not None:
        column = table.column(time_column, "--time-column")
        clock = _one_clock(table, column, start)
        if clock is None:
            others = [
                n
                for n in _clock_candidates(table)
                if n != column.name and _timelike(table, table.columns[n])
            ]
            return _repeating(table, column, start, rate, others, asked=True)
        return _rate_ignored(clock, rate, table)
    seconds, index = _find(table, _SECOND_NAMES), _find(table, _INDEX_NAMES)
    if seconds is not None and index is not None:
        return _epoch(_seconds_and_index(table, seconds, index, rate), table)
    named = _clock_candidates(table)
    names = [n for n in named if _timelike(table, table.columns[n])]
    if named and not names and rate is None:
        column = table.columns[named[0]]
        raise UnitError(
            f"expected the clock's unit to be one of time (s, ms...), found "
            f"'{column.unit}' (from the {column.unit_source}); give --time-column, "
            "or --sample-rate for a log without a clock",
            source=table.source,
            field=column.name,
        )
    if not names:
        if rate is None:
            raise MissingFieldError(
                "expected a time column (a name such as time, t, elapsed, timestamp or "
                f"clock) or --sample-rate, found columns {table.names()}",
                source=table.source,
                field="time",
            )
        return Clock(
            increasing(np.arange(len(table)) / rate, table, "--sample-rate"),
            f"the sample rate {rate:g} Hz",
        )
    passed = []
    for name in names:
        clock = _one_clock(table, table.columns[name], start)
        if clock is not None:
            if passed:
                clock.notes.append(
                    f"{table.source}: took the clock '{name}' (strictly increasing); "
                    + ", ".join(f"'{n}'" for n in passed)
                    + " repeats or goes back (--time-column chooses)"
                )
            return _rate_ignored(clock, rate, table)
        passed.append(name)
    return _repeating(table, table.columns[names[0]], start, rate, names[1:])


def _timelike(table: RawTable, column) -> bool:
    """Whether a column found by its name may be the clock (``T(°)`` may not).

    Text, no unit, or a unit of time.
    """
    if not column.numeric or column.unit is None:
        return True
    try:
        parse_unit(column.unit, "time", field=column.name, source=table.source)
    except InputError:
        return False
    return True


def _one_clock(table: RawTable, column, start) -> Clock | None:
    """One column as the clock, or None when it is not strictly increasing."""
    if column.numeric:
        unit = column.unit
        notes = []
        if unit is None:
            notes.append(
                f"{table.source}, column '{column.name}': no unit given, read as seconds"
            )
            unit = "s"
        try:
            unit = parse_unit(unit, "time", field=column.name, source=table.source)
        except InputError as exc:
            raise UnitError(
                f"{exc.message} (the clock's unit, from the {column.unit_source})",
                source=table.source,
                field=column.name,
            ) from None
        seconds = to_si(column.values, unit, "time")
        if np.isnan(seconds).any():
            k = int(np.argmax(np.isnan(seconds)))
            raise TableError(
                "expected a time in every row, found an empty cell",
                source=table.source,
                line=int(table.lines[k]),
                field=column.name,
            )
        if not np.all(np.diff(seconds) > 0):
            return None
        for note in notes:
            warnings.warn(note, DataWarning, stacklevel=3)
        return _epoch(Clock(seconds, f"'{column.name}'", columns=(column.name,)), table)
    seconds, day, origin = text_times(column, table, start)
    if not np.all(np.diff(seconds) > 0):
        return None
    return Clock(
        seconds, f"'{column.name}'", day=day, origin=origin, columns=(column.name,)
    )


EPOCH_LIMIT = 9.2e9
"""The latest Unix time a clock may read (the year 2261, where 64-bit nanosecond
time stamps end): a later one is no clock of a test. [s]"""


def _epoch(clock: Clock, table: RawTable) -> Clock:
    """An epoch clock made relative to its first sample; any clock's span checked."""
    first = float(clock.time[0]) if clock.time.size else 0.0
    if first > EPOCH_LIMIT:
        raise TableError(
            f"expected a clock of seconds (or Unix time up to {EPOCH_LIMIT:g} s), found "
            f"{first:.4g} s (is the clock's unit right?)",
            source=table.source,
            line=int(table.lines[0]) if len(table.lines) else None,
            field=clock.name,
        )
    if first > EPOCH_THRESHOLD:
        clock.epoch = first
        clock.time = clock.time - first
    increasing(clock.time, table, clock.name)  # finite, within LOG_SPAN_LIMIT
    return clock


def _rate_ignored(clock: Clock, rate, table: RawTable) -> Clock:
    if rate is not None:
        clock.notes.append(
            f"{table.source}: --sample-rate {rate:g} Hz left unused: the log has a clock "
            f"({clock.name}); it sets the rate of a sample counter or of a log without "
            "a clock"
        )
    return clock


def _repeating(table, column, start, rate, others, asked: bool = False) -> Clock:
    """No clock is strictly increasing: whole seconds with a counter, or the error."""
    index = _find(table, _INDEX_NAMES)
    if column.numeric and index is not None and index != column.name:
        return _epoch(_seconds_and_index(table, column.name, index, rate), table)
    if column.numeric:
        values = to_si(column.values, column.unit or "s", "time")
    else:
        values = text_times(column, table, start)[0]
    if asked:
        hint = (
            "; the log's other clocks: " + ", ".join(f"'{n}'" for n in others)
            if others
            else "; the log has no other clock"
        )
    else:
        hint = (
            "; the other clocks (" + ", ".join(f"'{n}'" for n in others) + ") neither"
            if others
            else ""
        )
    # only called for a clock that _one_clock found not strictly increasing
    k = int(np.argmax(~(np.diff(values) > 0))) + 1
    if column.numeric:
        found = f"{values[k]:.9g} s after {values[k - 1]:.9g} s"
    else:
        found = f"'{column.values[k]}' after '{column.values[k - 1]}'"
    raise TableError(
        f"expected strictly increasing time on the clock '{column.name}', found "
        f"{found}{hint}: choose the clock with --time-column, or give "
        "--counter-column for a sample counter within whole seconds",
        source=table.source,
        line=int(table.lines[k]),
        field=column.name,
    )


def _seconds_and_index(table, seconds_name, index_name, rate) -> Clock:
    """Whole seconds plus a sample counter within the second, as one clock.

    The sum is made from the first whole second on, so that a clock of Unix time
    (1.6e9 s, where a float's spacing is 2.4e-7 s) keeps its sample times exact.
    """
    whole_column, index_column = table.columns[seconds_name], table.columns[index_name]
    if not whole_column.numeric:
        raise TableError(
            f"expected whole seconds (numbers) beside the sample counter '{index_name}', "
            f"found text such as '{whole_column.values[0]}'",
            source=table.source,
            field=seconds_name,
        )
    if whole_column.unit is not None:
        try:
            unit = parse_unit(
                whole_column.unit, "time", field=seconds_name, source=table.source
            )
        except InputError as exc:
            raise UnitError(
                f"{exc.message} (the whole seconds beside the counter '{index_name}', "
                f"from the {whole_column.unit_source})",
                source=table.source,
                field=seconds_name,
            ) from None
        if float(to_si(1.0, unit, "time")) != 1.0:
            raise UnitError(
                f"expected whole seconds (s) beside the counter '{index_name}', found "
                f"'{whole_column.unit}'",
                source=table.source,
                field=seconds_name,
            )
    whole = table.numbers(whole_column)
    index = table.numbers(index_column)
    finite = np.isfinite(index) & np.isfinite(whole)
    if not finite.all():
        k = int(np.argmax(~finite))
        raise TableError(
            "expected whole seconds and a sample counter in every row, found an empty cell",
            source=table.source,
            line=int(table.lines[k]),
            field=seconds_name if not np.isfinite(whole[k]) else index_name,
        )
    if np.any(index != np.round(index)) or np.any(whole != np.round(whole)):
        column = index_name if np.any(index != np.round(index)) else seconds_name
        values = index if column == index_name else whole
        k = int(np.argmax(values != np.round(values)))
        raise TableError(
            f"expected whole numbers (whole seconds and a sample counter), found "
            f"{values[k]!r}",
            source=table.source,
            line=int(table.lines[k]),
            field=column,
        )
    first = float(np.min(index))
    if rate is None:
        rate = float(np.max(index)) - first + 1  # samples in a whole second
    origin = float(whole[0])
    t = (whole - origin) + (index - first) / rate
    name = f"'{seconds_name}' + '{index_name}'"
    clock = Clock(
        increasing(t, table, name),
        f"{name} at {rate:g} samples/s",
        columns=(seconds_name, index_name),
    )
    if origin > EPOCH_THRESHOLD:
        clock.epoch = origin + float(t[0])
        clock.time = t - t[0]
    else:
        clock.time = t + origin  # the log's own seconds, as written
    return clock
