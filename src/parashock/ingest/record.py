"""One test's raw files to a record v1: an opening of its log, its film, its sheet.

Owns :func:`import_test` and :func:`import_events` (one record per opening of a
whole-flight log) and what they decide on the way (:class:`ImportResult`): the
opening chosen, the clock shifted to its snatch-force peak (or line stretch, or
kept), pre-trigger rows dropped and counted, the offset removed on request, the
film's frames on the same clock, the filling time from the sheet or the film, and
the header keys that say how the record was made.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from parashock.exceptions import DataWarning, EventChoiceError, OptionsError, TableError
from parashock.ingest.choices import TIME_ZEROS
from parashock.ingest.events import MAX_FILLING_TIMES, SETTLE_TOLERANCE, Event
from parashock.ingest.film import Film, film_filling_time, read_film
from parashock.ingest.force import riser_force
from parashock.ingest.scan import SCAN_OPTIONS, FlightLog, no_opening_error, scan, tared
from parashock.ingest.sheet import header_and_conditions
from parashock.ingest.timebase import LINE_STRETCH_LEVEL
from parashock.io.record_write import make_record
from parashock.records import TestRecord
from parashock.units import STANDARD_GRAVITY, from_si, to_si

__all__ = ["TIME_ZEROS", "ImportResult", "import_test", "import_events"]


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
        ``"sheet"``, ``"option"`` (given as a header key option, not on the sheet),
        ``"film"`` or ``"none"``.
    notices : list of str
        What the user should know (a force-only record, the clock taken, say).
    event : Event or None
        The opening the record holds.
    log : FlightLog or None
        The whole log as scanned (for :func:`~parashock.plots.log_plots.plot_log`).
    snatch_force : float or None
        The snatch-force peak, as the record holds it (tared when asked). [N]
    snatch_time : float or None
        Its time on the record's clock (0 when t = 0 is the snatch). [s]
    peak_force : float or None
        The opening-force peak: the record's largest force
        (:attr:`~parashock.records.TestRecord.max_force`, what ``validate``
        compares). [N]
    peak_time : float or None
        Its time on the record's clock. [s]
    filling_time : float or None
        The record's filling time (``None`` for a force-only record). [s]
    dropped_frames : list of str
        The film's bad frames dropped by ``skip_bad_frames``
        (:attr:`~parashock.ingest.film.Film.dropped`).
    """

    record: TestRecord
    time_zero: float
    pre_trigger_rows: int
    tare_offset: float | None
    filling_time_source: str
    notices: list[str] = field(default_factory=list)
    event: Event | None = None
    log: FlightLog | None = None
    snatch_force: float | None = None
    snatch_time: float | None = None
    peak_force: float | None = None
    peak_time: float | None = None
    filling_time: float | None = None
    dropped_frames: list[str] = field(default_factory=list)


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
    skip_bad_frames: bool = False,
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
    skip_bad_frames : bool, optional
        Drop the film's bad frames (:func:`~parashock.ingest.film.bad_frames`) with
        one warning that names each, rather than refuse the film; the record's
        header key ``dropped_frames`` lists them.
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
    header, conditions_obj = header_and_conditions(conditions, fields)
    settings = {k: v for k, v in locals().items() if k in SCAN_OPTIONS}
    log = scan(force, conditions_obj, **settings)
    chosen = _choose(log, event)
    result = _event_record(
        log, chosen, header, conditions_obj, film, frame_rate, frame_zero, time_zero,
        tare, str(force), suffix=None, skip_bad_frames=skip_bad_frames,
    )  # fmt: skip
    if result.filling_time_source == "sheet" and _from_option(conditions, fields):
        result.filling_time_source = "option"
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
    header, conditions_obj = header_and_conditions(conditions, fields)
    settings = {k: v for k, v in options.items() if k in SCAN_OPTIONS and v is not None}
    log = scan(force, conditions_obj, **settings)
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


def _from_option(conditions, fields) -> bool:
    """Whether the filling time came from an option, the sheet having none."""
    if not (fields or {}).get("filling_time"):
        return False
    if conditions is None:
        return True
    if isinstance(conditions, dict):
        return not str(conditions.get("filling_time", "")).strip()
    from parashock.ingest.sheet import read_test_sheet

    return not read_test_sheet(conditions)[0].get("filling_time", "").strip()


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
    time_zero, tare, source, suffix, skip_bad_frames=False,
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
        newton, offset, tare_note = tared(log, e)
    if log.kind != "force" and conditions.load_drag_area:
        reading = newton / conditions.suspended_mass
        if log.kind == "kinematic":
            reading = STANDARD_GRAVITY * math.cos(conditions.trajectory_angle) - reading
        newton = riser_force(reading, log.kind, conditions, time, e.snatch)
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
    columns, header, tf_source, dropped = _with_film(
        header, film, frame_rate, frame_zero, t0, time, t_record, f_record, unit,
        skip_bad_frames,
    )  # fmt: skip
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
    result = ImportResult(record, t0, zero - e.start, offset, tf_source, notices, e, log)
    result.dropped_frames = dropped
    return _with_peaks(result, t_record, f_record, e.snatch - zero, unit)


def _with_peaks(result: ImportResult, t, values, snatch: int, unit: str) -> ImportResult:
    """The result with the snatch and opening-force peaks and the filling time.

    ``t``, ``values``: the record's times [s] and forces (in ``unit``); ``snatch``:
    the row of the snatch-force peak among them.
    """
    force = to_si(np.asarray(values, dtype=float), unit, "force")
    if 0 <= snatch < force.size:
        result.snatch_force = float(force[snatch])
        result.snatch_time = float(t[snatch])
    record = result.record
    if record.has_force:
        result.peak_force = record.max_force
        result.peak_time = record.peak_time
    result.filling_time = record.conditions.filling_time
    return result


def _record_force_unit(header) -> str:
    weight = header.get("suspended_weight") or header.get("suspended_mass") or ""
    return "N" if re.search(r"\b(N|kN|kg|g)\b", weight) else "lbf"


def _with_film(
    header, film_path, frame_rate, frame_zero, t0, time, t_record, f_record, unit,
    skip_bad_frames=False,
):  # fmt: skip
    """The record's columns, header, filling time's source and dropped film frames.

    The film's frames go on the log's rows or on rows of their own; the filling
    time comes from the film when the sheet has none.
    """
    header = dict(header)
    digits = _resolution(t_record)
    columns = {"time": ("s", np.round(t_record, digits)), "force": (unit, f_record)}
    tf_source = "sheet" if header.get("filling_time", "").strip() else "none"
    if film_path is None:
        return columns, header, tf_source, []
    film = read_film(
        film_path,
        frame_rate=frame_rate,
        frame_zero=frame_zero,
        skip_bad_frames=skip_bad_frames,
    )
    if film.dropped:
        listed = "; ".join(film.dropped)
        header["dropped_frames"] = f"{len(film.dropped)} (--skip-bad-frames): {listed}"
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
    return columns, header, tf_source, list(film.dropped)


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
