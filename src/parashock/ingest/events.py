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
   :data:`MIN_FREE_FALL` or more (a run at the very start of the log counts at any
   length: a log may start in free fall). A dip of the force inside an opening can be
   as long (large canopies carry little for some tenths of a second after the
   snatch): it lies inside that opening's crop (point 4).
2. **An opening** is a low stretch followed by a load the canopy carries: the median
   of ``s - floor`` over :data:`SUSTAIN_DURATION` after the rise is at least
   :data:`SUSTAIN_LEVEL`. A landing (after a long steady 1 g descent, no low stretch
   before it) and handling on the ground (1 g) are therefore not openings, nor is a
   deployment bump above half the weight in a free fall that goes on for half of
   :data:`SUSTAIN_DURATION` after it (a bump closer to line stretch is taken as the
   snatch: crop it off with the importer's ``window``). A low stretch that starts
   inside an opening's crop is a dip of that opening (large canopies carry little
   for some tenths of a second after the snatch), unless it lasts
   :data:`LONG_LOW` (a cut-away, a riser gone slack), which ends the crop.
3. **Time zero**: the snatch-force peak, the first prominent local maximum after the
   rise (:func:`~parashock.ingest.timebase.find_snatch`), with the pre-trigger level
   and noise from the last :data:`PRE_TRIGGER_SPAN` of the low stretch before it,
   never from the log's first rows; line stretch on the rise before it.
4. **The crop**: from :data:`PRE_TRIGGER_MARGIN` before line stretch (kept only for
   the tare) to where the load has settled: the first time, at least
   :data:`SETTLE_FILLING_TIMES` filling times after the snatch, at which the load
   factor (a moving mean over a tenth of a filling time) has stayed within
   :data:`SETTLE_TOLERANCE` of its steady 1 g for one filling time; at most
   :data:`MAX_FILLING_TIMES` filling times, and never past the next low stretch.

A log with no low stretch at all (a record-shaped log that starts on the rise) is
one event over the whole log, its pre-trigger level from the log's own lowest
samples, as the importer always did.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parashock.ingest.timebase import (
    LINE_STRETCH_LEVEL,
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
    "SETTLE_TOLERANCE",
    "SETTLE_FILLING_TIMES",
    "MAX_FILLING_TIMES",
    "FLOOR_PERCENTILE",
    "FLOOR_SPAN",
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

_MIN_FILLING_TIME = 0.02
"""A filling time estimated from the signal is at least this. [s]"""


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
        ``(first, last + 1)`` rows of the low stretch that gives the pre-trigger
        level (and the tare).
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
    if width <= 1:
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
    runs = [
        (a, b)
        for a, b in _runs(low)
        if b < n and (a == 0 or t[b - 1] - t[a] >= MIN_FREE_FALL - 0.5 * _step(t))
    ]
    if not runs and not low[0]:
        # a record-shaped log that starts on the rise: one event, the old rules
        peak = find_snatch(f, source=source)
        level = pre_trigger_level(f)
        stretch = find_line_stretch(f, peak, line_stretch_level, pre_trigger=level)
        return [
            _event(
                1,
                t,
                f,
                s,
                floor,
                weight,
                0,
                stretch,
                peak,
                n,
                (0, max(stretch, 1)),
                filling_time,
                duration,
                0.0,
            )  # fmt: skip
        ]
    openings = []
    for a, b in runs:
        window = b + int(np.searchsorted(t[b:], t[b] + SUSTAIN_DURATION))
        if np.median(s[b:window] - floor) >= SUSTAIN_LEVEL:
            openings.append((a, b))
    # a long low stretch (a cut-away, a riser gone slack) ends the event before it
    breaks = [a for a, b in runs if a > 0 and t[b - 1] - t[a] >= LONG_LOW]
    events: list[Event] = []
    for a, b in openings:
        if events and b < events[-1].end:
            continue  # a dip inside the previous opening, within its crop
        limit = next((x for x in breaks if x > b), n)
        quiet_from = int(np.searchsorted(t, t[b] - PRE_TRIGGER_SPAN))
        quiet = (max(a, quiet_from), b)
        head = f[quiet[0] : quiet[1]]
        level = float(np.median(head))
        noise = 1.4826 * float(np.median(np.abs(head - level)))
        reach = max(SUSTAIN_DURATION, 2 * (filling_time or 0.0))
        search_end = b + int(np.searchsorted(t[b:limit], t[b] + reach))
        origin = quiet[0]  # a deployment bump earlier in the fall is not the snatch
        segment = f[origin:search_end]
        peak = origin + find_snatch(segment, source=source, pre_trigger=(level, noise))
        stretch = origin + find_line_stretch(
            segment, peak - origin, line_stretch_level, pre_trigger=(level, noise)
        )
        start = max(a, int(np.searchsorted(t, t[stretch] - PRE_TRIGGER_MARGIN)))
        events.append(
            _event(
                len(events) + 1,
                t,
                f,
                s,
                floor,
                weight,
                start,
                stretch,
                peak,
                limit,
                quiet,
                filling_time,
                duration,
                t[b - 1] - t[a],
            )  # fmt: skip
        )
    return events


def log_floor(time, factor) -> float:
    """The log's floor: its lowest steady load factor. [-]

    The lower of the :data:`FLOOR_PERCENTILE` percentile and the lowest moving mean
    over :data:`FLOOR_SPAN`: a free fall of two seconds in a ten-minute log is 0.3 %
    of its samples, below any percentile that noise leaves alone, but its moving mean
    is the lowest of the log.
    """
    t = np.asarray(time, dtype=float)
    s = np.asarray(factor, dtype=float)
    width = max(1, min(s.size, int(round(FLOOR_SPAN / max(_step(t), 1e-12)))))
    sums = np.cumsum(np.r_[0.0, s])
    lowest = float(np.min((sums[width:] - sums[:-width]) / width))
    return min(float(np.percentile(s, FLOOR_PERCENTILE)), lowest)


def _step(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def _event(
    number, t, f, s, floor, weight, start, stretch, peak, limit, quiet, filling_time,
    duration, free_fall,
) -> Event:  # fmt: skip
    """The event's crop and summary, its snatch and line stretch known."""
    t0 = t[peak]
    horizon = limit
    if filling_time is None:
        reach = int(np.searchsorted(t[peak:limit], t0 + 2 * SUSTAIN_DURATION))
        top = peak + int(np.argmax(f[peak : peak + max(reach, 1)]))
        tf, tf_source = max(t[top] - t0, _MIN_FILLING_TIME), "signal"
    else:
        tf, tf_source = float(filling_time), "sheet"
    settled = False
    if duration is not None:
        end = peak + int(np.searchsorted(t[peak:limit], t0 + duration, side="right"))
    else:
        cap = peak + int(np.searchsorted(t[peak:horizon], t0 + MAX_FILLING_TIMES * tf))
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
    top = start + int(np.argmax(f[start:end]))
    return Event(
        number=number,
        start=int(start),
        stretch=int(stretch),
        snatch=int(peak),
        end=int(end),
        quiet=(int(quiet[0]), int(quiet[1])),
        time_zero=float(t0),
        end_time=float(t[end - 1]),
        peak=float(f[top]),
        peak_factor=float(f[top] / weight),
        free_fall=float(free_fall),
        filling_time=tf,
        filling_time_source=tf_source,
        settled=settled,
    )


def format_events(events, *, clock=None, factor_unit: str = "g") -> str:
    """The events as a table of text, one line each (for ``--list-events``).

    ``clock`` (optional) turns a log-clock time into the log's own clock text
    (``12:46:13.268``), printed beside the seconds.
    """
    head = (
        f"{'event':>5}  {'time zero (log clock)':<34} {'peak [' + factor_unit + ']':>9} "
        f"{'peak [N]':>10} {'duration [s]':>12} {'low before [s]':>14}"
    )
    lines = [head]
    for e in events:
        when = f"{e.time_zero:.3f} s" + (f" ({clock(e.time_zero)})" if clock else "")
        lines.append(
            f"{e.number:>5}  {when:<34} {e.peak_factor:>9.3f} {e.peak:>10.1f} "
            f"{e.duration:>12.3f} {e.free_fall:>14.3f}"
        )
    return "\n".join(lines)
