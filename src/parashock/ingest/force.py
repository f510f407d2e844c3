"""The riser force of a log: a load cell's column, or an accelerometer's axes.

Owns the force column found by name (or given), a load cell's readings in their unit
(or times a scale), the acceleration column(s) in m/s^2, and the riser force along
the flight path computed from a specific force or a measured dv/dt, less the load's
own drag.
"""

from __future__ import annotations

import math

import numpy as np

from parashock.exceptions import InputError, OptionsError, UnitError, ValueRangeError
from parashock.ingest.choices import ACCELERATION_KINDS
from parashock.ingest.logs import RawTable
from parashock.units import (
    STANDARD_GRAVITY,
    parse_number_and_unit,
    parse_unit,
    unit_in_words,
)

__all__ = [
    "ACCELERATION_KINDS",
    "ACCELERATION_LIMIT",
    "ACCELERATION_UNITS",
    "find_force_column",
    "measured_force",
    "acceleration_axes",
    "combined_acceleration",
    "riser_force",
]

ACCELERATION_LIMIT = 1e5
"""The largest acceleration a log may read: beyond, no accelerometer on a load. [g]"""

#: Units of acceleration a log may give, to m/s^2 (``g`` is standard gravity here,
#: never the gram).
ACCELERATION_UNITS = {
    "g": STANDARD_GRAVITY,
    "g0": STANDARD_GRAVITY,
    "gee": STANDARD_GRAVITY,
    "g_n": STANDARD_GRAVITY,
    "m/s^2": 1.0,
    "m/s2": 1.0,
    "m/s**2": 1.0,
    "ft/s^2": 0.3048,
    "ft/s2": 0.3048,
    "ft/s**2": 0.3048,
}

_FORCE_NAMES = ("force", "riserforce", "load", "loadcell", "tension", "f")
_FORCE_WORDS = ("force", "load", "tension", "riser", "kraft", "zug")
_COUNT_UNITS = {"counts", "count", "cnt", "adc", "raw", "v", "mv"}


def find_force_column(table: RawTable, name: str | None):
    """The force column: ``name``, or the one column whose name says force."""
    if name is not None:
        return table.column(name, "--force-column")
    from parashock.ingest.logs import fold_name

    found = [
        c for n, c in table.columns.items() if fold_name(n.split("/")[-1]) in _FORCE_NAMES
    ]
    if not found:  # a force word inside a longer name: 'Riser load', 'Zugkraft'
        found = [
            c
            for n, c in table.columns.items()
            if any(w in fold_name(n.split("/")[-1]) for w in _FORCE_WORDS)
            and "payload" not in fold_name(n)
        ]
    if len(found) != 1:
        which = (
            "found " + ", ".join(f"'{c.name}'" for c in found) + ": take one with "
            "--force-column"
            if found
            else f"found none among {table.names()}: give --force-column or "
            "--acceleration-column (for an accelerometer's ax, ay, az)"
        )
        raise InputError(
            f"expected one force column (a name holding force, load, riser, tension "
            f"or Kraft), {which}",
            source=table.source,
            field="force",
        )
    return found[0]


def measured_force(table, column, force_unit, force_scale) -> tuple[np.ndarray, str]:
    """A force column in its unit (or readings times a scale) -> (values, unit)."""
    values = table.numbers(column)
    unit = column.unit
    if force_scale is not None:
        number, scale_unit = parse_number_and_unit(
            str(force_scale), "force", field="--force-scale"
        )
        with np.errstate(over="ignore", invalid="ignore"):
            scaled = values * number
        if not np.isfinite(scaled[np.isfinite(values)]).all():
            raise OptionsError(
                f"--force-scale {force_scale}: the readings of '{column.name}' times it "
                f"overflow in {table.source}"
            )
        return scaled, scale_unit
    if unit is not None and unit.strip().lower() in _COUNT_UNITS:
        raise UnitError(
            f"expected a force unit, found '{unit}': give --force-scale (force per "
            "reading, '0.0125 lbf')",
            source=table.source,
            field=column.name,
        )
    if force_unit is not None:
        given = parse_unit(str(force_unit), "force", field="--force-unit")
        if unit is not None and unit != given:
            raise OptionsError(
                f"--force-unit {given} conflicts with the unit '{unit}' of column "
                f"'{column.name}' in {table.source}"
            )
        unit = given
    if unit is None:
        raise UnitError(
            "expected a unit for the force ('force [lbf]' or --force-unit), found none",
            source=table.source,
            field=column.name,
        )
    try:
        unit = parse_unit(unit, "force", field=column.name, source=table.source)
    except InputError:
        where = column.unit_source if column.unit == unit else "--force-unit"
        raise UnitError(
            f"expected a force unit (lbf, N, kN...), found '{unit}' "
            f"({unit_in_words(unit)}; from the {where})",
            source=table.source,
            field=column.name,
        ) from None
    return values, unit


def acceleration_axes(
    table: RawTable, spec: str, unit_option
) -> tuple[list[np.ndarray], list, float]:
    """The acceleration column(s) named by ``spec``, each in m/s^2.

    ``spec``: one column (``ax``), one with its sign flipped (``-ax``), or several
    (``ax,ay,az``). Returns ``(axes, columns, sign)``.
    """
    names = [n.strip() for n in str(spec).split(",") if n.strip()]
    if not names:
        raise OptionsError(f"--acceleration-column: expected a column name, found '{spec}'")
    sign = 1.0
    if len(names) == 1 and names[0].startswith("-"):
        sign, names = -1.0, [names[0][1:]]
    columns = [table.column(n, "--acceleration-column") for n in names]
    axes = []
    for column in columns:
        unit = column.unit or unit_option
        if unit is None:
            raise UnitError(
                "expected an acceleration unit (g, m/s^2, ft/s^2) in the header or "
                "--acceleration-unit, found none",
                source=table.source,
                field=column.name,
            )
        key = unit.strip().replace(" ", "")
        if key not in ACCELERATION_UNITS:
            raise UnitError(
                f"expected an acceleration unit (g, m/s^2, ft/s^2), found '{unit}' "
                f"(from the {column.unit_source})",
                source=table.source,
                field=column.name,
            )
        with np.errstate(over="ignore", invalid="ignore"):
            values = table.numbers(column) * ACCELERATION_UNITS[key]
        wild = np.abs(values) > ACCELERATION_LIMIT * STANDARD_GRAVITY
        if wild.any():
            k = int(np.argmax(wild))
            raise ValueRangeError(
                f"expected an acceleration within +-{ACCELERATION_LIMIT:g} g, found "
                f"{table.numbers(column)[k]!r} {unit}",
                source=table.source,
                line=int(table.lines[k]),
                field=column.name,
            )
        axes.append(values)
    return axes, columns, sign


def combined_acceleration(axes, sign, kind: str = "specific-force") -> np.ndarray:
    """One signed axis, or the magnitude of several. [m/s^2]

    For a ``kinematic`` log the magnitude of several axes is a deceleration (the
    load slows down while the canopy opens): it comes back negative.
    """
    if len(axes) == 1:
        return sign * axes[0]
    magnitude = np.sqrt(np.sum(np.square(axes), axis=0))
    return -magnitude if kind == "kinematic" else magnitude


def riser_force(reading, kind, conditions, time=None, zero=None) -> np.ndarray:
    """The riser force from an acceleration log, along the flight path. [N]

    - ``specific-force`` (what an accelerometer reads): ``F = m_l abs(f) - q S_load``;
      the riser force and the load's drag are what the sensor feels, gravity is not
      (1 g hanging still, about 0 g in free fall), so the force does not depend on
      the trajectory angle.
    - ``kinematic`` (a measured dv/dt, from tracking or differentiation):
      ``F = m_l (g cos(theta) - a) - q S_load`` (Eq. 2 solved for the force).

    ``reading`` is the combined acceleration (:func:`combined_acceleration`): for
    ``kinematic`` the magnitude of several axes is taken as a deceleration. The load's
    drag needs its speed: v_s at the snatch (row ``zero``) plus the integral of dv/dt
    from there (trapezoids; dv/dt = g cos(theta) - abs(f) for a specific force);
    without ``zero`` or a ``load_drag_area`` it is left out.
    """
    m = conditions.suspended_mass
    g_cos = STANDARD_GRAVITY * math.cos(conditions.trajectory_angle)
    if kind == "specific-force":
        force = m * reading
        dv_dt = g_cos - reading
    else:
        force = m * (g_cos - reading)
        dv_dt = reading
    if conditions.load_drag_area and zero is not None:
        steps = np.diff(time) * 0.5 * (dv_dt[1:] + dv_dt[:-1])
        v = np.r_[0.0, np.cumsum(steps)]
        v = conditions.snatch_velocity + v - v[zero]
        force = force - 0.5 * conditions.air_density * v * v * conditions.load_drag_area
    return force
