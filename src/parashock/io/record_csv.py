"""Test records: ``# parashock record v1`` CSV files, read.

A record is one test: ``# key: value`` header lines, then a table whose column
headers carry their units in brackets (``force [lbf]``). Area samples (film) may be
sparser than force samples: empty cells are missing values. See the format's
description in the docs ("Record formats").

Readers return :class:`~parashock.records.TestRecord` objects that hold both the
data as written (in the source's units, so that writing back is lossless) and the SI
traces the physics uses. Long, well-formed tables take the bulk path
(:mod:`parashock.io.record_bulk`); writing is :mod:`parashock.io.record_write`.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from parashock.exceptions import (
    HeaderError,
    MissingFieldError,
    TableError,
    ValueRangeError,
)
from parashock.io.csvtext import (
    KEY_PATTERN,
    RECORD_MAGIC,
    canonical_column,
    check_extra_unit,
    check_text,
    parse_label,
    parse_number,
    read_bytes,
    split_row,
)
from parashock.io.fields import record_from_parts
from parashock.io.record_bulk import bad_area, numeric_body, samples_valid
from parashock.records import COLUMNS, TestRecord
from parashock.units import parse_unit, to_si

__all__ = [
    "parse_record",
    "read_record",
    "check_record_samples",
    "SAMPLE_LIMITS",
    "RECORD_SPAN",
]


def _parse_table(
    lines: list[str], first_line: int, source: str | None
) -> tuple[pd.DataFrame, dict[str, str], dict[str, str]]:
    """Parse a record's table: a header row of labelled columns, then numbers."""
    canon, units, labels = _parse_column_header(lines[0], first_line, source)
    array, line_numbers = _parse_rows(lines[1:], first_line, canon, labels, source)
    _check_samples(array, canon, labels, line_numbers, source)
    return pd.DataFrame(array, columns=canon), units, labels


def _parse_column_header(text: str, line: int, source):
    """Column keys, units and source names of the table's header row, checked."""
    labels_raw = split_row(text.rstrip("\r\n"))
    canon: list[str] = []
    units: dict[str, str] = {}
    labels: dict[str, str] = {}
    for label in labels_raw:
        name, _, unit = parse_label(label, source, line)
        key = canonical_column(name)
        if key in labels:
            raise TableError(
                f"expected each column once, found '{key}' twice ('{labels[key]}' and "
                f"'{name}')",
                source=source,
                line=line,
                field=key,
            )
        kind = COLUMNS.get(key)
        if kind:
            units[key] = parse_unit(unit, kind, field=name, source=source, line=line)
        else:
            units[key] = check_extra_unit(unit, name, source, line)
        labels[key] = name
        canon.append(key)
    if "time" not in labels:
        raise MissingFieldError(
            f"expected a 'time [unit]' column, found columns {', '.join(labels_raw)}",
            source=source,
            line=line,
            field="time",
        )
    if "projected_area" in labels and "projected_diameter" in labels:
        raise TableError(
            "expected 'projected_area' or 'projected_diameter', found both",
            source=source,
            line=line,
            field="projected_diameter",
        )
    if not ({"force", "projected_area", "projected_diameter"} & set(labels)):
        raise MissingFieldError(
            "expected a 'force' or 'projected_area' column, found neither",
            source=source,
            line=line,
            field="force",
        )
    return canon, units, labels


def _parse_rows(lines, header_line: int, canon, labels, source):
    """The data rows as an array (NaN for empty cells) and each row's line number."""
    width = len(canon)
    rows: list[list[float]] = []
    line_numbers: list[int] = []
    for offset, text in enumerate(lines, start=1):
        lineno = header_line + offset
        stripped = text.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = split_row(text.rstrip("\r\n"))
        if len(cells) != width:
            raise TableError(
                f"expected {width} comma-separated cells, found {len(cells)} "
                "(truncated or malformed row)",
                source=source,
                line=lineno,
            )
        rows.append(
            [
                _parse_cell(cell.strip(), key, labels[key], source, lineno)
                for key, cell in zip(canon, cells, strict=True)
            ]
        )
        line_numbers.append(lineno)
    if not rows:
        raise TableError(
            "expected data rows after the column header, found none",
            source=source,
            line=header_line,
        )
    return np.array(rows, dtype=float), line_numbers


def _parse_cell(cell: str, key: str, label: str, source, line: int) -> float:
    """One cell: a finite number, or NaN where empty (never for ``time``)."""
    if not cell and key == "time":
        raise TableError(
            "expected a time in every row, found an empty cell",
            source=source,
            line=line,
            field="time",
        )
    return parse_number(cell, label, source, line)


def _check_samples(array, canon, labels, line_numbers, source) -> None:
    """Time strictly increasing; projected areas and diameters valid (:func:`bad_area`)."""
    time = array[:, canon.index("time")]
    steps = np.diff(time)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise TableError(
            f"expected strictly increasing time, found {time[k]:g} after {time[k - 1]:g}",
            source=source,
            line=line_numbers[k],
            field=labels["time"],
        )
    for key in ("projected_area", "projected_diameter"):
        if key in canon:
            column = array[:, canon.index(key)]
            k = bad_area(column)
            if k is None:
                continue
            if column[k] < 0:
                message = f"expected a value >= 0, found {column[k]:g}"
            else:
                seen = int(np.argmax(column > 0))
                message = (
                    "expected a value > 0 once the canopy is seen (a zero only before "
                    f"the first value > 0, line {line_numbers[seen]}), found 0"
                )
            raise ValueRangeError(
                message, source=source, line=line_numbers[k], field=labels[key]
            )


def _parse_header(lines, source):
    """The header keys of a record's first lines, and the index of the table's header.

    ``lines`` holds at least every line up to the column header row.
    """
    first = next((i for i, s in enumerate(lines) if s.strip()), None)
    if first is None:
        raise HeaderError("expected a record, found an empty file", source=source, line=1)
    magic = lines[first].strip()
    if magic != RECORD_MAGIC:
        if magic.lower().startswith("# parashock record"):
            raise HeaderError(
                f"expected '{RECORD_MAGIC}', found '{magic}' (unsupported version)",
                source=source,
                line=first + 1,
            )
        raise HeaderError(
            f"expected the first line '{RECORD_MAGIC}', found '{magic[:60]}'",
            source=source,
            line=first + 1,
        )
    header: dict[str, str] = {}
    header_lines: dict[str, int] = {}
    i = first + 1
    while i < len(lines):
        raw = lines[i].strip()
        if raw and not raw.startswith("#"):
            break
        body = raw[1:].strip()
        if body:
            key, sep, value = body.partition(":")
            key = key.strip()
            if not sep or not KEY_PATTERN.match(key):
                raise HeaderError(
                    f"expected a header line '# key: value', found '{raw[:60]}'",
                    source=source,
                    line=i + 1,
                )
            if key in header:
                raise HeaderError(
                    f"expected each header key once, found '{key}' again "
                    f"(first on line {header_lines[key]})",
                    source=source,
                    line=i + 1,
                    field=key,
                )
            header[key] = value.strip()
            header_lines[key] = i + 1
        i += 1
    if i >= len(lines):
        raise TableError(
            "expected a table (column header and data rows) after the header, found "
            "end of file",
            source=source,
            line=len(lines),
        )
    if not header.get("test_id", "").strip():
        raise MissingFieldError(
            "expected the required field 'test_id', found none",
            source=source,
            field="test_id",
        )
    return header, header_lines, i


def _record(header, header_lines, table, units, labels, source, table_line):
    record = record_from_parts(
        header, table, units, labels, source=source, lines=header_lines
    )
    _check_finite_si(record, labels, table_line, source)
    _warn_implausible_span(record, table_line)
    return record


SAMPLE_LIMITS = {"force": 1e15, "projected_area": 1e10}
"""The largest magnitude of a record's samples in SI (N, m^2): the header's hard
limits (:data:`~parashock.io.fields.HARD_LIMITS`) carried to the samples, so that no
square of them overflows in the fits."""


def check_record_samples(item, units, labels, source) -> None:
    """A table (or record) read from elsewhere than CSV, held to the CSV reader's rules.

    Given a DataFrame: time present, finite and strictly increasing, no NaN where a
    value is needed, projected areas and diameters not negative. Given a record:
    every sample finite in SI and within :data:`SAMPLE_LIMITS`. Raises a named
    :class:`~parashock.exceptions.InputError`.
    """
    if isinstance(item, TestRecord):
        _check_finite_si(item, labels, 0, source, lines=False)
        return
    canon = list(item.columns)
    array = item.to_numpy(dtype=float)
    time = array[:, canon.index("time")]
    if not np.isfinite(time).all():
        k = int(np.argmax(~np.isfinite(time)))
        raise TableError(
            f"expected a finite time in every row, found {time[k]!r}",
            source=source,
            field=labels.get("time", "time"),
        )
    with np.errstate(all="ignore"):
        _check_samples(array, canon, labels, list(range(1, len(time) + 1)), source)


def _check_finite_si(
    record: TestRecord, labels, table_line: int, source, lines: bool = True
) -> None:
    """Every sample finite in SI.

    A finite number written in its unit can overflow (``1e308 lbf``), and the model
    would carry the infinity along.
    """
    limits = {
        **SAMPLE_LIMITS,
        "projected_diameter": math.sqrt(4 * SAMPLE_LIMITS["projected_area"] / math.pi),
    }
    for name in record.table.columns:  # one column at a time: no SI copy of the table
        kind = COLUMNS.get(name)
        if kind is None:
            continue
        values = to_si(record.table[name].to_numpy(dtype=float), record.units[name], kind)
        limit = limits.get(name, np.inf)
        bad = np.flatnonzero(np.isinf(values) | (np.abs(values) > limit))
        if bad.size:
            k = int(bad[0])
            what = "not finite in SI" if np.isinf(values[k]) else f"beyond {limit:g} in SI"
            raise ValueRangeError(
                f"expected a finite value, found {float(record.table[name].iloc[k])!r} "
                f"{record.units.get(name, '')} ({what})"
                + ("" if lines else f" in row {k + 1}"),
                source=source,
                line=table_line + 1 + k if lines else None,
                field=labels.get(name, name),
            )


def parse_record(buffer, source: str | None = None) -> TestRecord:
    """Read a record from its text or bytes, or a buffer (see :func:`read_record`).

    Parameters
    ----------
    buffer : str, bytes or io.IOBase
        The record's text (or its UTF-8 bytes), or a buffer holding it.
    source : str, optional
        Name used in error messages.

    Returns
    -------
    TestRecord
    """
    data = buffer if isinstance(buffer, str | bytes) else buffer.read()
    if isinstance(data, bytes):
        record = _parse_record_fast(data, source)
        if record is not None:
            return record
        data = check_text(data, source)
    lines = data.splitlines()
    header, header_lines, i = _parse_header(lines, source)
    table, units, labels = _parse_table(lines[i:], i + 1, source)
    return _record(header, header_lines, table, units, labels, source, i + 1)


def _parse_record_fast(raw: bytes, source) -> TestRecord | None:
    """A well-formed record's table parsed in bulk, in memory bounded by the file's.

    Returns ``None`` (the caller then parses line by line, which names the line at
    fault) unless the table holds only numbers, commas and blanks, every row has
    one cell a column, time increases and no area is negative.
    """
    start = 3 if raw.startswith(b"\xef\xbb\xbf") else 0
    if raw.find(b"\x00") >= 0:
        return None
    head: list[str] = []
    position = start
    while True:  # the header lines and the column header row
        stop = raw.find(b"\n", position)
        stop = len(raw) if stop < 0 else stop + 1
        try:
            text = raw[position:stop].decode("utf-8")
        except UnicodeDecodeError:
            return None
        head.append(text)
        position = stop
        stripped = text.strip()
        if (stripped and not stripped.startswith("#")) or stop >= len(raw):
            break
    header, header_lines, i = _parse_header(head, source)
    canon, units, labels = _parse_column_header(head[i], i + 1, source)
    array = numeric_body(raw, position, len(canon))
    if array is None or not samples_valid(array, canon):
        return None
    table = pd.DataFrame(array, columns=canon, copy=False)
    return _record(header, header_lines, table, units, labels, source, i + 1)


RECORD_SPAN = (0.01, 60.0)
"""Plausible time span of a record, 10 ms to 60 s: a column in ms holding seconds
spans a thousandth of its true length, one in s holding ms a thousand times it. [s]"""


def _warn_implausible_span(record: TestRecord, line: int) -> None:

    from parashock.exceptions import PlausibilityWarning

    t = record.table["time"].to_numpy()
    ends = to_si(t[[0, -1]], record.units["time"], "time") if t.size else (0.0, 0.0)
    span = float(ends[1] - ends[0])
    low, high = RECORD_SPAN
    if not low <= span <= high:
        warnings.warn(
            f"{record.source}:{line}, field 'time': the record spans {span:.4g} s, "
            "outside the plausible range 10 ms-60 s (is the time unit right?)",
            PlausibilityWarning,
            stacklevel=3,
        )


def read_record(path) -> TestRecord:
    """Read one test record CSV (``# parashock record v1``).

    Parameters
    ----------
    path : str or pathlib.Path
        The record file.

    Returns
    -------
    TestRecord
        Header (every key, as written), table (source units), SI conditions and
        traces.

    Raises
    ------
    RecordFormatError, UnitError, ValueRangeError, FileFormatError
        With the file, line and field at fault.
    """
    path = Path(path)
    return parse_record(read_bytes(path), source=str(path))
