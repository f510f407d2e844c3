"""Records made from forward solutions: sampling, and (later) measurement realism.

:func:`record_from_result` samples a forward solution the way a test samples a real
canopy: the riser force at the load cell's rate and the projected area at the
film's frames, written as a ``# parashock record v1`` record.
"""

from __future__ import annotations

import math

import numpy as np

from parashock.io.records import TestRecord, make_record
from parashock.units import IMPERIAL, SI, from_si

__all__ = ["record_header", "record_from_result"]


def _q(value_si: float, kind: str, units: str) -> str:
    table = IMPERIAL if units == "imperial" else SI
    unit = table[kind]
    return f"{float(from_si(value_si, unit, kind))!r} {unit}".strip()


def record_header(
    conditions,
    test_id: str,
    *,
    filling_time: float | None = None,
    units: str = "imperial",
    extra: dict[str, str] | None = None,
) -> dict[str, str]:
    """Header fields of a record for a case, every quantity with its unit.

    Parameters
    ----------
    conditions : Conditions
        The case.
    test_id : str
        The test's id.
    filling_time : float, optional
        The filling time to record (default the conditions'). [s]
    units : {"imperial", "si"}, optional
        Units to write.
    extra : dict, optional
        Further header keys (``parachute``, ``source``, ``notes``...), written first.

    Returns
    -------
    dict of str to str
    """
    c = conditions
    header = {"test_id": test_id, **(extra or {})}
    header["nominal_diameter"] = _q(c.nominal_diameter, "length", units)
    if c.suspension_line_length is not None:
        header["suspension_line_length"] = _q(c.suspension_line_length, "length", units)
    header["suspended_weight"] = _q(c.suspended_weight, "force", units)
    if c.parachute_mass:
        from parashock.units import STANDARD_GRAVITY

        header["parachute_weight"] = _q(c.parachute_mass * STANDARD_GRAVITY, "force", units)
    header["snatch_velocity"] = _q(c.snatch_velocity, "velocity", units)
    if c.altitude is not None:
        header["altitude"] = _q(c.altitude, "length", units)
    else:
        header["air_density"] = _q(c.air_density, "density", units)
    tf = c.filling_time if filling_time is None else filling_time
    if tf is not None:
        header["filling_time"] = _q(tf, "time", units)
    header["trajectory_angle"] = f"{math.degrees(c.trajectory_angle)!r} deg"
    if c.trajectory != "free":
        header["trajectory"] = c.trajectory
    if c.load_drag_area:
        header["load_drag_area"] = _q(c.load_drag_area, "area", units)
    if c.drag_coefficient != 1.786:
        header["drag_coefficient"] = repr(c.drag_coefficient)
    return header


def record_from_result(
    result,
    test_id: str,
    *,
    film_every: int = 10,
    units: str = "imperial",
    filling_time: float | None = None,
    extra: dict[str, str] | None = None,
) -> TestRecord:
    """A noise-free record of a forward solution's history.

    The force column is the history's force at every history time; the projected
    area is given at every ``film_every``-th time only (empty cells between).

    Parameters
    ----------
    result : ForwardResult
        A forward solution (its history times become the record's times).
    test_id : str
        The record's test id.
    film_every : int, optional
        One area sample per this many force samples.
    units : {"imperial", "si"}, optional
        Units of the record.
    filling_time : float, optional
        Filling time to record (default the solution's). [s]
    extra : dict, optional
        Further header keys.

    Returns
    -------
    TestRecord
    """
    h = result.history
    table = IMPERIAL if units == "imperial" else SI
    t = h["t"].to_numpy()
    force = from_si(h["force"].to_numpy(), table["force"], "force")
    area = from_si(h["projected_area"].to_numpy(), table["area"], "area").copy()
    film = np.zeros(t.size, dtype=bool)
    film[::film_every] = True
    area[~film] = np.nan
    tf = result.filling_time if filling_time is None else filling_time
    header = record_header(
        result.conditions, test_id, filling_time=tf, units=units, extra=extra
    )
    columns = {
        "time": ("s", t),
        "force": (table["force"], force),
        "projected_area": (table["area"], area),
    }
    return make_record(header, columns, source=test_id)
