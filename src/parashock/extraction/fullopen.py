"""The full-open projected area a test's film measures (Sp_max).

The canopy model normalises the area by its full-open value Sp_max, and the forward
model's drag C_Dp Sp_max scales with it. Solid flat circular canopies reach
0.36-0.48 S0 depending on porosity, line length and loading, so the toolkit takes
each test's own: the plateau its film shows once the fill is over.

Order of precedence: the record header's ``full_open_area`` (a ratio of S0 or an
area), else the film plateau (:func:`plateau_area`), else the canopy model's
0.420 S0.

Reading a record computes none of this: :func:`with_full_open_area` is the one step
every consumer of records (extraction, validation, intervals, the command line)
takes, and it returns a new record with the measured Sp_max in its conditions.
"""

from __future__ import annotations

import numpy as np

from parashock.io.fields import warn_full_open_area

__all__ = [
    "plateau_area",
    "full_open_area_ratio",
    "with_full_open_area",
    "PLATEAU_MIN_FRAMES",
    "PLATEAU_OUTLIER",
    "SOURCES",
]

PLATEAU_MIN_FRAMES = 3
"""Fewest film frames at T >= 1 that make a measured plateau; fewer and the canopy
model's Sp_max is taken. [-]"""

PLATEAU_OUTLIER = 3.0
"""Frames farther than this many robust standard deviations (1.4826 MAD) from the
plateau's median are left out of its mean (a frame read across a canopy that
swings, a blurred frame). [-]"""

SOURCES = ("header", "film", "model")
"""Where a test's Sp_max came from."""


def plateau_area(T, projected_area) -> tuple[float, int]:
    """Robust mean of the area samples at T >= 1: the full-open plateau.

    Parameters
    ----------
    T : array_like
        Dimensionless times of the film frames. [-]
    projected_area : array_like
        Their projected areas. [m^2]

    Returns
    -------
    tuple
        ``(Sp_max [m^2], frames used)``; ``(nan, 0)`` with fewer than
        :data:`PLATEAU_MIN_FRAMES` frames at T >= 1.
    """
    T = np.asarray(T, dtype=float)
    sp = np.asarray(projected_area, dtype=float)
    values = sp[(T >= 1.0) & np.isfinite(sp)]
    if values.size < PLATEAU_MIN_FRAMES:
        return float("nan"), 0
    median = float(np.median(values))
    spread = 1.4826 * float(np.median(np.abs(values - median)))
    if spread > 0:
        values = values[np.abs(values - median) <= PLATEAU_OUTLIER * spread]
    return float(np.mean(values)), int(values.size)


def full_open_area_ratio(record) -> tuple[float | None, str]:
    """A record's Sp_max / S0 and where it came from.

    Parameters
    ----------
    record : TestRecord
        A test record.

    Returns
    -------
    tuple
        ``(ratio, source)``: the header's value (``"header"``); the film plateau
        (``"film"``, the record has a filling time and at least
        :data:`PLATEAU_MIN_FRAMES` frames at T >= 1); else ``(None, "model")``,
        the canopy model's value.
    """
    c = record.conditions
    if (
        "full_open_area" in record.header
        and (record.header["full_open_area"] or "").strip()
    ):
        return c.full_open_area_ratio, "header"
    if c.filling_time is None or not record.has_area:
        return None, "model"
    t, sp = record.area_trace()
    area, frames = plateau_area(t / c.filling_time, sp)
    if not frames:
        return None, "model"
    return area / c.nominal_area, "film"


def with_full_open_area(record):
    """The record with its measured full-open area in its conditions.

    The step every consumer of a record takes before the method uses its
    conditions (:func:`full_open_area_ratio`'s order of precedence). A measured
    Sp_max/S0 outside the plausible range warns
    (:class:`~parashock.exceptions.PlausibilityWarning`), naming the test.

    Parameters
    ----------
    record : TestRecord
        A record as read.

    Returns
    -------
    TestRecord
        ``record`` itself when the step has run on it already (its
        ``full_open_area_source`` is set); else a copy with
        ``full_open_area_source`` set and, for ``"film"``, the plateau's
        Sp_max / S0 as ``conditions.full_open_area_ratio``. The data are shared,
        not copied.
    """
    if record.full_open_area_source is not None:
        return record
    ratio, source = full_open_area_ratio(record)
    if source != "film":
        return record.replace(full_open_area_source=source)
    warn_full_open_area(ratio, f"record '{record.test_id}' ({record.source}), film")
    return record.replace(
        conditions=record.conditions.replace(full_open_area_ratio=ratio),
        full_open_area_source=source,
    )


def with_full_open_areas(records) -> list:
    """:func:`with_full_open_area` of every record (peak-only rows pass as they are)."""
    return [with_full_open_area(r) for r in records]
