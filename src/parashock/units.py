"""Units at the I/O boundary (pint); SI floats everywhere inside.

A quantity in a file is a number followed by a unit in any spelling pint parses
(``28 ft``, ``439 lbf``, ``225 ft/s``, ``225 fps``). In a weight or force field a
mass unit of pounds (``lb``) is read as pound-force, as test reports write it.
"""

from __future__ import annotations

import logging
import math
import re
from functools import lru_cache

import numpy as np
import pint

from parashock.exceptions import OptionsError, UnitError, ValueRangeError

__all__ = [
    "ureg",
    "STANDARD_GRAVITY",
    "DIMENSIONS",
    "parse_number_and_unit",
    "parse_unit",
    "parse_units",
    "UnitTextTooLong",
    "WANTED_UNITS",
    "DIMENSION_WORDS",
    "dimension_in_words",
    "unit_in_words",
    "to_si",
    "from_si",
    "si_factor",
    "format_quantity",
    "IMPERIAL",
    "SI",
    "unit_table",
    "FOOT",
    "POUND_FORCE",
]

ureg = pint.UnitRegistry()


def _define_units() -> None:
    """The package's own spellings, defined on :data:`ureg`.

    ``fps`` and ``fpm`` are feet per second and per minute (pint has ``fps`` as
    ``foot_per_second`` already: redefined to the same); ``Nm`` (``kNm``) is the
    newton-metre, as test logs write a torque or moment (pint's own ``Nm`` is the
    textile "metric number", a yarn count in km/kg, which no log means). pint logs
    each redefinition; kept quiet here.
    """
    log = logging.getLogger("pint.util")
    disabled, log.disabled = log.disabled, True
    try:
        ureg.define("fps = foot / second")
        ureg.define("fpm = foot / minute")
        ureg.define("Nm = newton * meter")
    finally:
        log.disabled = disabled


_define_units()

STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity. [m/s^2]"""

FOOT = 0.3048
"""The international foot (exact). [m]"""

POUND_FORCE = 4.4482216152605
"""The pound-force, 0.45359237 kg times standard gravity (exact). [N]"""

#: The dimension of each kind of quantity, as pint writes it, with its SI unit.
DIMENSIONS: dict[str, tuple[str, str]] = {
    "length": ("[length]", "m"),
    "area": ("[length] ** 2", "m**2"),
    "volume": ("[length] ** 3", "m**3"),
    "force": ("[length] * [mass] / [time] ** 2", "N"),
    "mass": ("[mass]", "kg"),
    "velocity": ("[length] / [time]", "m/s"),
    "density": ("[mass] / [length] ** 3", "kg/m**3"),
    "time": ("[time]", "s"),
    "angle": ("dimensionless", "rad"),
    "dimensionless": ("dimensionless", ""),
}

WANTED_UNITS = {
    "length": "a length unit (ft, m, in...)",
    "area": "an area unit (ft^2, m^2...)",
    "volume": "a volume unit (ft^3, m^3...)",
    "force": "a force unit (lbf, N...)",
    "mass": "a mass unit (kg, lb, slug...)",
    "velocity": "a velocity unit (ft/s, m/s, fps...)",
    "density": "a density unit (slug/ft^3, kg/m^3...)",
    "time": "a time unit (s, ms...)",
    "angle": "an angle unit (deg, rad)",
    "dimensionless": "a plain number (no unit)",
}
"""How a message names the unit each kind of quantity expects."""


DIMENSION_WORDS: dict[str, str] = {
    "m": "a length",
    "m**2": "an area",
    "m**3": "a volume",
    "kg": "a mass",
    "s": "a time",
    "N": "a force",
    "m/s": "a velocity",
    "kg/m**3": "a density",
    "dimensionless": "no dimension",
    "m/s**2": "an acceleration, length / time^2",
    "Pa": "a pressure or stress, force / area",
    "J": "an energy or torque, force x length",
    "W": "a power, energy / time",
    "N*s": "an impulse or momentum, force x time",
    "Hz": "a frequency or rate, 1 / time",
    "N/m": "a force per length or stiffness, force / length",
    "kg/s": "a mass flow, mass / time",
    "m**3/s": "a volume flow, volume / time",
    "m**2/s": "a kinematic viscosity, area / time",
    "Pa*s": "a dynamic viscosity, pressure x time",
    "kg*m**2": "a moment of inertia, mass x length^2",
    "K": "a temperature",
    "A": "an electric current",
    "V": "a voltage",
    "ohm": "an electric resistance",
    "mol": "an amount of substance",
}
"""How a message names the dimension of a unit, by an SI unit of that dimension: the
kind of quantity, and for those parashock has no kind of, what they are made of
(``kNm``: an energy or torque, force x length). Other dimensions are spelt out from
the base dimensions (:func:`dimension_in_words`)."""

_BASE_ORDER = (
    "length",
    "mass",
    "time",
    "temperature",
    "current",
    "substance",
    "luminosity",
)


@lru_cache(maxsize=1)
def _words_by_dimension() -> dict[frozenset, str]:
    return {
        frozenset(dict(ureg.parse_units(unit).dimensionality).items()): words
        for unit, words in DIMENSION_WORDS.items()
    }


def dimension_in_words(dimensionality) -> str:
    """A pint dimensionality in words, as a message names it.

    Parameters
    ----------
    dimensionality : pint.util.UnitsContainer or dict
        E.g. ``ureg.parse_units("kN*m").dimensionality``.

    Returns
    -------
    str
        ``"a time"``, ``"an energy or torque, force x length"``
        (:data:`DIMENSION_WORDS`), or for another dimension its base dimensions:
        ``"of dimension mass / time^3"``.
    """
    powers = {str(k): float(v) for k, v in dict(dimensionality).items() if v}
    known = _words_by_dimension().get(frozenset(dict(dimensionality).items()))
    if known is not None:
        return known

    def term(name: str, power: float) -> str:
        power = abs(power)
        text = str(int(power)) if power.is_integer() else f"{power:g}"
        return name if power == 1 else f"{name}^{text}"

    def order(key: str) -> tuple[int, str]:
        bare = key.strip("[]")
        return (_BASE_ORDER.index(bare) if bare in _BASE_ORDER else len(_BASE_ORDER), bare)

    keys = sorted(powers, key=order)
    top = [term(k.strip("[]"), powers[k]) for k in keys if powers[k] > 0]
    bottom = [term(k.strip("[]"), powers[k]) for k in keys if powers[k] < 0]
    text = " x ".join(top) or "1"
    if bottom:
        below = " x ".join(bottom)
        text += f" / ({below})" if len(bottom) > 1 else f" / {below}"
    return f"of dimension {text}"


def unit_in_words(text: str) -> str:
    """What a unit text measures, in words (``"kNm"``: an energy or torque...).

    Returns ``"an unknown unit"`` for a text pint does not read as a unit.
    """
    try:
        unit = parse_units(text.strip())
    except Exception:  # pint raises assorted parser errors on garbage
        return "an unknown unit"
    return dimension_in_words(unit.dimensionality)


#: Units written for each kind of quantity by ``--units imperial`` and ``--units si``.
IMPERIAL = {
    "length": "ft",
    "area": "ft^2",
    "volume": "ft^3",
    "force": "lbf",
    "mass": "slug",
    "velocity": "ft/s",
    "density": "slug/ft^3",
    "time": "s",
    "angle": "deg",
    "dimensionless": "",
}
SI = {
    "length": "m",
    "area": "m^2",
    "volume": "m^3",
    "force": "N",
    "mass": "kg",
    "velocity": "m/s",
    "density": "kg/m^3",
    "time": "s",
    "angle": "deg",
    "dimensionless": "",
}


def unit_table(units: str) -> dict[str, str]:
    """The unit of each kind of quantity for ``units`` (``"imperial"`` or ``"si"``)."""
    if units not in ("imperial", "si"):
        raise OptionsError(f"units: expected 'imperial' or 'si', found {units!r}")
    return IMPERIAL if units == "imperial" else SI


NUMBER_PATTERN = r"(?>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)"
"""A decimal number as the readers take it (``12``, ``-1.5``, ``.5``, ``3.``,
``2e-3``): one atomic group without nested ambiguous repeats, so that a match takes
a time linear in the text, however long a damaged cell's run of digits."""

_LEADING_NUMBER = re.compile(rf"\s*({NUMBER_PATTERN})")


def split_number(text: str) -> tuple[str, str] | None:
    r"""``(number, rest)`` of a text that starts with a number, ``rest`` stripped.

    ``None`` when the text does not start with a number, or when what follows it,
    stripped, holds a line break (``"12 lbf"`` is ``("12", "lbf")``, and so is
    ``"12\nlbf"``; ``"12"`` is ``("12", "")``). Linear in the length of the text,
    unlike a regular expression with a lazy middle and a trailing ``\s*$``.
    """
    match = _LEADING_NUMBER.match(text)
    if match is None:
        return None
    rest = text[match.end() :].strip()
    return None if "\n" in rest else (match.group(1), rest)


_POUND_MASS = {"lb", "lbs", "pound", "pounds", "lbm"}


MAX_UNIT_LENGTH = 100
"""The longest unit text read (``"slug/ft^3"`` is 9 characters): pint's own parser
takes a time quadratic in the text (13 s on 40,000 characters), so a longer text,
a damaged cell, is refused before it. [characters]"""


class UnitTextTooLong(ValueError):
    """A unit text longer than :data:`MAX_UNIT_LENGTH`, refused before pint."""


@lru_cache(maxsize=512)
def parse_units(text: str) -> pint.Unit:
    """The pint unit of a unit text (``^`` read as ``**``); pint's errors pass.

    Raises
    ------
    UnitTextTooLong
        A text longer than :data:`MAX_UNIT_LENGTH` (a ``ValueError``).
    """
    if len(text) > MAX_UNIT_LENGTH:
        raise UnitTextTooLong(f"a unit text of {len(text)} characters")
    return ureg.parse_units(text.replace("^", "**"))


@lru_cache(maxsize=32)
def _dimensionality(kind: str):
    return ureg.parse_units(DIMENSIONS[kind][1] or "dimensionless").dimensionality


def _effective_unit(unit_text: str, kind: str) -> str:
    """The unit pint converts: pound-mass in a force field is pound-force."""
    if kind == "force" and unit_text.strip().lower() in _POUND_MASS:
        return "lbf"
    return unit_text.strip()


def parse_unit(
    text: str,
    kind: str,
    *,
    field: str | None = None,
    source: str | None = None,
    line: int | None = None,
) -> str:
    """Check a unit string against the dimension of ``kind``; return it stripped.

    Parameters
    ----------
    text : str
        The unit as written, e.g. ``"ft/s"``.
    kind : str
        A key of :data:`DIMENSIONS` (``"length"``, ``"force"``...).
    field, source, line : optional
        Where the unit was found, for the error message.

    Returns
    -------
    str
        The unit text as written, stripped (``lb`` stays ``lb``; conversions read
        it as ``lbf`` in force fields).

    Raises
    ------
    UnitError
        If the unit is unknown or of another dimension.
    """
    unit_text = text.strip()
    where = {"field": field, "source": source, "line": line}
    wanted = WANTED_UNITS.get(kind, f"a unit of {kind}")
    if not unit_text:
        if kind == "dimensionless":
            return ""
        raise UnitError(f"expected {wanted}, found no unit", **where)
    try:
        unit = parse_units(_effective_unit(unit_text, kind))
    except UnitTextTooLong:
        raise UnitError(
            f"expected {wanted}, found a text of {len(unit_text)} characters "
            f"('{unit_text[:20]}...'; a unit has at most {MAX_UNIT_LENGTH})",
            **where,
        ) from None
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError) as exc:
        raise UnitError(f"unknown unit '{unit_text}' ({exc})", **where) from None
    except Exception as exc:  # pint raises assorted parser errors on garbage
        raise UnitError(
            f"unreadable unit '{unit_text}' ({type(exc).__name__})", **where
        ) from None
    if unit.dimensionality != _dimensionality(kind):
        found = dimension_in_words(unit.dimensionality)
        raise UnitError(f"expected {wanted}, found '{unit_text}' ({found})", **where)
    if kind == "angle" and unit == ureg.dimensionless:
        raise UnitError("expected an angle unit (deg or rad), found no unit", **where)
    return unit_text


@lru_cache(maxsize=512)
def si_factor(unit_text: str, kind: str) -> tuple[float, float]:
    """Return ``(scale, offset)`` with ``si = scale * value + offset`` for a unit.

    Parameters
    ----------
    unit_text : str
        A unit already accepted by :func:`parse_unit`.
    kind : str
        The kind of quantity (key of :data:`DIMENSIONS`).

    Returns
    -------
    tuple of float
        Multiplicative scale and additive offset to SI.
    """
    if kind == "dimensionless" and not unit_text.strip():
        return 1.0, 0.0
    try:
        unit = parse_units(_effective_unit(unit_text, kind))
        target = DIMENSIONS[kind][1] or "dimensionless"
        zero = ureg.Quantity(0.0, unit).to(target).magnitude
        one = ureg.Quantity(1.0, unit).to(target).magnitude
    except Exception as exc:  # pint: DimensionalityError, UndefinedUnitError, ...
        raise UnitError(
            f"expected a unit of {kind}, found '{unit_text}' ({exc.__class__.__name__})"
        ) from None
    return one - zero, zero


def to_si(value, unit_text: str, kind: str):
    """Convert a number or array in ``unit_text`` to SI.

    Parameters
    ----------
    value : float or numpy.ndarray
        Magnitude in ``unit_text``.
    unit_text : str
        A unit accepted by :func:`parse_unit` for ``kind``.
    kind : str
        The kind of quantity.

    Returns
    -------
    float or numpy.ndarray
        The magnitude in SI (m, kg, s, N, rad...); a value that overflows comes back
        infinite, silently: the readers check what they read for finiteness and name
        the field.
    """
    scale, offset = si_factor(unit_text, kind)
    with np.errstate(over="ignore", invalid="ignore"):
        return value * scale + offset


def from_si(value, unit_text: str, kind: str):
    """Convert an SI number or array to ``unit_text`` (inverse of :func:`to_si`)."""
    scale, offset = si_factor(unit_text, kind)
    return (value - offset) / scale


def parse_number_and_unit(
    text: str,
    kind: str,
    *,
    field: str | None = None,
    source: str | None = None,
    line: int | None = None,
) -> tuple[float, str]:
    """Split ``"28 ft"`` into its number and unit, checking the dimension.

    Parameters
    ----------
    text : str
        The value as written.
    kind : str
        The kind of quantity expected (key of :data:`DIMENSIONS`).
    field, source, line : optional
        Where the value was found, for the error message.

    Returns
    -------
    tuple
        ``(magnitude, unit_text)``, the magnitude in the unit as written.

    Raises
    ------
    UnitError
        No unit, an unknown unit or the wrong dimension.
    ValueRangeError
        The number is not a finite number.
    """
    where = {"field": field, "source": source, "line": line}
    parts = split_number(text)
    if parts is None:
        raise ValueRangeError(
            f"expected a number with a unit, found '{text.strip()}'", **where
        )
    number = float(parts[0])
    if not math.isfinite(number):
        raise ValueRangeError(f"expected a finite number, found '{text.strip()}'", **where)
    unit_text = parse_unit(parts[1], kind, **where)
    return number, unit_text


def format_quantity(value_si: float, unit_text: str, kind: str, digits: int = 12) -> str:
    """Write an SI value in ``unit_text`` as ``"<number> <unit>"``.

    Parameters
    ----------
    value_si : float
        The value in SI.
    unit_text : str
        Target unit.
    kind : str
        The kind of quantity.
    digits : int, optional
        Significant digits.

    Returns
    -------
    str
        E.g. ``"28 ft"``.
    """
    number = from_si(value_si, unit_text, kind)
    text = f"{number:.{digits}g}"
    return f"{text} {unit_text}".strip()
