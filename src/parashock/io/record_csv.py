"""Test records: ``# parashock record v1`` CSV files, read and written.

A record is one test: ``# key: value`` header lines, then a table whose column
headers carry their units in brackets (``force [lbf]``). Area samples (film) may be
sparser than force samples: empty cells are missing values. See the format's
description in the docs ("Record formats").

Readers return :class:`TestRecord` objects that hold both the data as written (in
the source's units, so that writing back is lossless) and the SI traces the physics
uses.
"""

from __future__ import annotations

import io
import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from parashock.conditions import DEFAULT_DRAG_COEFFICIENT, Conditions
from parashock.exceptions import (
    HeaderError,
    MissingFieldError,
    RecordFormatError,
    TableError,
    ValueRangeError,
)
from parashock.io.csvtext import (
    COLUMNS,
    KEY_PATTERN,
    RECORD_MAGIC,
    canonical_column,
    check_extra_unit,
    check_text,
    format_number,
    parse_label,
    parse_number,
    quote_cell,
    read_bytes,
    split_row,
)
from parashock.io.fields import conditions_from_fields
from parashock.units import STANDARD_GRAVITY, from_si, parse_unit, to_si, unit_table

__all__ = [
    "record_header",
    "record_from_result",
    "TestRecord",
    "parse_record",
    "read_record",
    "format_record",
    "write_record",
    "make_record",
]


@dataclass(eq=False)
class TestRecord:
    """One test: its header, its table and its SI conditions.

    Attributes
    ----------
    header : dict of str to str
        Every header key with its value as written, in file order (unknown keys
        included). For a test-matrix row, the row's cells written as
        ``"<number> <unit>"``.
    table : pandas.DataFrame or None
        The samples in the source's units, with parashock's column names
        (``time``, ``force``, ``projected_area`` or ``projected_diameter``, and
        any extra columns); NaN marks an empty cell. ``None`` for a matrix row.
    units : dict of str to str
        Unit of each column as written in the source.
    labels : dict of str to str
        Name of each column as written in the source (before the unit).
    conditions : Conditions
        The test conditions in SI. Their ``full_open_area_ratio`` is the header's
        ``full_open_area``, else the film's full-open plateau (see
        :mod:`parashock.extraction.fullopen`), else ``None`` (the model's 0.420).
    source : str or None
        The file the record was read from.
    """

    __test__ = False  # not a pytest test class

    header: dict[str, str]
    table: pd.DataFrame | None
    units: dict[str, str]
    labels: dict[str, str]
    conditions: Conditions
    source: str | None = None
    lines: dict[str, int] = field(default_factory=dict, repr=False)

    @classmethod
    def from_parts(cls, header, table, units, labels, *, source=None, lines=None):
        """A record from its parts as read, its SI conditions taken from the header.

        Parameters
        ----------
        header : dict of str to str
            Header keys and values as written.
        table : pandas.DataFrame or None
            Samples in the source's units (``None`` for a matrix row).
        units, labels : dict of str to str
            Unit and source name of each column.
        source : str, optional
            Where the record came from, for messages.
        lines : dict of str to int, optional
            Line of each header key in ``source``.

        Returns
        -------
        TestRecord
        """
        lines = lines or {}
        conditions = conditions_from_fields(header, source=source, lines=lines)
        record = cls(header, table, units, labels, conditions, source, lines)
        return record.with_measured_full_open_area()

    def with_measured_full_open_area(self) -> TestRecord:
        """The record with the film's full-open area in its conditions (if measured).

        A measured Sp_max/S0 outside the plausible range warns, naming the test.
        """
        from parashock.extraction.fullopen import full_open_area_ratio
        from parashock.io.fields import warn_full_open_area

        ratio, source = full_open_area_ratio(self)
        self.__dict__["full_open_area_source"] = source  # the cached property's value
        if source != "film":
            return self
        warn_full_open_area(ratio, f"record '{self.test_id}' ({self.source}), film")
        self.conditions = self.conditions.replace(full_open_area_ratio=ratio)
        return self

    @cached_property
    def full_open_area_source(self) -> str:
        """Where the conditions' Sp_max came from: header, film or model."""
        from parashock.extraction.fullopen import full_open_area_ratio

        return full_open_area_ratio(self)[1]

    @property
    def test_id(self) -> str:
        """The test's identifier."""
        return self.header["test_id"].strip()

    @property
    def metadata(self) -> dict[str, str]:
        """The header as written (alias of :attr:`header`)."""
        return self.header

    @cached_property
    def data(self) -> pd.DataFrame:
        """The samples in SI: ``time`` [s], ``force`` [N], ``projected_area`` [m^2].

        ``projected_area`` is computed from ``projected_diameter`` when the record
        gives the diameter. Missing samples are NaN.
        """
        if self.table is None:
            return pd.DataFrame({"time": np.array([], dtype=float)})
        out = {}
        for name in self.table.columns:
            kind = COLUMNS.get(name)
            values = self.table[name].to_numpy(dtype=float)
            if kind is None:
                out[name] = values
            elif name == "projected_diameter":
                diameter = to_si(values, self.units[name], "length")
                out["projected_area"] = np.pi * diameter**2 / 4
            else:
                out[name] = to_si(values, self.units[name], kind)
        return pd.DataFrame(out, copy=False)

    @property
    def has_force(self) -> bool:
        """Whether the record has force samples."""
        return "force" in self.data and bool(np.isfinite(self.data["force"]).any())

    @property
    def has_area(self) -> bool:
        """Whether the record has projected-area (or diameter) samples."""
        return "projected_area" in self.data and bool(
            np.isfinite(self.data["projected_area"]).any()
        )

    def force_trace(self) -> tuple[np.ndarray, np.ndarray]:
        """Force samples ``(time [s], force [N])`` without missing values."""
        if not self.has_force:
            return np.array([]), np.array([])
        t = self.data["time"].to_numpy()
        f = self.data["force"].to_numpy()
        keep = np.isfinite(f)
        if keep.all():  # a force sample in every row: the columns themselves
            return t, f
        return t[keep], f[keep]

    def area_trace(self) -> tuple[np.ndarray, np.ndarray]:
        """Area samples ``(time [s], projected area [m^2])`` without missing values."""
        if not self.has_area:
            return np.array([]), np.array([])
        t = self.data["time"].to_numpy()
        s = self.data["projected_area"].to_numpy()
        keep = np.isfinite(s)
        return t[keep], s[keep]

    @property
    def max_force(self) -> float | None:
        """Measured maximum force: the history's peak, else ``max_force``. [N]"""
        if self.has_force:
            return float(np.max(self.force_trace()[1]))
        text = self.header.get("max_force")
        if text and text.strip():
            from parashock.io.fields import read_quantity

            return read_quantity(self.header, "max_force", source=self.source)
        return None

    @property
    def peak_time(self) -> float | None:
        """Time of the measured force peak (histories only). [s]"""
        if not self.has_force:
            return None
        t, f = self.force_trace()
        return float(t[int(np.argmax(f))])

    def __eq__(self, other) -> bool:  # records are equal when their contents are
        if not isinstance(other, TestRecord):
            return NotImplemented
        if self.header != other.header or self.units != other.units:
            return False
        if (self.table is None) != (other.table is None):
            return False
        if self.table is None:
            return True
        if list(self.table.columns) != list(other.table.columns):
            return False
        return all(
            np.array_equal(
                self.table[c].to_numpy(dtype=float),
                other.table[c].to_numpy(dtype=float),
                equal_nan=True,
            )
            for c in self.table.columns
        )

    __hash__ = None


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
    """Time strictly increasing; projected areas and diameters not negative."""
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
            negative = np.flatnonzero(column < 0)
            if negative.size:
                k = int(negative[0])
                raise ValueRangeError(
                    f"expected a value >= 0, found {column[k]:g}",
                    source=source,
                    line=line_numbers[k],
                    field=labels[key],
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
    record = TestRecord.from_parts(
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


_NUMERIC_BYTES = np.zeros(256, dtype=bool)
_NUMERIC_BYTES[np.frombuffer(b"0123456789.,eE+- \t\r\n", dtype=np.uint8)] = True
_BLOCK = 1 << 22  # bytes checked at a time: bounded temporaries on long records
_CHUNK_ROWS = 1 << 17  # rows parsed at a time, into one preallocated array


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
    array = _numeric_body(raw, position, len(canon))
    if array is None or not _samples_valid(array, canon):
        return None
    table = pd.DataFrame(array, columns=canon, copy=False)
    return _record(header, header_lines, table, units, labels, source, i + 1)


def _numeric_body(raw: bytes, offset: int, width: int) -> np.ndarray | None:
    """The rows after ``offset`` as a float array, or ``None`` where not plain numbers."""
    view = np.frombuffer(raw, dtype=np.uint8, offset=offset) if offset < len(raw) else None
    if view is None:
        return None
    for begin in range(0, view.size, _BLOCK):
        if not _NUMERIC_BYTES[view[begin : begin + _BLOCK]].all():
            return None
    buffer = io.BytesIO(raw)
    buffer.seek(offset)
    array = np.empty((raw.count(b"\n", offset) + 1, width))  # rows at most
    try:
        with warnings.catch_warnings():
            # a row of another width: pandas warns and pads; the line-by-line parser
            # names the line instead
            warnings.simplefilter("error", pd.errors.ParserWarning)
            return _read_chunks(buffer, width, array, raw, offset)
    except (ValueError, pd.errors.ParserError, pd.errors.ParserWarning):
        return None


def _read_chunks(buffer, width: int, array: np.ndarray, raw: bytes, offset: int):
    """The body's rows into ``array``, chunk by chunk, or None where not regular."""
    rows = 0
    try:
        with pd.read_csv(
            buffer,
            header=None,
            names=range(width),
            dtype="float64",
            na_values=[""],
            keep_default_na=False,
            engine="c",
            index_col=False,
            skip_blank_lines=True,
            chunksize=_CHUNK_ROWS,
        ) as reader:
            for chunk in reader:
                array[rows : rows + len(chunk)] = chunk.to_numpy(dtype=float)
                rows += len(chunk)
    except (ValueError, pd.errors.ParserError):
        return None
    array = array[:rows]
    commas = raw.count(b",", offset)
    if array.shape[0] == 0 or commas != array.shape[0] * (width - 1):
        return None  # a row with too few or too many cells
    if np.isinf(array).any():
        return None  # an overflowing exponent: the line-by-line parser names it
    return array


def _samples_valid(array: np.ndarray, canon: list[str]) -> bool:
    """Time present and strictly increasing; areas and diameters not negative."""
    time = array[:, canon.index("time")]
    if np.isnan(time).any() or np.any(np.diff(time) <= 0):
        return False
    for key in ("projected_area", "projected_diameter"):
        if key in canon and np.any(array[:, canon.index(key)] < 0):
            return False
    return True


RECORD_SPAN = (0.01, 60.0)
"""Plausible time span of a record, 10 ms to 60 s: a column in ms holding seconds
spans a thousandth of its true length, one in s holding ms a thousand times it. [s]"""


def _warn_implausible_span(record: TestRecord, line: int) -> None:
    import warnings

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


def format_record(record: TestRecord) -> str:
    """Write a record as CSV text (``# parashock record v1``)."""
    out = io.StringIO()
    out.write(RECORD_MAGIC + "\n")
    for key, value in record.header.items():
        out.write(f"# {key}: {value}\n")
    columns = list(record.table.columns)
    out.write(
        ",".join(
            quote_cell(f"{record.labels.get(c, c)} [{record.units.get(c, '')}]")
            for c in columns
        )
        + "\n"
    )
    arrays = [record.table[c].to_numpy(dtype=float) for c in columns]
    for row in zip(*arrays, strict=True):
        out.write(",".join(format_number(v) for v in row) + "\n")
    return out.getvalue()


def write_record(record: TestRecord, path) -> Path:
    """Write a record to ``path`` as CSV, whole or not at all.

    Parameters
    ----------
    record : TestRecord
        A record with a table.
    path : str or pathlib.Path
        Destination file.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    from parashock.io.atomic import atomic_write_text

    if record.table is None:
        raise RecordFormatError(
            "expected a record with a table, found a test-matrix row (write the matrix)",
            field=record.test_id,
        )
    return atomic_write_text(Path(path), format_record(record))


def make_record(
    header: dict[str, str],
    columns: dict[str, tuple[str, np.ndarray]],
    *,
    source: str | None = None,
) -> TestRecord:
    """Build a record from header text and unit-tagged columns, validated as on reading.

    Parameters
    ----------
    header : dict of str to str
        Header keys and values as they would be written (``"28 ft"``).
    columns : dict of str to (str, numpy.ndarray)
        Column name -> (unit, values); NaN for an empty cell.
    source : str, optional
        Name for error messages.

    Returns
    -------
    TestRecord
    """
    buffer = io.StringIO()
    buffer.write(RECORD_MAGIC + "\n")
    for key, value in header.items():
        buffer.write(f"# {key}: {value}\n")
    names = list(columns)
    buffer.write(",".join(f"{n} [{columns[n][0]}]" for n in names) + "\n")
    arrays = [np.asarray(columns[n][1], dtype=float) for n in names]
    for row in zip(*arrays, strict=True):
        buffer.write(",".join(format_number(v) for v in row) + "\n")
    return parse_record(buffer.getvalue(), source=source or header.get("test_id"))


def _exact_quantity(value_si: float, kind: str, units: str) -> str:
    """``"8.5344 m"``: an SI value in the unit of ``kind``, written in round-trip form."""
    unit = unit_table(units)[kind]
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
    header["nominal_diameter"] = _exact_quantity(c.nominal_diameter, "length", units)
    if c.suspension_line_length is not None:
        header["suspension_line_length"] = _exact_quantity(
            c.suspension_line_length, "length", units
        )
    header["suspended_weight"] = _exact_quantity(c.suspended_weight, "force", units)
    if c.parachute_mass:
        header["parachute_weight"] = _exact_quantity(
            c.parachute_mass * STANDARD_GRAVITY, "force", units
        )
    header["snatch_velocity"] = _exact_quantity(c.snatch_velocity, "velocity", units)
    if c.altitude is not None:
        header["altitude"] = _exact_quantity(c.altitude, "length", units)
    else:
        header["air_density"] = _exact_quantity(c.air_density, "density", units)
    tf = c.filling_time if filling_time is None else filling_time
    if tf is not None:
        header["filling_time"] = _exact_quantity(tf, "time", units)
    header["trajectory_angle"] = f"{math.degrees(c.trajectory_angle)!r} deg"
    if c.trajectory != "free":
        header["trajectory"] = c.trajectory
    if c.load_drag_area:
        header["load_drag_area"] = _exact_quantity(c.load_drag_area, "area", units)
    if c.drag_coefficient != DEFAULT_DRAG_COEFFICIENT:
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
    table = unit_table(units)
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
