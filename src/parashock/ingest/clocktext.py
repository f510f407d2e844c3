"""Times and rates as a log or an option writes them, read to seconds and hertz.

Owns the reading of a rate (``"1000 Hz"``, ``"64 fps"``), of clock strings
(``12:46:12.269``) and date-times (``2020-11-11 13:25:02.320``) to seconds, vectorised
over a column, and the check every clock's times pass (finite, a plausible span,
strictly increasing). The clock of a log is :mod:`~parashock.ingest.clocks`'.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from parashock.exceptions import OptionsError, TableError
from parashock.ingest.rawtables import RawTable
from parashock.units import split_number

__all__ = [
    "RATE_LIMITS",
    "LOG_SPAN_LIMIT",
    "parse_rate",
    "clock_seconds",
    "text_times",
    "increasing",
]

RATE_LIMITS = (1e-3, 1e9)
"""Sample and frame rates a log or a film may have (one sample in 1000 s to 1 GHz). [Hz]"""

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
        parts = split_number(str(text))
        if parts is None:
            raise OptionsError(
                f"{option}: expected a rate such as '1000 Hz', found '{text}'"
            )
        value, unit = float(parts[0]), (parts[1] or "hz").lower()
    if unit not in _FREQUENCY_UNITS:
        raise OptionsError(
            f"{option}: expected a rate in Hz, kHz or fps, found the unit '{unit}'"
        )
    rate = value * _FREQUENCY_UNITS[unit]
    if not RATE_LIMITS[0] <= rate <= RATE_LIMITS[1]:
        raise OptionsError(
            f"{option}: expected a rate from {RATE_LIMITS[0]:g} Hz to {RATE_LIMITS[1]:g} "
            f"Hz, found '{text}'"
        )
    if not rate > 0:
        raise OptionsError(f"{option}: expected a positive rate, found '{text}'")
    return rate


def clock_seconds(text: pd.Series, day=None) -> tuple[np.ndarray, object]:
    """Seconds of clock strings since midnight, or of date-times since ``day``.

    The first cell decides the kind (date-time or clock); a cell that is no time of
    that kind comes back NaN, for the caller to name. ``day`` (returned) is the
    midnight before the first date-time unless given: the seconds stay small
    numbers, exact to the microsecond. Vectorised: a log of an hour holds millions
    of cells.
    """
    text = text.str.strip().str.replace(",", ".", regex=False)
    dated = text.str.match(r"^\d{4}-\d{2}-\d{2}").fillna(False).to_numpy(dtype=bool)
    if dated.size and dated[0]:
        stamps = pd.to_datetime(text.where(dated), format="ISO8601", errors="coerce")
        if pd.isna(stamps.iloc[0]):
            return np.full(len(text), np.nan), day
        day = stamps.iloc[0].normalize() if day is None else day
        return (stamps - day).dt.total_seconds().to_numpy(dtype=float), day
    clock = text.where(text.str.count(":") >= 2, "00:" + text).where(~dated)
    seconds = pd.to_timedelta(clock, errors="coerce").dt.total_seconds()
    return seconds.to_numpy(dtype=float), None


def text_times(column, table: RawTable, start):
    """Clock text as seconds: ``(seconds, day, origin)``.

    Seconds from the origin, the day of date-times (or None), and the origin in
    seconds since midnight (or since ``day``).
    """
    text = pd.Series(column.values, dtype="string")
    seconds, day = clock_seconds(text)
    if np.isnan(seconds).any():
        bad = int(np.argmax(np.isnan(seconds)))
        raise TableError(
            "expected a time (seconds, a clock hh:mm:ss.fff or a date-time), found "
            f"'{column.values[bad]}'",
            source=table.source,
            line=int(table.lines[bad]),
            field=column.name,
        )
    if np.all(text.str.match(r"^\s*\d{1,2}:").fillna(False)):
        # a clock past midnight starts again at 0: count the days
        seconds = seconds + 86400.0 * np.cumsum(np.r_[0, np.diff(seconds) < -43200])
    if start is None:
        origin = seconds[0]
    else:
        given = pd.Series([str(start)], dtype="string")
        origin = float(clock_seconds(given, day)[0][0])
        if not np.isfinite(origin):
            raise OptionsError(
                f"--log-start: expected a clock or a date-time, found '{start}'"
            )
    return seconds - origin, day, float(origin)


LOG_SPAN_LIMIT = 1e7
"""The longest a log may last on its own clock (115 days; a Unix-time clock is made
relative first): a longer one is a clock in the wrong unit. [s]"""


def increasing(t: np.ndarray, table: RawTable, name: str) -> np.ndarray:
    """The times ``t`` of the clock ``name``, checked. [s]

    Finite, over a span within :data:`LOG_SPAN_LIMIT`, strictly increasing: a named
    error otherwise.
    """
    if not np.isfinite(t).all():
        k = int(np.argmax(~np.isfinite(t)))
        raise TableError(
            f"expected a finite time, found {t[k]!r}",
            source=table.source,
            line=int(table.lines[k]) if k < len(table.lines) else None,
            field=name,
        )
    if t.size and float(t[-1] - t[0]) > LOG_SPAN_LIMIT:
        raise TableError(
            f"expected a log of at most {LOG_SPAN_LIMIT:g} s on its clock, found one of "
            f"{float(t[-1] - t[0]):.4g} s (is the clock's unit right?)",
            source=table.source,
            field=name,
        )
    with np.errstate(over="ignore", invalid="ignore"):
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
