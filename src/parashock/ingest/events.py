"""Openings in a whole-flight log: found, timed from their own snatch, cropped.

A logger that rides on the load records the whole flight: the ground and the ride
under the carrier (an accelerometer reads 1 g), the free fall (about 0 g), line
stretch and the snatch, the opening, the descent (1 g with swinging) and the landing,
often a spike larger than the opening. A load cell in the riser reads its offset
until line stretch. :func:`find_events` finds each opening in such a log.

Every test here is made on the load factor ``s = F / W``: the riser force (from a
load cell, or ``m_l |f|`` from an accelerometer) over the weight of the load, so
that one set of levels serves accelerometers (where ``s`` is ``|f|`` in g) and load
cells alike. With ``floor`` the log's lowest steady level (the free fall of an
accelerometer, the offset of a load cell; :func:`log_floor`):

1. **Low stretches**: runs of ``s < floor + FREE_FALL_LEVEL`` lasting
   :data:`MIN_FREE_FALL` or more (a run at the very start of the log counts from
   :data:`MIN_START_SAMPLES` samples: a log may start in free fall). A run holding one
   value exactly is a sensor's dropout, not a fall.
2. **An opening** is a low stretch followed by a load the canopy carries: the median
   of ``s - floor`` over :data:`SUSTAIN_DURATION` after the rise is at least
   :data:`SUSTAIN_LEVEL`. A landing (after a long steady 1 g descent, no low stretch
   before it) and handling on the ground (1 g) are therefore not openings, nor is a
   fall that goes on after a deployment bump. A low stretch that starts inside an
   opening's crop is a dip of that opening (large canopies carry little for a second
   or more after the snatch).
3. **Time zero**: the snatch, the first peak from :data:`SNATCH_LOOKBACK` before the
   rise on that stands out from the samples around it (its prominence) by
   :data:`SNATCH_MIN_LOAD` of the weight (and 1 % of the largest rise, and 6 noise
   deviations of the fall just before): a spike the slack lines fall back from, on
   top of the load's own drag, where the drag rising through the fall only wiggles
   with the sensor's noise. A snatch below the low level (it comes before the dip
   that follows it) is found so. Line stretch: on the snatch's own rise, at
   ``line_stretch_level`` of it. The log's first rows have no say.
4. **The crop**: from :data:`PRE_TRIGGER_MARGIN` before line stretch (kept only for
   the tare) to where the load has settled: the first time, at least
   :data:`SETTLE_FILLING_TIMES` filling times after the snatch, at which the load
   factor (a moving mean over a tenth of a filling time) has stayed within
   :data:`SETTLE_TOLERANCE` of its steady 1 g for one filling time; at most
   :data:`MAX_FILLING_TIMES` filling times, and never past a low stretch of
   :data:`LONG_LOW` or more that starts after the opening's first
   :data:`SUSTAIN_DURATION` (or two filling times): a cut-away, a riser gone slack,
   a fall to the log's end. Without a filling time on the sheet, the crop takes
   :data:`SIGNAL_FILLING_FACTOR` times the snatch-to-peak time, at least
   :data:`MIN_SIGNAL_FILLING_TIME`.

Limits, each measured on the package's generated flights (tests/test_flights.py):
a deployment bump standing out by more than :data:`SNATCH_MIN_LOAD` within
:data:`SNATCH_LOOKBACK` of the rise is taken as the snatch (crop it off with the
importer's ``window``); a snatch standing out by less is missed, and t = 0 falls on
the next peak; a free fall long enough for the load's drag to read half its weight
(0.7 of its terminal speed) is no low stretch, and its opening is not found; a
landing within three filling times of the snatch is inside the crop (``duration``
sets the crop instead).

A log with no low stretch at all (a record-shaped log that starts on the rise) is
one event over the whole log, its pre-trigger level from the log's own lowest
samples, as the importer always did.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

from parashock.exceptions import TableError
from parashock.ingest.timebase import (
    LINE_STRETCH_LEVEL,
    SNATCH_MIN_RISE,
    find_line_stretch,
    find_snatch,
    pre_trigger_level,
)

__all__ = [
    "Event",
    "find_events",
    "format_events",
    "FREE_FALL_LEVEL",
    "MIN_FREE_FALL",
    "SUSTAIN_DURATION",
    "SUSTAIN_LEVEL",
    "LONG_LOW",
    "PRE_TRIGGER_SPAN",
    "PRE_TRIGGER_MARGIN",
    "SNATCH_LOOKBACK",
    "SNATCH_MIN_LOAD",
    "SETTLE_TOLERANCE",
    "SETTLE_FILLING_TIMES",
    "MAX_FILLING_TIMES",
    "FLOOR_PERCENTILE",
    "FLOOR_SPAN",
    "MIN_START_SAMPLES",
    "SIGNAL_FILLING_FACTOR",
    "MIN_SIGNAL_FILLING_TIME",
    "log_floor",
]

FREE_FALL_LEVEL = 0.5
"""A sample is low (free fall, or a riser that carries nothing) below the log's floor
plus this fraction of the load's weight. [-]"""

MIN_FREE_FALL = 0.2
"""The shortest low stretch inside a log that can precede an opening. [s]"""

SUSTAIN_DURATION = 3.0
"""Over this long after the rise (or to the log's end)... [s]"""

SUSTAIN_LEVEL = 0.7
"""...the median load factor above the floor is at least this: the canopy carries the
load. [-]"""

LONG_LOW = 1.0
"""A low stretch this long (a cut-away, a slack riser) ends the event before it; a
shorter one after the snatch is a dip of the opening. [s]"""

PRE_TRIGGER_SPAN = 0.5
"""The pre-trigger level and noise come from this much of the low stretch, up to the
rise. [s]"""

SNATCH_LOOKBACK = 0.75
"""The snatch is looked for from this long before the rise out of the low stretch. [s]"""

SNATCH_MIN_LOAD = 0.04
"""In a whole-flight log the snatch is the first peak that stands out from the samples
around it (its prominence) by at least this fraction of the weight (and
:data:`~parashock.ingest.timebase.SNATCH_MIN_RISE` of the largest rise, and 6 noise
deviations). [-]"""

PRE_TRIGGER_MARGIN = 0.5
"""The crop starts this long before line stretch (or at the low stretch's start). [s]"""

SETTLE_TOLERANCE = 0.10
"""Settled: within this fraction of the steady 1 g (the weight)... [-]"""

SETTLE_FILLING_TIMES = 3.0
"""...no earlier than this many filling times after the snatch... [-]"""

MAX_FILLING_TIMES = 20.0
"""...and the crop is at most this many filling times long after the snatch. [-]"""

FLOOR_PERCENTILE = 0.5
"""The log's floor: this percentile of the load factor, or... [%]"""

FLOOR_SPAN = 0.1
"""...the lowest mean over this long, whichever is lower. [s]"""

MIN_START_SAMPLES = 3
"""A low stretch at the log's very start counts with this many samples or more (one
low first row is a sensor waking up, not a free fall). [-]"""

SIGNAL_FILLING_FACTOR = 2.5
"""Without a filling time on the sheet, the crop takes this many times the time from
the snatch to the opening's peak force (which comes at 0.4 to 0.9 t_f): a crop
rather long than short... [-]"""

MIN_SIGNAL_FILLING_TIME = 0.3
"""...and at least this. [s]"""


@dataclass(frozen=True)
class Event:
    """One opening found in a log.

    Indices are rows of the log; times are on the log's clock.

    Attributes
    ----------
    number : int
        1-based, in log order.
    start : int
        First row of the crop (the pre-trigger margin's start).
    stretch : int
        Line stretch.
    snatch : int
        The snatch-force peak.
    end : int
        One past the crop's last row.
    quiet : tuple of int
        ``(first, last + 1)`` rows that give the pre-trigger level and noise.
    fall : tuple of int
        ``(first, last + 1)`` rows of the low stretch before the opening (an
        accelerometer's tare comes from its start, where the load is slowest);
        ``(0, 0)`` for a log with none.
    time_zero, end_time : float
        Log-clock times of the snatch and of the crop's end. [s]
    peak : float
        The largest riser force of the event. [N]
    peak_factor : float
        ``peak / W``: in g for an accelerometer. [-]
    free_fall : float
        Length of the low stretch before it (0 for a log with none). [s]
    filling_time : float
        The filling time the crop was made with. [s]
    filling_time_source : str
        ``"sheet"`` or ``"signal"`` (snatch to peak force).
    settled : bool
        Whether the load settled before the crop's end (else the crop stopped at
        :data:`MAX_FILLING_TIMES`, the next low stretch or the log's end).
    """

    number: int
    start: int
    stretch: int
    snatch: int
    end: int
    quiet: tuple[int, int]
    fall: tuple[int, int]
    time_zero: float
    end_time: float
    peak: float
    peak_factor: float
    free_fall: float
    filling_time: float
    filling_time_source: str
    settled: bool

    @property
    def duration(self) -> float:
        """Crop length after the snatch. [s]"""
        return self.end_time - self.time_zero


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of every run of True."""
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _moving_mean(values: np.ndarray, width: int) -> np.ndarray:
    if width <= 1 or values.size == 0:
        return values
    kernel = np.ones(width) / width
    padded = np.pad(values, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def find_events(
    time,
    force,
    weight: float,
    *,
    filling_time: float | None = None,
    duration: float | None = None,
    line_stretch_level: float = LINE_STRETCH_LEVEL,
    source: str | None = None,
) -> list[Event]:
    """The openings of a log (see the module's description for the rules).

    Parameters
    ----------
    time : array_like
        Strictly increasing log-clock times. [s]
    force : array_like
        The riser force, without the load's drag. [N]
    weight : float
        The suspended weight W = m_l g. [N]
    filling_time : float, optional
        The test's filling time, for the crop (default: from the signal, snatch to
        the event's peak force). [s]
    duration : float, optional
        Crop this long after the snatch instead of where the load settles. [s]
    line_stretch_level : float, optional
        Fraction of the snatch peak's rise that marks line stretch. [-]
    source : str, optional
        The file, for messages.

    Returns
    -------
    list of Event
        In log order; empty when the log holds no opening.
    """
    t = np.asarray(time, dtype=float)
    f = np.asarray(force, dtype=float)
    s = f / weight
    n = s.size
    floor = log_floor(t, s)
    low = s < floor + FREE_FALL_LEVEL
    step = _step(t)
    every = _runs(low)

    def before_an_opening(a: int, b: int) -> bool:
        if b >= n:
            return False  # nothing after it
        if a == 0:
            return b - a >= MIN_START_SAMPLES  # a log that starts in free fall
        if t[b - 1] - t[a] < MIN_FREE_FALL - 0.5 * step:
            return False
        return bool(np.ptp(f[a:b]) > 0)  # one value held: a sensor's dropout

    runs = [(a, b) for a, b in every if before_an_opening(a, b)]
    if not runs and not low[0]:
        # a record-shaped log that starts on the rise: one event, the old rules
        peak = find_snatch(f, source=source)
        level = pre_trigger_level(f)
        stretch = find_line_stretch(f, peak, line_stretch_level, pre_trigger=level)
        span = _Span(1, 0, stretch, peak, (0, max(stretch, 1)), (0, 0), 0.0)
        return [_event(span, t, f, s, floor, weight, every, filling_time, duration)]
    events: list[Event] = []
    horizon = 0
    for a, b in runs:
        window = b + int(np.searchsorted(t[b:], t[b] + SUSTAIN_DURATION))
        if np.median(s[b:window] - floor) < SUSTAIN_LEVEL:
            continue  # falls free again, or never carried: no opening
        if events and b < horizon:
            continue  # a dip inside the previous opening, within its natural crop
        # the snatch is looked for from up to SNATCH_LOOKBACK before the rise (a
        # snatch below the low level comes before the dip that follows it), with the
        # pre-trigger level and noise from the fall just before that
        origin = max(a, int(np.searchsorted(t, t[b] - SNATCH_LOOKBACK)))
        first = max(a, int(np.searchsorted(t, t[origin] - PRE_TRIGGER_SPAN)))
        if origin - first < MIN_START_SAMPLES:  # a short fall: its own first samples
            first, origin = a, min(b, a + max(MIN_START_SAMPLES, (b - a) // 2))
        quiet = (first, origin)
        head = f[first:origin]
        level = float(np.median(head))
        noise = 1.4826 * float(np.median(np.abs(head - level)))
        reach = max(SUSTAIN_DURATION, 2 * (filling_time or 0.0))
        search_end = b + int(np.searchsorted(t[b:], t[b] + reach))
        segment = f[origin:search_end]
        peak = origin + _snatch(segment, weight, noise, source)
        # line stretch on the snatch's own rise: from the sample the rise starts at
        # (the fall's drag there, not its level further back)
        base = peak
        while base > origin and f[base - 1] <= f[base]:
            base -= 1
        stretch = origin + find_line_stretch(
            segment, peak - origin, line_stretch_level, pre_trigger=(f[base], noise)
        )
        start = max(a, int(np.searchsorted(t, t[stretch] - PRE_TRIGGER_MARGIN)))
        span = _Span(len(events) + 1, start, stretch, peak, quiet, (a, b), t[b - 1] - t[a])
        event = _event(span, t, f, s, floor, weight, every, filling_time, duration)
        # the next opening comes after where this one settles, whatever the duration
        if duration is not None:
            natural = _event(span, t, f, s, floor, weight, every, filling_time, None)
            horizon = max(event.end, natural.end)
        else:
            horizon = event.end
        events.append(event)
    return events


@dataclass(frozen=True)
class _Span:
    """What the detection found of an event before its crop."""

    number: int
    start: int
    stretch: int
    snatch: int
    quiet: tuple[int, int]
    fall: tuple[int, int]
    free_fall: float


def _snatch(segment: np.ndarray, weight: float, noise: float, source) -> int:
    """The first peak of ``segment`` that stands out from its surroundings.

    Its prominence (the height above the higher of the lowest points between it and
    a higher peak on either side) is at least :data:`SNATCH_MIN_LOAD` of the weight,
    :data:`SNATCH_MIN_RISE` of the largest rise and 6 noise deviations: the snatch is
    a spike the slack lines fall back from, on top of whatever the load's own drag
    reads, where the drag rising in a free fall only wiggles with the sensor's noise.
    """
    top = float(np.max(segment) - np.min(segment))
    threshold = max(SNATCH_MIN_LOAD * weight, SNATCH_MIN_RISE * top, 6.0 * noise)
    padded = np.r_[-np.inf, segment, -np.inf]  # a peak at either end counts
    peaks, _ = find_peaks(np.nan_to_num(padded, neginf=np.min(segment) - threshold),
                          prominence=threshold)  # fmt: skip
    if peaks.size == 0:
        raise TableError(
            "expected a snatch-force peak after the free fall, found none standing out "
            f"by {threshold:.4g} N (the larger of {SNATCH_MIN_LOAD:g} W, "
            f"{SNATCH_MIN_RISE:.0%} of the rise and 6 noise deviations)",
            source=source,
            field="force",
        )
    return int(peaks[0]) - 1


def log_floor(time, factor) -> float:
    """The log's floor: its lowest steady load factor. [-]

    The lower of the :data:`FLOOR_PERCENTILE` percentile and the lowest moving mean
    over :data:`FLOOR_SPAN`: a free fall of two seconds in a ten-minute log is 0.3 %
    of its samples, below any percentile that noise leaves alone, but its moving mean
    is the lowest of the log.

    Parameters
    ----------
    time : array_like
        Log-clock times. [s]
    factor : array_like
        The load factor F / W (``|f|`` in g for an accelerometer). [-]

    Returns
    -------
    float
    """
    t = np.asarray(time, dtype=float)
    s = np.asarray(factor, dtype=float)
    width = max(1, min(s.size, int(round(FLOOR_SPAN / max(_step(t), 1e-12)))))
    sums = np.cumsum(np.r_[0.0, s])
    lowest = float(np.min((sums[width:] - sums[:-width]) / width))
    return min(float(np.percentile(s, FLOOR_PERCENTILE)), lowest)


def _step(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def _event(span: _Span, t, f, s, floor, weight, runs, filling_time, duration) -> Event:
    """The event's crop and summary, its snatch and line stretch known.

    ``runs`` are every low stretch of the log: one of :data:`LONG_LOW` or more that
    starts after the opening's first :data:`SUSTAIN_DURATION` (or two filling times)
    ends the crop (a cut-away, a riser gone slack, a fall to the log's end).
    """
    peak = span.snatch
    t0 = t[peak]
    n = t.size
    if filling_time is None:
        reach = peak + int(np.searchsorted(t[peak:], t0 + 2 * SUSTAIN_DURATION))
        top = peak + int(np.argmax(f[peak : max(reach, peak + 1)]))
        tf = max(SIGNAL_FILLING_FACTOR * (t[top] - t0), MIN_SIGNAL_FILLING_TIME)
        tf_source = "signal"
    else:
        tf, tf_source = float(filling_time), "sheet"
    after = t0 + max(SUSTAIN_DURATION, 2 * tf)
    limit = next((a for a, b in runs if t[a] > after and t[b - 1] - t[a] >= LONG_LOW), n)
    settled = False
    if duration is not None:
        end = peak + int(np.searchsorted(t[peak:limit], t0 + duration, side="right"))
    else:
        cap = peak + int(np.searchsorted(t[peak:limit], t0 + MAX_FILLING_TIMES * tf))
        width = max(5, int(round(0.1 * tf / max(_step(t), 1e-12))))
        smooth = _moving_mean(s[peak:cap] - floor, width)
        inside = np.abs(smooth - 1.0) <= SETTLE_TOLERANCE
        tt = t[peak:cap]
        end = cap
        earliest = int(np.searchsorted(tt, t0 + SETTLE_FILLING_TIMES * tf))
        for a, b in _runs(inside):
            e = max(earliest, int(np.searchsorted(tt, tt[a] + tf)))
            if e < b:
                end, settled = peak + e + 1, True
                break
    end = max(end, peak + 1)
    top = span.start + int(np.argmax(f[span.start : end]))
    return Event(
        number=span.number,
        start=int(span.start),
        stretch=int(span.stretch),
        snatch=int(peak),
        end=int(end),
        quiet=(int(span.quiet[0]), int(span.quiet[1])),
        fall=(int(span.fall[0]), int(span.fall[1])),
        time_zero=float(t0),
        end_time=float(t[end - 1]),
        peak=float(f[top]),
        peak_factor=float(f[top] / weight),
        free_fall=float(span.free_fall),
        filling_time=tf,
        filling_time_source=tf_source,
        settled=settled,
    )


def format_events(events, *, clock=None, factor_unit: str = "g") -> str:
    """The events as a table of text, one line each (``import --list-events``).

    Parameters
    ----------
    events : list of Event
    clock : callable, optional
        Log time -> the log's own clock reading (``"12:46:13.268"``), printed beside
        the seconds.
    factor_unit : str, optional
        The unit of the peak load factor: ``"g"`` for an accelerometer, ``"W"`` (the
        weight) for a load cell.

    Returns
    -------
    str
    """
    whens = [
        f"{e.time_zero:.3f} s" + (f" ({clock(e.time_zero)})" if clock else "")
        for e in events
    ]
    width = max([len("time zero (log clock)"), *map(len, whens)])
    head = (
        f"{'event':>5}  {'time zero (log clock)':<{width}}  "
        f"{'peak [' + factor_unit + ']':>9} {'peak [N]':>10} {'duration [s]':>12} "
        f"{'low before [s]':>14}"
    )
    lines = [head]
    for e, when in zip(events, whens, strict=True):
        lines.append(
            f"{e.number:>5}  {when:<{width}}  {e.peak_factor:>9.3f} {e.peak:>10.1f} "
            f"{e.duration:>12.3f} {e.free_fall:>14.3f}"
        )
    return "\n".join(lines)
