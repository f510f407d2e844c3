"""What the record and matrix CSV formats share: column names, labels, cells, text.

A column header carries its unit in brackets (``force [lbf]``); cells are written in
their shortest round-trip form; a file must be UTF-8 text.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from parashock.exceptions import (
    FileFormatError,
    TableError,
    UnitError,
)

__all__ = [
    "RECORD_MAGIC",
    "COLUMN_ALIASES",
    "KEY_PATTERN",
    "LABEL_PATTERN",
    "PAREN_LABEL_PATTERN",
    "EXAMPLE_UNITS",
    "format_number",
    "safe_name",
    "check_text",
    "read_bytes",
    "read_text",
    "split_row",
    "parse_label",
    "canonical_column",
    "quote_cell",
    "check_extra_unit",
    "parse_number",
]

RECORD_MAGIC = "# parashock record v1"


#: Column names found in test reports, mapped to parashock's names.
COLUMN_ALIASES: dict[str, str] = {
    "time": "time",
    "t": "time",
    "force": "force",
    "riser_force": "force",
    "load": "force",
    "projected_area": "projected_area",
    "area": "projected_area",
    "sp": "projected_area",
    "projected_diameter": "projected_diameter",
    "dp": "projected_diameter",
}


LABEL_PATTERN = re.compile(r"^\s*+((?:[^\[\]]*?[^\[\]\s])?)\s*+\[([^\[\]]*)\]\s*$")
"""A column header with its unit in brackets: ``force [lbf]`` (the form written).

The name is empty or ends in a non-space character and the spaces around it are
possessive, so that a match takes a time linear in the header, however long a
damaged cell's run of spaces."""

PAREN_LABEL_PATTERN = re.compile(
    r"^\s*+((?:[^\[\]()]*?[^\[\]()\s])?)\s*+\(([^\[\]()]*)\)\s*$"
)
"""A column header with its unit in parentheses: ``Force (lbf)``, ``t(s)`` (read, as
``parashock import`` reads a log's headers; never written). Linear in the header as
:data:`LABEL_PATTERN` is."""

#: The unit a message suggests for a record column written without one.
EXAMPLE_UNITS = {
    "time": "s",
    "force": "lbf",
    "projected_area": "ft^2",
    "projected_diameter": "ft",
}


KEY_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def format_number(value: float) -> str:
    """Write a float in its shortest round-trip form; NaN as an empty cell."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(float(value))


SAFE_NAME_LENGTH = 120
"""The longest file name stem made from a test id; a longer id is cut and a digest of
the whole id added, so that names stay unique and within every file system's limit
(255 bytes). [characters]"""


def safe_name(text: str) -> str:
    """Turn a test id into a file name stem (letters, digits, ``._-`` kept)."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", text.strip()).strip("._")
    if len(stem) > SAFE_NAME_LENGTH:
        import hashlib

        digest = hashlib.sha1(text.encode("utf-8")).hexdigest()[:10]
        stem = f"{stem[: SAFE_NAME_LENGTH - 11]}-{digest}"
    return stem or "test"


def check_text(raw: bytes, source: str) -> str:
    """Decode a file's bytes as UTF-8 text, refusing binary data (NUL bytes)."""
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise FileFormatError(
            f"expected a text (CSV) file, found binary data (NUL byte at offset {nul})",
            source=source,
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FileFormatError(
            f"expected UTF-8 text, found undecodable bytes at offset {exc.start}",
            source=source,
        ) from None


def read_bytes(path: Path) -> bytes:
    """Read a file's bytes, with a named error when it cannot be read."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise FileFormatError("file not found", source=str(path)) from None
    except IsADirectoryError:
        raise FileFormatError(
            "expected a file, found a directory", source=str(path)
        ) from None
    except OSError as exc:
        raise FileFormatError(f"cannot read ({exc.strerror})", source=str(path)) from None
    return raw


def read_text(path: Path) -> str:
    """Read a file as text, with a named error when it cannot be read or is binary."""
    return check_text(read_bytes(path), str(path))


def split_row(line: str) -> list[str]:
    """Split one CSV line into cells (quoted cells through the csv module)."""
    if '"' in line:
        return next(csv.reader([line]))
    return line.split(",")


def parse_label(
    label: str, source: str | None, line: int, *, allow_text: bool = False
) -> tuple[str, str, str | None]:
    """Split a column header into ``(source_name, source_name, unit)``.

    The unit is in brackets (``force [lbf]``, the form parashock writes) or in
    parentheses (``Force (lbf)``, ``t(s)``, as loggers write it); brackets win when a
    header has both (``force (filtered) [lbf]`` is the column ``force (filtered)``).

    Parameters
    ----------
    label : str
        The header cell as written.
    source : str or None
        The file, for messages.
    line : int
        The header's line in ``source``.
    allow_text : bool, optional
        Return ``(name, name, None)`` for a header without a unit (a text column)
        rather than refuse it.

    Returns
    -------
    tuple
        The name as written (stripped), twice, and the unit text as written.

    Raises
    ------
    UnitError
        A header without a unit (unless ``allow_text``): the message says how to
        write it (``write it as 'force [lbf]'``).
    TableError
        A unit with no name before it.
    """
    match = LABEL_PATTERN.match(label) or PAREN_LABEL_PATTERN.match(label)
    if match is None:
        name = label.strip()
        if allow_text:
            return name, name, None
        unit = EXAMPLE_UNITS.get(canonical_column(name)) if name else None
        advice = (
            f"write it as '{name} [{unit}]' (or '{name} ({unit})')"
            if unit
            else f"write it as '{name or 'name'} [unit]', its unit in brackets"
        )
        raise UnitError(
            f"expected a column header 'name [unit]', found '{label.strip()}' with no "
            f"unit: {advice}",
            source=source,
            line=line,
            field=name or "(empty)",
        )
    name = match.group(1)
    if not name:
        written = label.strip()
        raise TableError(
            f"expected a column name before '{written}', found none",
            source=source,
            line=line,
        )
    return name, name, match.group(2)


def canonical_column(name: str) -> str:
    """The canonical name of a column name found in a file (:data:`COLUMN_ALIASES`)."""
    key = name.strip().lower().replace(" ", "_")
    return COLUMN_ALIASES.get(key, key)


def quote_cell(cell: str) -> str:
    """Quote a CSV cell that holds a comma, a quote or a line break."""
    if any(ch in cell for ch in ',"\n'):
        return '"' + cell.replace('"', '""') + '"'
    return cell


def check_extra_unit(unit: str, name: str, source, line) -> str:
    """An extra column's unit must be one pint knows (its dimension is free)."""
    from parashock.units import parse_units

    text = unit.strip()
    if text:
        try:
            parse_units(text)
        except Exception:
            raise UnitError(
                f"unknown unit '{text}'", source=source, line=line, field=name
            ) from None
    return text


def parse_number(cell: str, label: str, source, line: int) -> float:
    """One numeric cell (stripped): a finite number, or NaN where it is empty.

    Parameters
    ----------
    cell : str
        The cell's text, stripped.
    label : str
        The column's name as written, for messages.
    source : str or None
        The file, for messages.
    line : int
        The cell's line in ``source``.

    Returns
    -------
    float
    """
    if not cell:
        return math.nan
    try:
        value = float(cell)
    except ValueError:
        raise TableError(
            f"expected a number, found '{cell}'", source=source, line=line, field=label
        ) from None
    if not math.isfinite(value):
        raise TableError(
            f"expected a finite number, found '{cell}'",
            source=source,
            line=line,
            field=label,
        )
    return value
