"""Delimited text logs read as tables: delimiter, decimal mark, header and units row.

Owns the text reader (:func:`read_text_log`): the delimiter sniffed (tab, semicolon,
comma or white space), a decimal comma accepted when the delimiter is not a comma,
preamble lines before the column header kept as ``key -> value``, units from the
header or from a row of their own under it, empty columns dropped. The layout of
header, units row and data and the naming of a frame's columns serve the workbook
reader too (:mod:`~parashock.ingest.workbooks`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from parashock.exceptions import FileFormatError, TableError
from parashock.ingest.rawtables import LABEL, RawColumn, RawTable, check_finite, split_label
from parashock.units import NUMBER_PATTERN

__all__ = [
    "SNIFF_LINES",
    "MAX_LINE_LENGTH",
    "read_text_log",
    "is_unit",
    "table_layout",
    "preamble_keys",
    "columns_from_frame",
    "numeric_or_text",
    "is_missing",
    "no_data_rows",
]

SNIFF_LINES = 400
"""Lines of a text log read to find its delimiter, header and first data row."""

MAX_LINE_LENGTH = 65536
"""The longest line a text log may have (a logger's row is some hundred characters):
a longer one is a damaged file, refused before any parsing. [characters]"""

_DELIMITERS = {"\t": "tab", ";": "semicolon", ",": "comma", " ": "white space"}
_NUMBER = re.compile(rf"^{NUMBER_PATTERN}$")
_DECIMAL_COMMA = re.compile(r"^[-+]?\d*,\d+(?:[eE][-+]?\d+)?$")
_CLOCK = re.compile(
    r"^(?:\d{4}-\d{2}-\d{2}[ T])?\d{1,2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?$|"
    r"^\d{4}-\d{2}-\d{2}[ T]\d{1,2}:\d{2}:\d{2}(?:[.,]\d+)?$"
)


def _decode(raw: bytes, source: str) -> str:
    if b"\x00" in raw[:65536]:
        raise FileFormatError(
            "expected a text log (or .xlsx, .tdms by their suffix), found binary data",
            source=source,
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("cp1252", errors="replace")  # older Windows loggers


def _is_value(cell: str, decimal: str) -> bool:
    cell = cell.strip()
    if not cell:
        return True
    if _NUMBER.match(cell) or _CLOCK.match(cell):
        return True
    return decimal == "," and bool(_DECIMAL_COMMA.match(cell))


def _split(line: str, delimiter: str) -> list[str]:
    if delimiter == " ":
        return line.split()
    return [c.strip().strip('"') for c in line.split(delimiter)]


def _is_data_row(cells: list[str], decimal: str) -> bool:
    filled = [c for c in cells if c.strip()]
    return bool(filled) and all(_is_value(c, decimal) for c in filled)


def _sniff(lines: list[str], source: str) -> tuple[str, str]:
    """The delimiter and decimal mark that make the most cells numbers."""
    filled = [s for s in lines if s.strip()]
    sample = filled[-max(3, min(60, len(filled) // 2)) :]  # past any preamble
    best = None
    for delimiter in _DELIMITERS:
        counts = {len(_split(s, delimiter)) for s in sample}
        if len(counts) != 1 or counts.pop() < 2:
            continue
        for decimal in (".", ","):
            if decimal == delimiter:
                continue
            cells = [c for s in sample for c in _split(s, delimiter) if c.strip()]
            score = sum(_is_value(c, decimal) for c in cells) / max(len(cells), 1)
            if best is None or score > best[0] + 1e-12:
                best = (score, delimiter, decimal)
    if best is None and all(_is_value(c, ".") for c in sample[1:]):
        best = (1.0, ",", ".")  # one column
    if best is None or best[0] < 0.5:
        raise TableError(
            "expected a delimited table (tab, semicolon, comma or white space, the "
            "same number of cells on every row), found none in the last rows",
            source=source,
        )
    return best[1], best[2]


def table_layout(lines: list[str], delimiter: str, decimal: str, source: str):
    """Indices of the header row and a units row (or None) and of the first data row."""
    rows = [_split(s, delimiter) if s.strip() else None for s in lines]
    data = [r is not None and _is_data_row(r, decimal) for r in rows]
    for k in range(len(rows)):
        ahead = [i for i in range(k, len(rows)) if rows[i] is not None][:6]
        if data[k] and all(data[i] for i in ahead):
            break
    else:
        if not any(data):
            raise no_data_rows(lines, source)
        raise TableError(
            "expected rows of numbers under a column header, found none",
            source=source,
        )
    above = [i for i in range(k) if rows[i] is not None]
    header = above[-1] if above else None
    units = None
    if header is not None and _is_units_row(rows[header]) and len(above) >= 2:
        units, header = header, above[-2]
    return header, units, k


def no_data_rows(lines: list[str], source: str) -> TableError:
    """The error for a table that has no data row: an empty file, or a header alone.

    ``lines`` are the file's lines (a workbook's rows joined by commas); the header
    named is the last filled line, or the line above it when that is a units row.
    """
    filled = [k for k, text in enumerate(lines) if text.strip()]
    if not filled:
        return TableError(
            "expected a column header and rows of numbers, found an empty file",
            source=source,
        )
    header = filled[-1]
    cells = max((_split(lines[header], d) for d in _DELIMITERS), key=len)
    if len(filled) > 1 and _is_units_row(cells):
        header = filled[-2]
    return TableError(
        f"the file has a header and no data rows: expected rows of numbers under the "
        f"column header '{lines[header].strip()[:80]}', found none",
        source=source,
        line=header + 1,
    )


def _has_data_row(lines: list[str]) -> bool:
    """Whether any line is a row of numbers, whatever the delimiter."""
    return any(
        _is_data_row(_split(text, delimiter), decimal)
        for text in lines
        if text.strip()
        for delimiter in _DELIMITERS
        for decimal in (".", ",")
        if decimal != delimiter
    )


def _is_units_row(cells: list[str]) -> bool:
    """A row of units only: ``[s]``, ``(N)``, ``lbf``, ``g``, ``°/1e7``...

    No cell is a number or a name with its unit (``time [s]``: that is a header), and
    at least a quarter of the filled cells are units pint knows or are written in
    brackets: a logger's own units (``°/1e7``, ``°/10``,
    ``mPA``, ``Gauss``) stand beside known ones, and the importer decides, column by
    column, whether it needs them.
    """
    filled = [c.strip() for c in cells if c.strip()]
    if not filled:
        return False
    if any(LABEL.match(c) and LABEL.match(c).group(1) for c in filled):
        return False  # 'time [s]': a header with its units, not a units row
    known = 0
    for cell in filled:
        inner = re.match(r"^[\[(](.*)[\])]$", cell)
        text = inner.group(1) if inner else cell
        if _NUMBER.match(text) or _CLOCK.match(text):
            return False
        known += bool(inner) or is_unit(text)
    return known >= 1 and 4 * known >= len(filled)


def is_unit(text: str) -> bool:
    """Whether the unit library reads ``text`` as a unit."""
    from parashock.units import parse_units

    try:
        parse_units(text.replace("counts", "count"))
    except Exception:  # pint raises several kinds (and AssertionError) on odd text
        return False
    return True


def preamble_keys(lines: list[str], end: int) -> dict[str, str]:
    """The ``key: value`` (or ``key<delimiter>value``) lines before line ``end``."""
    out = {}
    for text in lines[:end]:
        key, sep, value = text.strip().lstrip("#").partition(":")
        if not sep:
            parts = re.split(r"[\t;,=]", text.strip(), maxsplit=1)
            if len(parts) != 2:
                continue
            key, value = parts
        if key.strip():
            out[key.strip()] = value.strip()
    return out


def columns_from_frame(
    frame: pd.DataFrame,
    labels,
    unit_cells,
    source,
    units_line: int | None = None,
    lines=None,
) -> dict:
    """Name the frame's columns, drop the empty ones, keep numbers as floats."""
    columns: dict[str, RawColumn] = {}
    for j in range(frame.shape[1]):
        series = frame.iloc[:, j]
        label = labels[j] if j < len(labels) else ""
        unit_cell = unit_cells[j] if j < len(unit_cells) else None
        if not label.strip() and series.isna().all():
            continue  # a trailing delimiter, or an unused channel
        name, unit = split_label(label or f"column {j + 1}", unit_cell)
        from_row = unit is not None and split_label(label or "x")[1] is None
        if series.isna().all():
            continue
        if name in columns:
            raise TableError(
                f"expected each column once, found '{name}' twice"
                + (" (in the column header, above the units row)" if units_line else ""),
                source=source,
                field=name,
            )
        values = series.to_numpy()
        if values.dtype.kind in "iuf":
            values = values.astype(float)
            check_finite(values, name, lines, source)
        else:
            values = np.array(
                ["" if is_missing(v) else str(v) for v in values], dtype=object
            )
        where = f"units row (line {units_line})" if from_row and units_line else "header"
        columns[name] = RawColumn(name, unit, values, where)
    return columns


def is_missing(value) -> bool:
    """Whether a cell read by pandas is empty (None or NaN)."""
    return value is None or (isinstance(value, float) and np.isnan(value))


def read_text_log(path: Path) -> RawTable:
    """A delimited text log as a table."""
    from parashock.io.csvtext import read_bytes

    source = str(path)
    text = _decode(read_bytes(path), source)
    lines = text.splitlines()
    long = next((k for k, line in enumerate(lines) if len(line) > MAX_LINE_LENGTH), None)
    if long is not None:
        raise TableError(
            f"expected lines of at most {MAX_LINE_LENGTH} characters, found one of "
            f"{len(lines[long])}",
            source=source,
            line=long + 1,
        )
    head = lines[:SNIFF_LINES]
    if not _has_data_row(head) and not _has_data_row(lines[SNIFF_LINES:]):
        raise no_data_rows(lines, source)
    delimiter, decimal = _sniff(head, source)
    header, units, first = table_layout(head, delimiter, decimal, source)
    labels = _split(lines[header], delimiter) if header is not None else []
    unit_cells = _split(lines[units], delimiter) if units is not None else []
    body = "\n".join(lines[first:])
    try:
        frame = pd.read_csv(
            _StringIO(body),
            sep=r"\s+" if delimiter == " " else delimiter,
            decimal=decimal,
            header=None,
            skip_blank_lines=False,
            engine="python" if delimiter == " " else "c",
            quotechar='"',
            dtype=object,
            keep_default_na=False,
            na_values=[""],
        )
    except (pd.errors.ParserError, ValueError) as exc:
        detail = str(exc).strip().splitlines()[-1]
        raise TableError(
            f"expected a regular table, found: {detail}", source=source
        ) from None
    line_numbers = np.arange(first + 1, first + 1 + len(frame))
    blank = frame.isna().all(axis=1).to_numpy()
    frame, line_numbers = frame[~blank].reset_index(drop=True), line_numbers[~blank]
    frame = frame.apply(lambda s: numeric_or_text(s, decimal))
    columns = columns_from_frame(
        frame,
        labels,
        unit_cells,
        source,
        units + 1 if units is not None else None,
        line_numbers,
    )
    preamble = preamble_keys(lines, header if header is not None else first)
    return RawTable(source, columns, line_numbers, preamble, "line")


def _StringIO(text: str):
    import io

    return io.StringIO(text)


def numeric_or_text(series: pd.Series, decimal: str) -> pd.Series:
    """A column of numbers as floats (decimal comma read), anything else unchanged."""
    text = series.astype("string").str.strip()
    if decimal == ",":
        text = text.str.replace(",", ".", regex=False)
    numbers = pd.to_numeric(text, errors="coerce")
    filled = text.notna() & (text != "")
    if filled.any() and numbers[filled].notna().all():
        return numbers.astype(float)
    return series
