"""The lists of a reefed record's header: one item a stage, and the stage peaks.

Owns the stage keys (``reefing_ratio`` or ``reefing_line_length``,
``disreef_time``, ``reefed_full_open_area``, ``filling_time`` of a reefed record,
``max_force_1``...), their reading into :class:`~parashock.conditions.ReefedStage`
(:func:`reefing_from_fields`) and the stage peaks (:func:`stage_max_forces`); the
single quantities are :mod:`parashock.io.quantities`'.
"""

from __future__ import annotations

import math
import re

from parashock.conditions import ReefedStage
from parashock.exceptions import (
    ConditionsError,
    InputError,
    MissingFieldError,
    ValueRangeError,
)
from parashock.io.quantities import (
    CONFLICT_TOLERANCE,
    HARD_LIMITS,
    QUANTITY_FIELDS,
    area_ratio,
    read_force,
)
from parashock.units import parse_number_and_unit, split_number, to_si

__all__ = [
    "STAGE_FIELDS",
    "STAGE_LIST_FIELDS",
    "LIST_SEPARATOR",
    "REEFED_FULL_OPEN_AREA_FIELD",
    "field_kind",
    "stage_peak_index",
    "split_list",
    "read_quantity_list",
    "reefing_from_fields",
    "stage_max_forces",
]

STAGE_FIELDS: dict[str, str] = {
    "reefing_ratio": "dimensionless",
    "reefing_line_length": "length",
    "disreef_time": "time",
    "reefed_full_open_area": "area",
}

#: Keys whose value may be a list, one item a stage (``filling_time`` of a reefed
#: record: one a stage, the last stage's included).
STAGE_LIST_FIELDS = ("filling_time", *STAGE_FIELDS)

LIST_SEPARATOR = ","
"""Separator of a header's list (``disreef_time: 1.2 s, 2.4 s``)."""

REEFED_FULL_OPEN_AREA_FIELD = "reefed_full_open_area"

_STAGE_LIMITS = {
    "disreef_time": HARD_LIMITS["filling_time"],
    "reefing_line_length": HARD_LIMITS["nominal_diameter"],
}
"""Hard limits of the stages' lists, as :data:`HARD_LIMITS` (SI low, high, stated)."""

_STAGE_PEAK = re.compile(r"^max_force_([1-9][0-9]{0,3})$")


def stage_peak_index(key: str) -> int | None:
    """``k`` of a stage peak key ``max_force_k`` (1 for the first stage), else ``None``."""
    match = _STAGE_PEAK.match(key)
    return None if match is None else int(match.group(1))


def field_kind(key: str) -> str | None:
    """The kind of quantity of a header key or matrix column, ``None`` if none.

    The keys of :data:`QUANTITY_FIELDS`, of :data:`STAGE_FIELDS`, and the stage
    peaks ``max_force_1``, ``max_force_2``, ... (forces).
    """
    if key in QUANTITY_FIELDS:
        return QUANTITY_FIELDS[key]
    if key in STAGE_FIELDS:
        return STAGE_FIELDS[key]
    if stage_peak_index(key) is not None:
        return "force"
    return None


def split_list(text: str, key: str, *, source=None, line=None) -> list[str]:
    """The items of a comma list as written, stripped; an empty item is an error."""
    items = [item.strip() for item in text.split(LIST_SEPARATOR)]
    if any(not item for item in items):
        raise ValueRangeError(
            f"expected a comma list of values, one a stage (e.g. '1.2 s, 2.4 s'), "
            f"found '{text.strip()}' (an empty item)",
            field=key,
            source=source,
            line=line,
        )
    return items


def read_quantity_list(
    fields: dict[str, str],
    key: str,
    kind: str | None = None,
    *,
    source: str | None = None,
    lines: dict[str, int] | None = None,
) -> tuple[float, ...] | None:
    """Read a comma list of quantities to SI, or ``None`` when absent or empty.

    Each item carries its unit (``1.2 s, 2400 ms``), or the last item's unit holds
    for the items written without one (``1.2, 2.4 s``). Every item must be finite
    and positive.

    Parameters
    ----------
    fields : dict
        ``key -> text`` as written.
    key : str
        The key to read.
    kind : str, optional
        Kind of quantity of the items (default :func:`field_kind` of ``key``).
    source, lines : optional
        File and ``key -> line`` for errors.

    Returns
    -------
    tuple of float or None
        The items in SI, in order.
    """
    text = fields.get(key)
    if text is None or not text.strip():
        return None
    line = None if lines is None else lines.get(key)
    kind = kind or field_kind(key)
    where = {"field": key, "source": source, "line": line}
    items = split_list(text, key, source=source, line=line)
    last = split_number(items[-1])
    last_unit = last[1] if last else ""
    values = []
    for k, item in enumerate(items, start=1):
        parts = split_number(item)
        written = item if parts is None or parts[1] else f"{item} {last_unit}"
        stage = f" (item {k} of '{text.strip()}')" if len(items) > 1 else ""
        try:
            number, unit = parse_number_and_unit(written, kind, **where)
        except InputError as exc:
            raise type(exc)(exc.message + stage, **where) from None
        value = float(to_si(number, unit, kind))
        if not (math.isfinite(value) and value > 0):
            raise ValueRangeError(
                f"expected a positive finite value, found '{item}'{stage}", **where
            )
        limits = HARD_LIMITS.get(key) or _STAGE_LIMITS.get(key)
        if limits:
            low, high, stated = limits
            if not low <= value <= high:
                raise ValueRangeError(
                    f"expected {stated} (beyond, no physical case of the model), "
                    f"found '{item}'{stage}",
                    **where,
                )
        values.append(value)
    return tuple(values)


def _count_error(key, expected, found, items, source, lines, *, at_most=False):
    line = None if lines is None else lines.get(key)
    return ValueRangeError(
        f"expected {'at most ' if at_most else ''}{expected} value"
        f"{'' if expected == 1 else 's'} (one a {items}), found {found}",
        field=key,
        source=source,
        line=line,
    )


def reefing_from_fields(
    fields: dict[str, str],
    nominal_diameter: float,
    *,
    source: str | None = None,
    lines: dict[str, int] | None = None,
) -> tuple[tuple[ReefedStage, ...], tuple[float, ...]]:
    """The reefed stages a header states, and its filling time of each stage.

    Parameters
    ----------
    fields : dict
        ``key -> text`` as written: ``reefing_ratio`` (D_r/D0) or
        ``reefing_line_length`` (L_r = pi D_r, so tau_r = L_r / (pi D0)),
        ``disreef_time`` (after the snatch), optionally ``reefed_full_open_area``
        (as ``full_open_area``), each a comma list with one item a reefed stage;
        ``filling_time`` with one item a stage (the last, unreefed one included),
        each counted from its stage's start.
    nominal_diameter : float
        D0, for the reefing line length and the areas. [m]
    source, lines : optional
        File and ``key -> line`` for errors.

    Returns
    -------
    tuple
        ``(stages, filling_times)``: empty tuples for an unreefed header (whose
        ``filling_time`` is read as one value by :func:`read_quantity`).

    Raises
    ------
    ValueRangeError, UnitError, MissingFieldError
        A malformed item, a ratio outside (0, 1], disreef times that do not
        increase, lists whose counts do not agree.
    """

    def line_of(key):
        return None if lines is None else lines.get(key)

    def where(key):
        return {"field": key, "source": source, "line": line_of(key)}

    ratios = read_quantity_list(fields, "reefing_ratio", source=source, lines=lines)
    lengths = read_quantity_list(fields, "reefing_line_length", source=source, lines=lines)
    times = read_quantity_list(fields, "disreef_time", source=source, lines=lines)
    area_text = (fields.get(REEFED_FULL_OPEN_AREA_FIELD) or "").strip()
    if ratios is None and lengths is None:
        for key in ("disreef_time", REEFED_FULL_OPEN_AREA_FIELD):
            if (fields.get(key) or "").strip():
                raise MissingFieldError(
                    f"expected 'reefing_ratio' or 'reefing_line_length' with '{key}' "
                    "(one a reefed stage), found neither",
                    **where(key),
                )
        return (), ()
    if lengths is not None:
        from_lengths = tuple(length / (math.pi * nominal_diameter) for length in lengths)
        if ratios is None:
            ratios = from_lengths
            ratio_key = "reefing_line_length"
        else:
            if len(lengths) != len(ratios):
                raise _count_error(
                    "reefing_line_length", len(ratios), len(lengths),
                    "reefed stage, as in 'reefing_ratio'", source, lines,
                )  # fmt: skip
            for k, (a, b) in enumerate(zip(ratios, from_lengths, strict=True), start=1):
                if abs(a - b) > CONFLICT_TOLERANCE * abs(a):
                    raise ConditionsError(
                        f"expected 'reefing_line_length' / (pi D0) and 'reefing_ratio' to "
                        f"agree within {100 * CONFLICT_TOLERANCE:g} %, found {b:.6g} "
                        f"against {a:.6g} at stage {k} (give one of them)",
                        **where("reefing_line_length"),
                    )
            ratio_key = "reefing_ratio"
    else:
        ratio_key = "reefing_ratio"
    for k, ratio in enumerate(ratios, start=1):
        if not ratio <= 1:
            found = fields[ratio_key].strip()
            detail = (
                f" (tau_r = L_r / (pi D0) = {ratio:.4g}: a line longer than the skirt's "
                f"circumference pi D0 = {math.pi * nominal_diameter:.6g} m)"
                if ratio_key == "reefing_line_length"
                else ""
            )
            raise ValueRangeError(
                f"expected a reefing ratio D_r/D0 in (0, 1] at every stage, found "
                f"'{found}' (stage {k}){detail}",
                **where(ratio_key),
            )
    if any(b < a for a, b in zip(ratios, ratios[1:], strict=False)):
        raise ValueRangeError(
            f"expected reefing ratios that grow stage by stage, found "
            f"'{fields[ratio_key].strip()}'",
            **where(ratio_key),
        )
    if times is None:
        raise MissingFieldError(
            f"expected 'disreef_time' with '{ratio_key}' ({len(ratios)} value"
            f"{'' if len(ratios) == 1 else 's'}, one a reefed stage), found none",
            **where(ratio_key),
        )
    if len(times) != len(ratios):
        raise _count_error(
            "disreef_time", len(ratios), len(times),
            f"reefed stage, as in '{ratio_key}'", source, lines,
        )  # fmt: skip
    if any(b <= a for a, b in zip(times, times[1:], strict=False)):
        raise ValueRangeError(
            f"expected disreef times that increase stage by stage, found "
            f"'{fields['disreef_time'].strip()}'",
            **where("disreef_time"),
        )
    areas: list[float | None] = [None] * len(ratios)
    if area_text:
        key = REEFED_FULL_OPEN_AREA_FIELD
        items = split_list(area_text, key, source=source, line=line_of(key))
        if len(items) != len(ratios):
            raise _count_error(
                key, len(ratios), len(items), f"reefed stage, as in '{ratio_key}'",
                source, lines,
            )  # fmt: skip
        from parashock.physics.geometry import max_full_area_ratio

        top = max_full_area_ratio("ellipsoidal")
        areas = []
        for k, item in enumerate(items, start=1):
            ratio = area_ratio(item, nominal_diameter, where(key))
            if ratio > top:
                raise ValueRangeError(
                    f"expected Sp_r/S0 of at most {top:.3f} (the canopy model's cloth "
                    f"limit), found '{item}' ({ratio:.4g}, stage {k})",
                    **where(key),
                )
            areas.append(ratio)
    filling = read_quantity_list(fields, "filling_time", source=source, lines=lines)
    filling = filling or ()
    if len(filling) > len(ratios) + 1:
        raise _count_error(
            "filling_time", len(ratios) + 1, len(filling),
            f"stage: {len(ratios)} reefed and the last", source, lines, at_most=True,
        )  # fmt: skip
    try:
        stages = tuple(
            ReefedStage(r, t, a) for r, t, a in zip(ratios, times, areas, strict=True)
        )
    except ConditionsError as exc:  # pragma: no cover - checked above
        raise ConditionsError(exc.message, **where(exc.field or ratio_key)) from None
    return stages, filling


def stage_max_forces(
    fields: dict[str, str],
    stage_count: int,
    *,
    source: str | None = None,
    lines: dict[str, int] | None = None,
) -> tuple[float, ...]:
    """The stage peaks ``max_force_1``, ``max_force_2``, ... in SI, in stage order.

    The tuple runs to the highest stage given; a stage between without its peak
    is NaN. At most ``stage_count`` peaks (one a stage). [N]
    """
    given = {}
    for key, text in fields.items():
        k = stage_peak_index(key)
        if k is None or not (text or "").strip():
            continue
        if k > stage_count:
            line = None if lines is None else lines.get(key)
            stages = (
                "an unreefed record has one stage"
                if stage_count == 1
                else f"{stage_count - 1} reefed stages and the last"
            )
            raise ValueRangeError(
                f"expected stage peaks max_force_1 to max_force_{stage_count} "
                f"({stages}), found '{key}'",
                field=key,
                source=source,
                line=line,
            )
        given[k] = read_force(fields, key, source, lines)
    if not given:
        return ()
    return tuple(given.get(k, math.nan) for k in range(1, max(given) + 1))
