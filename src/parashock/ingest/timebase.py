"""Time bases of raw logs, rates, and the time zero of a record (the snatch).

A log's clock may be a numeric column with its unit, a clock string
(``12:46:12.269``) or a date-time (``2020-11-11 13:25:02.320``), whole seconds
plus a sample index within the second, a TDMS waveform's own time track, or
nothing (then the sample rate makes it). :func:`log_time` reads any of them to
seconds on the log's clock.

The record's time zero is the snatch-force peak (the format's definition of
T = 0): :func:`find_snatch` finds the first prominent local maximum of the force,
:func:`find_line_stretch` the threshold crossing on the rise before it.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pandas as pd
from scipy.signal import find_peaks

from parashock.exceptions import DataWarning, MissingFieldError, OptionsError, TableError
from parashock.ingest.logs import RawTable, _fold
from parashock.units import to_si

__all__ = [
    "TIME_NAMES",
    "log_time",
    "parse_rate",
    "find_snatch",
    "find_line_stretch",
    "SNATCH_MIN_RISE",
    "SNATCH_PROMINENCE",
    "LINE_STRETCH_LEVEL",
    "PRE_TRIGGER_FRACTION",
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
_INDEX_NAMES = ("sample", "sampleindex", "index", "sampleinsecond", "subsample")

SNATCH_MIN_RISE = 0.01
"""A snatch peak rises at least this fraction of the log's largest rise above the
pre-trigger level (the smallest snatch of the shipped records is 1.9 % of F_max). [-]"""

SNATCH_PROMINENCE = 0.1
"""...and stands out from the samples around it by at least this fraction of its own
rise (its prominence), so that a wiggle on the opening-force rise is not taken. [-]"""

SNATCH_NOISE_FACTOR = 6.0
"""...and rises above the pre-trigger level by at least this many standard
deviations of the pre-trigger noise (robust: 1.4826 MAD). [-]"""

PRE_TRIGGER_FRACTION = 0.05
"""The first 5 % of the samples (at least 5) give the pre-trigger level and noise. [-]"""

LINE_STRETCH_LEVEL = 0.10
"""Line stretch: the first sample of the rise to the snatch peak at or above this
fraction of the peak's rise above the pre-trigger level. [-]"""

_FREQUENCY_UNITS = {
    "hz": 1.0,
    "khz": 1e3,
    "mhz": 1e6,
    "1/s": 1.0,
    "/s": 1.0,
    "fps": 1.0,
    "frames/s": 1.0,
    "frame/s": 1.0,
    "s^-1": 1.0,
    "sps": 1.0,
    "samples/s": 1.0,
}


def parse_rate(text, option: str) -> float:
    """A sample or frame rate: ``"1000 Hz"``, ``"64 fps"``, ``"10 kHz"``, a number. [Hz]"""
    if isinstance(text, int | float):
        value, unit = float(text), "hz"
    else:
        match = re.match(r"^\s*([-+]?\d*\.?\d+(?:[eE][-+]?\d+)?)\s*(.*?)\s*$", str(text))
        if match is None:
            raise OptionsError(
                f"{option}: expected a rate such as '1000 Hz', found '{text}'"
            )
        value, unit = float(match.group(1)), (match.group(2) or "hz").lower()
    if unit not in _FREQUENCY_UNITS:
        raise OptionsError(
            f"{option}: expected a rate in Hz, kHz or fps, found the unit '{unit}'"
        )
    rate = value * _FREQUENCY_UNITS[unit]
    if not rate > 0:
        raise OptionsError(f"{option}: expected a positive rate, found '{text}'")
    return rate


def _find(table: RawTable, names) -> str | None:
    for name in table.columns:
        if _fold(name) in names:
            return name
    return None


def log_time(
    table: RawTable,
    *,
    time_column: str | None = None,
    sample_rate=None,
    start: str | None = None,
) -> np.ndarray:
    """The time of every row of a log on its own clock. [s]

    Parameters
    ----------
    table : RawTable
        The log.
    time_column : str, optional
        The clock's column (default: found by name, :data:`TIME_NAMES`).
    sample_rate : str or float, optional
        Samples per second: makes the clock when there is no time column, or gives
        the rate of a sample index within whole seconds.
    start : str, optional
        Clock or date-time that text times are measured from (default: the first
        sample).

    Returns
    -------
    numpy.ndarray
        Strictly increasing times. [s]
    """
    rate = None if sample_rate is None else parse_rate(sample_rate, "--sample-rate")
    if time_column is None and table.time is not None:
        return _increasing(np.asarray(table.time, dtype=float), table, "time track")
    name = time_column
    if name is None:
        seconds, index = _find(table, _SECOND_NAMES), _find(table, _INDEX_NAMES)
        if seconds is not None and index is not None:
            return _seconds_and_index(table, seconds, index, rate)
        name = _find(table, TIME_NAMES)
    if name is None:
        if rate is None:
            raise MissingFieldError(
                "expected a time column (a name such as time, t, elapsed, timestamp or "
                f"clock) or --sample-rate, found columns {table.names()}",
                source=table.source,
                field="time",
            )
        return np.arange(len(table)) / rate
    column = table.column(name, "--time-column")
    if column.numeric:
        unit = column.unit
        if unit is None:
            warnings.warn(
                f"{table.source}, column '{column.name}': no unit given, read as seconds",
                DataWarning,
                stacklevel=2,
            )
            unit = "s"
        seconds = to_si(column.values, unit, "time")
        if np.isnan(seconds).any():
            k = int(np.argmax(np.isnan(seconds)))
            raise TableError(
                "expected a time in every row, found an empty cell",
                source=table.source,
                line=int(table.lines[k]),
                field=column.name,
            )
        return _increasing(seconds, table, column.name)
    return _increasing(_text_times(column, table, start), table, column.name)


def _seconds_and_index(table, seconds_name, index_name, rate) -> np.ndarray:
    whole = table.numbers(table.columns[seconds_name])
    index = table.numbers(table.columns[index_name])
    first = float(np.nanmin(index))
    if rate is None:
        rate = float(np.nanmax(index)) - first + 1  # samples in a whole second
    t = whole + (index - first) / rate
    return _increasing(t, table, f"{seconds_name} + {index_name}")


def _clock_seconds(text: pd.Series, day=None) -> tuple[np.ndarray, object]:
    """Seconds of clock strings since midnight, or of date-times since ``day``.

    ``day`` (returned) is the midnight before the first date-time unless given: the
    seconds stay small numbers, exact to the microsecond.
    """
    text = text.str.strip().str.replace(",", ".", regex=False)
    has_date = text.str.match(r"^\d{4}-\d{2}-\d{2}").fillna(False)
    if has_date.all():
        stamps = pd.to_datetime(text, format="ISO8601")
        day = stamps.iloc[0].normalize() if day is None else day
        return (stamps - day).dt.total_seconds().to_numpy(), day
    clock = text.where(text.str.count(":") >= 2, "00:" + text)
    return pd.to_timedelta(clock).dt.total_seconds().to_numpy(), None


def _text_times(column, table: RawTable, start) -> np.ndarray:
    text = pd.Series(column.values, dtype="string")
    try:
        seconds, day = _clock_seconds(text)
    except (ValueError, TypeError):
        bad = next((k for k, v in enumerate(column.values) if not _parses(str(v))), 0)
        raise TableError(
            "expected a time (seconds, a clock hh:mm:ss.fff or a date-time), found "
            f"'{column.values[bad]}'",
            source=table.source,
            line=int(table.lines[bad]),
            field=column.name,
        ) from None
    if np.all(text.str.match(r"^\s*\d{1,2}:").fillna(False)):
        # a clock past midnight starts again at 0: count the days
        seconds = seconds + 86400.0 * np.cumsum(np.r_[0, np.diff(seconds) < -43200])
    if start is None:
        origin = seconds[0]
    else:
        try:
            given = pd.Series([str(start)], dtype="string")
            origin = float(_clock_seconds(given, day)[0][0])
        except (ValueError, TypeError):
            raise OptionsError(
                f"--log-start: expected a clock or a date-time, found '{start}'"
            ) from None
    return seconds - origin


def _parses(text: str) -> bool:
    try:
        _clock_seconds(pd.Series([text], dtype="string"))
    except (ValueError, TypeError):
        return False
    return True


def _increasing(t: np.ndarray, table: RawTable, name: str) -> np.ndarray:
    steps = np.diff(t)
    if np.any(~(steps > 0)):
        k = int(np.argmax(~(steps > 0))) + 1
        raise TableError(
            f"expected strictly increasing time, found {t[k]:.9g} s after {t[k - 1]:.9g} s",
            source=table.source,
            line=int(table.lines[k]),
            field=name,
        )
    return t


def pre_trigger_level(force: np.ndarray) -> tuple[float, float]:
    """The force before the line loads and its noise (robust). [N], [N]"""
    k = max(5, int(PRE_TRIGGER_FRACTION * force.size))
    head = force[:k]
    level = float(np.median(head))
    noise = 1.4826 * float(np.median(np.abs(head - level)))
    # a log that starts on the snatch has no quiet samples: its lowest ones instead
    low = float(np.percentile(force, 1))
    if low < level - SNATCH_NOISE_FACTOR * noise:
        level, noise = low, 0.0
    return level, noise


def find_snatch(force: np.ndarray, *, source: str | None = None, pre_trigger=None) -> int:
    """Index of the snatch-force peak: the first prominent local maximum.

    A candidate is a local maximum (the first sample counts: a log may start on
    it) that rises above the pre-trigger level by at least :data:`SNATCH_MIN_RISE`
    of the log's largest rise and :data:`SNATCH_NOISE_FACTOR` noise deviations,
    with a prominence of at least :data:`SNATCH_PROMINENCE` of its rise.

    Raises
    ------
    TableError
        No such peak.
    """
    level, noise = pre_trigger if pre_trigger is not None else pre_trigger_level(force)
    rise = force - level
    top = float(np.max(rise))
    height = max(SNATCH_MIN_RISE * top, SNATCH_NOISE_FACTOR * noise)
    if top > 0:
        padded = np.r_[min(0.0, float(rise[0])), rise]
        peaks, props = find_peaks(padded, height=height, prominence=0.0)
        for p, prominence in zip(peaks - 1, props["prominences"], strict=True):
            if prominence >= SNATCH_PROMINENCE * rise[p]:
                return int(p)
    raise TableError(
        "expected a snatch-force peak, found none: searched for the first local "
        f"maximum rising {height:.4g} above the pre-trigger level {level:.4g} (in the "
        f"force's unit) and standing out by {SNATCH_PROMINENCE:.0%} of its rise; use "
        "--time-zero keep to keep the log's own zero",
        source=source,
        field="force",
    )


def find_line_stretch(
    force: np.ndarray, peak: int, level: float = LINE_STRETCH_LEVEL, pre_trigger=None
) -> int:
    """Index of line stretch, on the rise just before the snatch peak.

    The first sample at or above ``level`` of the snatch peak's rise above the
    pre-trigger level (``pre_trigger``: :func:`pre_trigger_level` of ``force``,
    when the caller has it already).
    """
    base, _ = pre_trigger if pre_trigger is not None else pre_trigger_level(force)
    threshold = base + level * (force[peak] - base)
    below = np.flatnonzero(force[: peak + 1] < threshold)
    return int(below[-1]) + 1 if below.size else 0
