"""Film tables: projected area (or diameters) read frame by frame.

A film table has ``time`` (on the log's clock) or ``frame`` (with the frame rate
and the frame at which the log's clock reads 0), and ``projected_area`` or
``projected_diameter``. Several diameter columns (``projected_diameter_1``,
``_2``...: readings across different axes of the canopy) are averaged per frame and
their spread (largest minus smallest reading) is kept.

Every reading is checked (:func:`bad_frames`): finite in SI, not negative, zero only
before the canopy is first seen (the frames before its first reading > 0), and a
frame's readings across axes no further apart than the larger of :data:`SPREAD_FLOOR`
of their mean and :data:`SPREAD_FACTOR` times the film's median spread. A bad frame is a
named error (file, line, column, frame, value), or with ``skip_bad_frames`` it is
dropped, with one warning that names every frame dropped.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from parashock.exceptions import (
    DataWarning,
    MissingFieldError,
    OptionsError,
    UnitError,
    ValueRangeError,
)
from parashock.ingest.clocktext import increasing
from parashock.ingest.logs import RawTable, fold_name, read_log
from parashock.ingest.timebase import TIME_NAMES, parse_rate
from parashock.units import parse_unit, to_si

__all__ = [
    "Film",
    "read_film",
    "film_filling_time",
    "bad_frames",
    "relative_spread",
    "PLATEAU_LEVEL",
    "PLATEAU_NOISE_FACTOR",
    "SPREAD_FLOOR",
    "SPREAD_FACTOR",
    "READING_LIMIT",
]

_FRAME_NAMES = ("frame", "frames", "frameno", "framenumber", "frame#", "framenr")
_AREA_NAMES = ("projectedarea", "area", "sp")
_DIAMETER = re.compile(r"^(?:projected)?(?:diameter|dp)(\d*)$")
_EXAMPLE_UNITS = {"time": "s", "area": "ft^2", "length": "in"}

PLATEAU_LEVEL = 0.9
"""The full-open plateau: the median of the frames at or above this fraction of the
film's largest area, from the first of them on. [-]"""

PLATEAU_NOISE_FACTOR = 2.0
"""The fill ends where the area first comes within this many noise deviations of the
plateau (exactly at the plateau on a noise-free film). [-]"""

SPREAD_FLOOR = 0.5
"""A frame's diameter readings are a misreading when their spread (largest minus
smallest) exceeds this fraction of their mean, and... [-]

Readings across two axes of a canopy differ by its out-of-roundness and the reader's
error: a few percent (the shipped raw-campaign films: 6 % at most, median 4.5 %),
more for a canopy still oval early in the fill (readings 4:3 differ by 29 %). A
slipped decimal point makes the spread 164 % of the mean (readings 10:1), the radius
read for the diameter 67 % (2:1). Half the mean (readings 5:3) lies between: an
oval canopy passes, those slips do not (two positive readings differ by less than
200 % of their mean)."""

SPREAD_FACTOR = 5.0
"""...exceeds this many times the film's median relative spread: a film whose
readings are all far apart (a canopy filmed from the side, a coarse reader) is
judged against itself, not against round canopies. The median is over the frames
with two readings or more, so a few bad frames do not move it. [-]"""

READING_LIMIT = 1e10
"""The largest projected area a reading may give in SI, the records' limit
(:data:`~parashock.io.record_csv.SAMPLE_LIMITS`). [m^2]"""


@dataclass
class Film:
    """Area samples of a test's film on the log's clock.

    Attributes
    ----------
    time : numpy.ndarray
        Time of each frame on the log's clock. [s]
    values : numpy.ndarray
        Projected area, or the frame's mean diameter, in ``unit``.
    column : {"projected_area", "projected_diameter"}
    unit : str
        Unit of ``values`` as written.
    spread : numpy.ndarray or None
        Largest minus smallest diameter reading of each frame (several readings).
    readings : int
        Diameter readings per frame (1 for an area column).
    source : str
    lines : numpy.ndarray
        Line of each frame in ``source``.
    raw_readings : numpy.ndarray or None
        Each frame's readings as read, one column a reading (NaN for an empty
        cell), in ``unit``.
    dropped : list of str
        The bad frames dropped by ``skip_bad_frames`` (frame, line, reading, why).
    """

    time: np.ndarray
    values: np.ndarray
    column: str
    unit: str
    spread: np.ndarray | None
    readings: int
    source: str
    lines: np.ndarray
    raw_readings: np.ndarray | None = None
    dropped: list[str] = field(default_factory=list)

    def area_si(self) -> np.ndarray:
        """Projected area of each frame. [m^2]"""
        if self.column == "projected_area":
            return to_si(self.values, self.unit, "area")
        return np.pi * to_si(self.values, self.unit, "length") ** 2 / 4


def _unit(column, kind, table: RawTable) -> str:
    if column.unit is None:
        raise UnitError(
            f"expected a unit in the header, found '{column.name}' with none: write it "
            f"as '{column.name} [{_EXAMPLE_UNITS.get(kind, 'unit')}]'",
            source=table.source,
            field=column.name,
        )
    return parse_unit(column.unit, kind, field=column.name, source=table.source)


def read_film(
    path, *, frame_rate=None, frame_zero: float = 0.0, skip_bad_frames: bool = False
) -> Film:
    """Read a film table.

    Parameters
    ----------
    path : str or pathlib.Path
        Delimited text or ``.xlsx``.
    frame_rate : str or float, optional
        Frames per second (``"64 fps"``), needed with a ``frame`` column.
    frame_zero : float, optional
        The frame at which the log's clock reads 0.
    skip_bad_frames : bool, optional
        Drop the bad frames (:func:`bad_frames`) with one
        :class:`~parashock.exceptions.DataWarning` that names each, rather than
        refuse the film.

    Returns
    -------
    Film

    Raises
    ------
    ValueRangeError
        A bad frame (without ``skip_bad_frames``): the file, the line, the column,
        the frame and the reading.
    """
    table = read_log(Path(path))
    by_fold = {fold_name(name): c for name, c in table.columns.items()}
    time = _film_time(table, by_fold, frame_rate, frame_zero)
    area = next((by_fold[n] for n in _AREA_NAMES if n in by_fold), None)
    diameters = [c for n, c in by_fold.items() if _DIAMETER.match(n)]
    if area is not None:
        unit = _unit(area, "area", table)
        columns = [area]
        kind = "projected_area"
    elif diameters:
        units = {_unit(c, "length", table) for c in diameters}
        if len(units) > 1:
            raise UnitError(
                f"expected one unit for the diameter readings, found {sorted(units)}",
                source=table.source,
                field=diameters[0].name,
            )
        unit = units.pop()
        columns = diameters
        kind = "projected_diameter"
    else:
        raise MissingFieldError(
            "expected a 'projected_area' or 'projected_diameter' column (or numbered "
            f"diameter readings), found columns {table.names()}",
            source=table.source,
            field="projected_area",
        )
    raw = np.column_stack([table.numbers(c) for c in columns])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a frame with no reading
        values = np.nanmean(raw, axis=1)
        spread = (
            np.nanmax(raw, axis=1) - np.nanmin(raw, axis=1) if len(columns) > 1 else None
        )
    keep = np.isfinite(values)
    names = _frame_names(table, by_fold)
    found = bad_frames(raw, kind, unit)
    if found:
        described = [
            _bad_frame_text(table, columns, names, unit, row, problem)
            for row, problem in found
        ]
        if not skip_bad_frames:
            row, problem = found[0]
            raise ValueRangeError(
                f"{names[row]}: {problem['message']} (or drop the frame with "
                "--skip-bad-frames)",
                source=table.source,
                line=int(table.lines[row]),
                field=columns[problem["column"]].name,
            )
        rows = [row for row, _ in found]
        keep[rows] = False
        warnings.warn(
            f"{table.source}: dropped {len(rows)} bad frame{'s' if len(rows) > 1 else ''}"
            " (--skip-bad-frames): " + "; ".join(described),
            DataWarning,
            stacklevel=2,
        )
    else:
        described = []
    return Film(
        time[keep],
        values[keep],
        kind,
        unit,
        None if spread is None else spread[keep],
        len(columns) if kind == "projected_diameter" else 1,
        table.source,
        table.lines[keep],
        raw[keep],
        described,
    )


def relative_spread(readings: np.ndarray) -> np.ndarray:
    """Each frame's spread of readings over their mean, ``(max - min) / mean``. [-]

    Parameters
    ----------
    readings : numpy.ndarray
        One row a frame, one column a reading (NaN for an empty cell).

    Returns
    -------
    numpy.ndarray
        NaN for a frame with fewer than two readings or a mean that is not positive.
    """
    readings = np.atleast_2d(np.asarray(readings, dtype=float))
    counted = np.sum(np.isfinite(readings), axis=1)
    out = np.full(readings.shape[0], np.nan)
    rows = counted >= 2
    if rows.any():
        part = readings[rows]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(part, axis=1)
            width = np.nanmax(part, axis=1) - np.nanmin(part, axis=1)
        with np.errstate(all="ignore"):
            out[rows] = np.where(mean > 0, width / mean, np.nan)
    return out


def bad_frames(readings: np.ndarray, kind: str, unit: str) -> list[tuple[int, dict]]:
    """The bad frames of a film, in row order, each with its first problem.

    A reading is bad when it is not finite in SI (beyond :data:`READING_LIMIT`),
    negative, or zero after the canopy is first seen (a zero is kept only in the
    frames before the first reading > 0, where there is no canopy to see yet); a
    frame of several diameter readings is bad when they are further apart than both
    :data:`SPREAD_FLOOR` of their mean and :data:`SPREAD_FACTOR` times the film's
    median relative spread (:func:`relative_spread`).

    Parameters
    ----------
    readings : numpy.ndarray
        One row a frame, one column a reading, in ``unit`` (NaN for an empty cell).
    kind : {"projected_area", "projected_diameter"}
    unit : str
        The readings' unit.

    Returns
    -------
    list of tuple
        ``(row, problem)``; ``problem`` holds ``column`` (the reading at fault, or the
        one further from the neighbouring frames), ``message`` and ``short`` (the
        reason in a few words).
    """
    readings = np.atleast_2d(np.asarray(readings, dtype=float))
    what = "an area reading" if kind == "projected_area" else "a diameter reading"
    with np.errstate(over="ignore", invalid="ignore"):
        si = (
            to_si(readings, unit, "area")
            if kind == "projected_area"
            else np.pi * to_si(readings, unit, "length") ** 2 / 4
        )
    filled = np.isfinite(readings)
    positive = np.flatnonzero(np.any(filled & (readings > 0), axis=1))
    seen = int(positive[0]) if positive.size else readings.shape[0]
    after = (np.arange(readings.shape[0]) >= seen)[:, None]
    with np.errstate(invalid="ignore"):
        wild = filled & ~(np.abs(si) <= READING_LIMIT)
        suspect = wild | (filled & (readings < 0)) | (filled & (readings == 0) & after)
    problems: dict[int, dict] = {}
    for row, column in zip(*np.nonzero(suspect), strict=True):
        if row in problems:
            continue
        value = float(readings[row, column])
        if not abs(si[row, column]) <= READING_LIMIT:
            message = f"expected a reading finite in SI, found {value!r} {unit}"
            short = "not finite in SI"
        elif value < 0:
            message = f"expected {what} > 0, found {value:.6g} {unit}"
            short = "negative"
        else:
            message = (
                f"expected {what} > 0 once the canopy is seen (a zero only before "
                f"the film's first reading > 0), found 0 {unit}"
            )
            short = "zero after the canopy was first seen"
        problems[int(row)] = {"column": int(column), "message": message, "short": short}
    if readings.shape[1] > 1:
        problems.update(_spread_problems(readings, unit, set(problems)))
    return sorted(problems.items())


def _spread_problems(readings: np.ndarray, unit: str, bad: set[int]) -> dict[int, dict]:
    """The frames whose readings are too far apart (see :func:`bad_frames`)."""
    ok = np.array([k not in bad for k in range(readings.shape[0])])
    r = relative_spread(readings)
    r[~ok] = np.nan
    if not np.isfinite(r).any():
        return {}
    median = float(np.nanmedian(r))
    limit = max(SPREAD_FLOOR, SPREAD_FACTOR * median)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        means = np.nanmean(readings, axis=1)
    out = {}
    for row in np.flatnonzero(np.nan_to_num(r, nan=0.0) > limit):
        row = int(row)
        column = _farthest(readings, means, ok, row)
        cells = [f"{v:.6g} {unit}" for v in readings[row] if np.isfinite(v)]
        listed = ", ".join(cells[:-1]) + f" and {cells[-1]}"
        width = float(np.nanmax(readings[row]) - np.nanmin(readings[row]))
        out[row] = {
            "column": column,
            "short": (
                f"the readings differ by {100 * r[row]:.0f} % of their mean, beyond "
                f"{100 * limit:.0f} %"
            ),
            "message": (
                f"the readings {listed} differ by {width:.4g} {unit}, "
                f"{100 * r[row]:.0f} % of their mean: expected them within "
                f"{100 * limit:.0f} % of it (the larger of {100 * SPREAD_FLOOR:.0f} % "
                f"and {SPREAD_FACTOR:g} times the film's median spread, "
                f"{100 * median:.1f} %); {readings[row, column]:.6g} {unit} is the "
                "reading further from the neighbouring frames"
            ),
        }
    return out


def _farthest(readings, means, ok, row: int) -> int:
    """The reading of ``row`` furthest from the neighbouring good frames' mean."""
    near = [k for k in range(row - 2, row + 3) if k != row and 0 <= k < means.size]
    near = [k for k in near if ok[k] and np.isfinite(means[k])]
    values = readings[row]
    if near:
        reference = float(np.median(means[near]))
    else:
        reference = float(np.nanmedian(values))
    distance = np.where(np.isfinite(values), np.abs(values - reference), -np.inf)
    return int(np.argmax(distance))


def _frame_names(table: RawTable, by_fold) -> list[str]:
    """``frame 1020`` or ``time 0.07 s`` for each row, for messages."""
    time = next((by_fold[n] for n in TIME_NAMES if n in by_fold), None)
    if time is not None and time.numeric:
        unit = f" {time.unit}" if time.unit else ""
        return [f"time {v:g}{unit}" for v in time.values]
    frame = next((by_fold[n] for n in _FRAME_NAMES if n in by_fold), None)
    if frame is not None and frame.numeric:
        return [f"frame {v:g}" for v in frame.values]
    return [f"{table.row_word} {n}" for n in table.lines]


def _bad_frame_text(table, columns, names, unit, row: int, problem: dict) -> str:
    """One dropped frame, for the warning: ``frame 1020 (line 11, ...: why)``."""
    column = columns[problem["column"]]
    value = table.numbers(column)[row]
    return (
        f"{names[row]} ({table.row_word} {int(table.lines[row])}, '{column.name}' = "
        f"{value:.6g} {unit}: {problem['short']})"
    )


def _film_time(table, by_fold, frame_rate, frame_zero) -> np.ndarray:
    time = next((by_fold[n] for n in TIME_NAMES if n in by_fold), None)
    if time is not None:
        seconds = to_si(table.numbers(time), _unit(time, "time", table), "time")
        return increasing(seconds, table, time.name)
    frame = next((by_fold[n] for n in _FRAME_NAMES if n in by_fold), None)
    if frame is None:
        raise MissingFieldError(
            f"expected a 'time [unit]' or a 'frame' column, found columns {table.names()}",
            source=table.source,
            field="time",
        )
    if frame_rate is None:
        raise OptionsError(
            f"{table.source}: a film in frame numbers needs --frame-rate (frames per "
            "second)"
        )
    rate = parse_rate(frame_rate, "--frame-rate")
    frames = table.numbers(frame)
    return increasing((frames - float(frame_zero)) / rate, table, frame.name)


def film_filling_time(time: np.ndarray, area: np.ndarray) -> tuple[float, float, int]:
    """Filling time from the film: the first time the area reaches its plateau.

    The plateau is the median of the frames at or above :data:`PLATEAU_LEVEL` of the
    largest area, from the first of them on, and its noise the frames' robust
    standard deviation (1.4826 MAD); the filling time is the first time the area
    (linear between frames) reaches the plateau less :data:`PLATEAU_NOISE_FACTOR`
    noise deviations, so that a noisy film is not read late by a frame or two.

    Returns
    -------
    tuple
        ``(filling time [s, on the film's clock], plateau [m^2], frames in it)``.
    """
    high = np.flatnonzero(area >= PLATEAU_LEVEL * np.max(area))
    frames = area[high[0] :]
    plateau = float(np.median(frames))
    noise = 1.4826 * float(np.median(np.abs(frames - plateau)))
    level = plateau - PLATEAU_NOISE_FACTOR * noise
    k = int(np.argmax(area >= level))
    if k == 0:
        return float(time[0]), plateau, frames.size
    a0, a1 = area[k - 1], area[k]
    t = time[k - 1] + (level - a0) / (a1 - a0) * (time[k] - time[k - 1])
    return float(t), plateau, frames.size
