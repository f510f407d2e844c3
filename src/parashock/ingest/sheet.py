"""A test's sheet: the record header keys of a TOML test sheet, and the options'.

Owns the reading of a test sheet (:func:`read_test_sheet`: header text by key, with
the line of each), the merge of the sheet with the keys given as options (a key in
both must agree), and the header and conditions a log's import starts from.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from parashock.exceptions import FileFormatError, MissingFieldError, OptionsError, UnitError
from parashock.io.fields import QUANTITY_FIELDS, conditions_from_fields

__all__ = ["read_test_sheet", "header_and_conditions"]


def read_test_sheet(path) -> tuple[dict[str, str], dict[str, int]]:
    """The record header keys of a TOML test sheet, as header text, with their lines.

    Values are strings as a header writes them (``nominal_diameter = "28 ft"``);
    numbers are taken as written (``drag_coefficient = 0.75``) and refused later
    where the key needs a unit.

    Returns
    -------
    tuple
        ``(fields, lines)``: key -> text, key -> line in the file.
    """
    from parashock.io.csvtext import read_text

    path = Path(path)
    text = read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"expected TOML, found: {exc}", source=str(path)) from None
    key_lines = _key_lines(text)
    lines = {}
    fields = {}
    for key, value in data.items():
        line = key_lines.get(key)
        lines[key] = line
        if isinstance(value, dict | list):
            raise FileFormatError(
                f'expected a value ("28 ft"), found a {type(value).__name__}',
                source=str(path),
                line=line,
            )
        if isinstance(value, bool):
            value = "true" if value else "false"
        if isinstance(value, int | float) and key in QUANTITY_FIELDS:
            kind = QUANTITY_FIELDS[key]
            if kind not in ("dimensionless", "angle"):
                raise UnitError(
                    f'expected a quantity with its unit ("{value} <unit>", '
                    f"{_kind_unit(kind)}), found the number {value!r}",
                    source=str(path),
                    line=line,
                    field=key,
                )
        fields[key] = str(value).strip()
    return fields, lines


_KEY_LINE = re.compile(r"^[ \t]*+([A-Za-z0-9_-]++)[ \t]*+=", flags=re.MULTILINE)
"""A ``key = value`` line of a TOML text: its bare key (TOML's blanks are spaces and
tabs, and a key and its ``=`` share a line)."""


def _key_lines(text: str) -> dict[str, int]:
    """The line of each bare key's first ``key = value`` in ``text`` (from 1).

    One pass over the text, so that a sheet is read in a time linear in its length,
    however many keys and blank lines it has. A quoted key (``"a b" = 1``) has no
    line.
    """
    lines: dict[str, int] = {}
    line, last = 1, 0
    for match in _KEY_LINE.finditer(text):
        line += text.count("\n", last, match.start())
        last = match.start()
        lines.setdefault(match.group(1), line)
    return lines


def _kind_unit(kind: str) -> str:
    from parashock.units import WANTED_UNITS

    return WANTED_UNITS[kind]


def _merge_fields(sheet, sheet_lines, options, source) -> dict[str, str]:
    fields = dict(sheet)
    for key, value in (options or {}).items():
        if value is None:
            continue
        value = str(value).strip()
        if key in sheet and sheet[key].strip() != value:
            raise OptionsError(
                f"conflicting values for '{key}': {source} line {sheet_lines.get(key)} "
                f"says '{sheet[key]}', the option --{key.replace('_', '-')} says '{value}'"
            )
        fields[key] = value
    return fields


def header_and_conditions(conditions, fields, need_id: bool = True):
    """The record header from the sheet (a path or a dict) and ``fields``; its conditions.

    Without ``need_id`` a header with no ``test_id`` gets the id ``log``.
    """
    if conditions is None:
        sheet, lines, name = {}, {}, "options"
    elif isinstance(conditions, dict):
        sheet, lines, name = {k: str(v) for k, v in conditions.items()}, {}, "conditions"
    else:
        sheet, lines = read_test_sheet(conditions)
        name = str(conditions)
    header = _merge_fields(sheet, lines, fields, name)
    header = (
        {"test_id": header.pop("test_id", ""), **header} if "test_id" in header else header
    )
    if not header.get("test_id", "").strip():
        if need_id:
            raise MissingFieldError(
                "expected the key 'test_id' (in the test sheet or --test-id), found none",
                source=name,
                field="test_id",
            )
        header = {"test_id": "log", **header}
    return header, conditions_from_fields(header, source=name, lines=lines)
