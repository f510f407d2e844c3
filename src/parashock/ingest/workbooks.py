"""Excel workbooks (``.xlsx``, ``.xlsm``) read as raw log tables.

Owns the workbook reader (:func:`read_workbook`): one sheet (by name, or the first)
laid out as a text log is (:mod:`~parashock.ingest.textlogs`: header, units row,
preamble), each cell's text as the sheet shows it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from parashock.exceptions import FileFormatError, MissingFieldError
from parashock.ingest.rawtables import RawTable
from parashock.ingest.textlogs import (
    SNIFF_LINES,
    columns_from_frame,
    is_missing,
    numeric_or_text,
    preamble_keys,
    table_layout,
)

__all__ = ["read_workbook"]


def read_workbook(path: Path, sheet: str | None) -> RawTable:
    """One sheet of an ``.xlsx`` workbook (default: the first) as a table."""
    source = str(path)
    try:
        with pd.ExcelFile(path, engine="openpyxl") as book:
            names = list(book.sheet_names)
    except Exception as exc:  # openpyxl raises several kinds for a broken file
        raise FileFormatError(
            "expected an .xlsx workbook, found a file it cannot open "
            f"({exc.__class__.__name__})",
            source=source,
        ) from None
    if sheet is not None and sheet not in names:
        raise MissingFieldError(
            f"expected a sheet '{sheet}', found sheets "
            + ", ".join(f"'{s}'" for s in names),
            source=source,
            field="--sheet",
        )
    name = sheet if sheet is not None else names[0]
    try:
        frame = pd.read_excel(
            path, sheet_name=name, header=None, dtype=object, engine="openpyxl"
        )
    except Exception as exc:  # openpyxl and the XML parser raise several kinds
        raise FileFormatError(
            f"expected an .xlsx workbook, found a sheet it cannot read "
            f"({exc.__class__.__name__})",
            source=source,
        ) from None
    cells = [
        ["" if is_missing(v) else _cell_text(v) for v in row]
        for row in frame.itertuples(index=False)
    ]
    lines = [
        ",".join(c.replace(",", ";") for c in row) if any(row) else ""
        for row in cells[:SNIFF_LINES]
    ]
    header, units, first = table_layout(lines, ",", ".", f"{source} (sheet '{name}')")
    labels = cells[header] if header is not None else []
    unit_cells = cells[units] if units is not None else []
    body = frame.iloc[first:].reset_index(drop=True)
    line_numbers = np.arange(first + 1, first + 1 + len(body))
    blank = body.isna().all(axis=1).to_numpy()
    body, line_numbers = body[~blank].reset_index(drop=True), line_numbers[~blank]
    body = body.apply(
        lambda s: numeric_or_text(
            s.map(lambda v: "" if is_missing(v) else _cell_text(v)), "."
        )
    )
    columns = columns_from_frame(
        body,
        labels,
        unit_cells,
        source,
        units + 1 if units is not None else None,
        line_numbers,
    )
    preamble = preamble_keys(
        [",".join(r) for r in cells], header if header is not None else first
    )
    return RawTable(source, columns, line_numbers, preamble, "row")


def _cell_text(value) -> str:
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if hasattr(value, "isoformat"):
        return (
            value.isoformat(sep=" ")
            if hasattr(value, "date") and not isinstance(value, pd.Timedelta)
            else value.isoformat()
        )
    return str(value).strip()
