"""Film tables: projected area (or diameters) read frame by frame.

A film table has ``time`` (on the log's clock) or ``frame`` (with the frame rate
and the frame at which the log's clock reads 0), and ``projected_area`` or
``projected_diameter``. Several diameter columns (``projected_diameter_1``,
``_2``...: readings across different axes of the canopy) are averaged per frame and
their spread (largest minus smallest reading) is kept.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from parashock.exceptions import MissingFieldError, OptionsError, UnitError, ValueRangeError
from parashock.ingest.clocktext import increasing
from parashock.ingest.logs import RawTable, fold_name, read_log
from parashock.ingest.timebase import TIME_NAMES, parse_rate
from parashock.units import parse_unit, to_si

__all__ = [
    "Film",
    "read_film",
    "film_filling_time",
    "PLATEAU_LEVEL",
    "PLATEAU_NOISE_FACTOR",
]

_FRAME_NAMES = ("frame", "frames", "frameno", "framenumber", "frame#", "framenr")
_AREA_NAMES = ("projectedarea", "area", "sp")
_DIAMETER = re.compile(r"^(?:projected)?(?:diameter|dp)(\d*)$")

PLATEAU_LEVEL = 0.9
"""The full-open plateau: the median of the frames at or above this fraction of the
film's largest area, from the first of them on. [-]"""

PLATEAU_NOISE_FACTOR = 2.0
"""The fill ends where the area first comes within this many noise deviations of the
plateau (exactly at the plateau on a noise-free film). [-]"""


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
    """

    time: np.ndarray
    values: np.ndarray
    column: str
    unit: str
    spread: np.ndarray | None
    readings: int
    source: str
    lines: np.ndarray

    def area_si(self) -> np.ndarray:
        """Projected area of each frame. [m^2]"""
        if self.column == "projected_area":
            return to_si(self.values, self.unit, "area")
        return np.pi * to_si(self.values, self.unit, "length") ** 2 / 4


def _unit(column, kind, table: RawTable) -> str:
    if column.unit is None:
        raise UnitError(
            f"expected a unit in the header ('{column.name} [unit]'), found none",
            source=table.source,
            field=column.name,
        )
    return parse_unit(column.unit, kind, field=column.name, source=table.source)


def read_film(path, *, frame_rate=None, frame_zero: float = 0.0) -> Film:
    """Read a film table.

    Parameters
    ----------
    path : str or pathlib.Path
        Delimited text or ``.xlsx``.
    frame_rate : str or float, optional
        Frames per second (``"64 fps"``), needed with a ``frame`` column.
    frame_zero : float, optional
        The frame at which the log's clock reads 0.

    Returns
    -------
    Film
    """
    table = read_log(Path(path))
    by_fold = {fold_name(name): c for name, c in table.columns.items()}
    time = _film_time(table, by_fold, frame_rate, frame_zero)
    area = next((by_fold[n] for n in _AREA_NAMES if n in by_fold), None)
    diameters = [c for n, c in by_fold.items() if _DIAMETER.match(n)]
    if area is not None:
        unit = _unit(area, "area", table)
        values = table.numbers(area)
        kind, spread, readings = "projected_area", None, 1
    elif diameters:
        units = {_unit(c, "length", table) for c in diameters}
        if len(units) > 1:
            raise UnitError(
                f"expected one unit for the diameter readings, found {sorted(units)}",
                source=table.source,
                field=diameters[0].name,
            )
        unit = units.pop()
        readings_array = np.column_stack([table.numbers(c) for c in diameters])
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a frame with no reading
            values = np.nanmean(readings_array, axis=1)
            spread = (
                np.nanmax(readings_array, axis=1) - np.nanmin(readings_array, axis=1)
                if len(diameters) > 1
                else None
            )
        kind, readings = "projected_diameter", len(diameters)
    else:
        raise MissingFieldError(
            "expected a 'projected_area' or 'projected_diameter' column (or numbered "
            f"diameter readings), found columns {table.names()}",
            source=table.source,
            field="projected_area",
        )
    keep = np.isfinite(values)
    with np.errstate(over="ignore", invalid="ignore"):
        si = (
            to_si(values, unit, "area")
            if kind == "projected_area"
            else np.pi * to_si(values, unit, "length") ** 2 / 4
        )
    wild = keep & ~(np.abs(si) <= 1e10)  # the records' limit, m^2
    if wild.any():
        k = int(np.argmax(wild))
        raise ValueRangeError(
            f"expected a reading finite in SI, found {values[k]!r} {unit}",
            source=table.source,
            line=int(table.lines[k]),
            field=kind,
        )
    return Film(
        time[keep],
        values[keep],
        kind,
        unit,
        None if spread is None else spread[keep],
        readings,
        table.source,
        table.lines[keep],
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
