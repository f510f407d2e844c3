"""Test records (``# parashock record v1`` CSV) and test matrices: read and write.

A record is one test: ``# key: value`` header lines, then a table whose column
headers carry their units in brackets (``force [lbf]``). Area samples (film) may be
sparser than force samples: empty cells are missing values. A test matrix is a plain
CSV table with one test per row and a ``test_id`` column, for published results that
have no history. See the README's "Record format" section.

Readers return :class:`TestRecord` objects that hold both the data as written (in
the source's units, so that writing back is lossless) and the SI traces the physics
uses.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from parashock.conditions import Conditions
from parashock.exceptions import (
    FileFormatError,
    HeaderError,
    MissingFieldError,
    RecordFormatError,
    TableError,
    UnitError,
    ValueRangeError,
)
from parashock.io.fields import QUANTITY_FIELDS, TEXT_FIELDS, conditions_from_fields
from parashock.units import parse_unit, to_si

__all__ = [
    "RECORD_MAGIC",
    "COLUMNS",
    "COLUMN_ALIASES",
    "TestRecord",
    "TestMatrix",
    "read_record",
    "parse_record",
    "write_record",
    "format_record",
    "read_matrix",
    "parse_matrix",
    "write_matrix",
    "read_csv_file",
    "make_record",
    "format_number",
    "safe_name",
]

RECORD_MAGIC = "# parashock record v1"

#: Kind of quantity of each table column of a record.
COLUMNS: dict[str, str] = {
    "time": "time",
    "force": "force",
    "projected_area": "area",
    "projected_diameter": "length",
}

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

_LABEL = re.compile(r"^\s*([^\[\]]*?)\s*\[([^\[\]]*)\]\s*$")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def format_number(value: float) -> str:
    """Write a float in its shortest round-trip form; NaN as an empty cell."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return repr(float(value))


def safe_name(text: str) -> str:
    """Turn a test id into a file name stem (letters, digits, ``._-`` kept)."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", text.strip()).strip("._")
    return stem or "test"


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
        The test conditions in SI.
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
        return pd.DataFrame(out)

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


def _check_text(raw: bytes, source: str) -> str:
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


def _read_text(path: Path) -> str:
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
    return _check_text(raw, str(path))


def _split_row(line: str) -> list[str]:
    if '"' in line:
        return next(csv.reader([line]))
    return line.split(",")


def _parse_label(
    label: str, source: str | None, line: int, *, allow_text: bool = False
) -> tuple[str, str, str | None]:
    """Split ``"force [lbf]"`` into ``(source_name, canonical_name, unit)``."""
    match = _LABEL.match(label)
    if match is None:
        name = label.strip()
        if allow_text:
            return name, name, None
        raise UnitError(
            f"expected a column header 'name [unit]', found '{label.strip()}' with no unit",
            source=source,
            line=line,
            field=name or "(empty)",
        )
    name = match.group(1)
    if not name:
        raise TableError(
            f"expected a column name before '[{match.group(2)}]', found none",
            source=source,
            line=line,
        )
    return name, name, match.group(2)


def _canonical_column(name: str) -> str:
    key = name.strip().lower().replace(" ", "_")
    return COLUMN_ALIASES.get(key, key)


def _parse_table(
    lines: list[str], first_line: int, source: str | None
) -> tuple[pd.DataFrame, dict[str, str], dict[str, str]]:
    """Parse a record's table: a header row of labelled columns, then numbers."""
    header_line = first_line
    labels_raw = _split_row(lines[0].rstrip("\r\n"))
    canon: list[str] = []
    units: dict[str, str] = {}
    labels: dict[str, str] = {}
    for label in labels_raw:
        name, _, unit = _parse_label(label, source, header_line)
        key = _canonical_column(name)
        kind = COLUMNS.get(key)
        if key in labels:
            raise TableError(
                f"expected each column once, found '{key}' twice ('{labels[key]}' and "
                f"'{name}')",
                source=source,
                line=header_line,
                field=key,
            )
        if kind:
            units[key] = parse_unit(unit, kind, field=name, source=source, line=header_line)
        else:
            units[key] = _check_extra_unit(unit, name, source, header_line)
        labels[key] = name
        canon.append(key)
    if "time" not in labels:
        raise MissingFieldError(
            f"expected a 'time [unit]' column, found columns {', '.join(labels_raw)}",
            source=source,
            line=header_line,
            field="time",
        )
    if "projected_area" in labels and "projected_diameter" in labels:
        raise TableError(
            "expected 'projected_area' or 'projected_diameter', found both",
            source=source,
            line=header_line,
            field="projected_diameter",
        )
    if not ({"force", "projected_area", "projected_diameter"} & set(labels)):
        raise MissingFieldError(
            "expected a 'force' or 'projected_area' column, found neither",
            source=source,
            line=header_line,
            field="force",
        )
    width = len(canon)
    rows: list[list[float]] = []
    line_numbers: list[int] = []
    for offset, text in enumerate(lines[1:], start=1):
        lineno = first_line + offset
        stripped = text.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = _split_row(text.rstrip("\r\n"))
        if len(cells) != width:
            raise TableError(
                f"expected {width} comma-separated cells, found {len(cells)} "
                "(truncated or malformed row)",
                source=source,
                line=lineno,
            )
        values = []
        for key, cell in zip(canon, cells, strict=True):
            cell = cell.strip()
            if not cell:
                if key == "time":
                    raise TableError(
                        "expected a time in every row, found an empty cell",
                        source=source,
                        line=lineno,
                        field="time",
                    )
                values.append(math.nan)
                continue
            try:
                value = float(cell)
            except ValueError:
                raise TableError(
                    f"expected a number, found '{cell}'",
                    source=source,
                    line=lineno,
                    field=labels[key],
                ) from None
            if not math.isfinite(value):
                raise TableError(
                    f"expected a finite number, found '{cell}'",
                    source=source,
                    line=lineno,
                    field=labels[key],
                )
            values.append(value)
        rows.append(values)
        line_numbers.append(lineno)
    if not rows:
        raise TableError(
            "expected data rows after the column header, found none",
            source=source,
            line=header_line,
        )
    array = np.array(rows, dtype=float)
    table = pd.DataFrame(array, columns=canon)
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
        if key in table:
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
    return table, units, labels


def _check_extra_unit(unit: str, name: str, source, line) -> str:
    """An extra column's unit must be one pint knows (its dimension is free)."""
    from parashock.units import _parse_units

    text = unit.strip()
    if text:
        try:
            _parse_units(text)
        except Exception:
            raise UnitError(
                f"unknown unit '{text}'", source=source, line=line, field=name
            ) from None
    return text


def parse_record(buffer, source: str | None = None) -> TestRecord:
    """Read a record from an open text buffer (see :func:`read_record`).

    Parameters
    ----------
    buffer : io.TextIOBase or str
        The record's text, or a buffer holding it.
    source : str, optional
        Name used in error messages.

    Returns
    -------
    TestRecord
    """
    text = buffer if isinstance(buffer, str) else buffer.read()
    lines = text.splitlines()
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
            if not sep or not _KEY.match(key):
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
    table, units, labels = _parse_table(lines[i:], i + 1, source)
    conditions = conditions_from_fields(header, source=source, lines=header_lines)
    return TestRecord(
        header=header,
        table=table,
        units=units,
        labels=labels,
        conditions=conditions,
        source=source,
        lines=header_lines,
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
    return parse_record(_read_text(path), source=str(path))


def format_record(record: TestRecord) -> str:
    """Write a record as CSV text (``# parashock record v1``)."""
    out = io.StringIO()
    out.write(RECORD_MAGIC + "\n")
    for key, value in record.header.items():
        out.write(f"# {key}: {value}\n")
    columns = list(record.table.columns)
    out.write(
        ",".join(
            _quote(f"{record.labels.get(c, c)} [{record.units.get(c, '')}]")
            for c in columns
        )
        + "\n"
    )
    arrays = [record.table[c].to_numpy(dtype=float) for c in columns]
    for row in zip(*arrays, strict=True):
        out.write(",".join(format_number(v) for v in row) + "\n")
    return out.getvalue()


def _quote(cell: str) -> str:
    if any(ch in cell for ch in ',"\n'):
        return '"' + cell.replace('"', '""') + '"'
    return cell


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


# --------------------------------------------------------------------------- matrices


@dataclass(eq=False)
class TestMatrix:
    """A table of tests with one row per test and no histories.

    Attributes
    ----------
    name : str
        The matrix's name (its file stem).
    columns : list of tuple
        ``(key, label, unit)`` for every column, in order; ``unit`` is ``None`` for
        text columns (``test_id``, ``parachute``...).
    table : pandas.DataFrame
        Cells: floats (NaN where empty) for quantities, strings for text.
    records : list of TestRecord
        One header-only record per row.
    source : str or None
        The file it was read from.
    """

    __test__ = False

    name: str
    columns: list[tuple[str, str, str | None]]
    table: pd.DataFrame
    records: list[TestRecord]
    source: str | None = None

    def __eq__(self, other) -> bool:
        if not isinstance(other, TestMatrix):
            return NotImplemented
        if self.name != other.name or self.columns != other.columns:
            return False
        for key, _, unit in self.columns:
            a = self.table[key].to_numpy()
            b = other.table[key].to_numpy()
            if unit is None:
                if [str(x) for x in a] != [str(x) for x in b]:
                    return False
            elif not np.array_equal(a.astype(float), b.astype(float), equal_nan=True):
                return False
        return True

    __hash__ = None


def _matrix_records(
    name: str, columns, table: pd.DataFrame, source: str | None, row_lines: list[int]
) -> list[TestRecord]:
    records = []
    for i in range(len(table)):
        header: dict[str, str] = {}
        for key, _, unit in columns:
            value = table[key].iloc[i]
            if unit is None:
                text = str(value).strip()
                if text:
                    header[key] = text
            elif not (isinstance(value, float) and math.isnan(value)):
                header[key] = f"{format_number(float(value))} {unit}".strip()
        line = row_lines[i]
        lines = dict.fromkeys(header, line)
        conditions = conditions_from_fields(header, source=source, lines=lines)
        records.append(
            TestRecord(
                header=header,
                table=None,
                units={},
                labels={},
                conditions=conditions,
                source=source,
                lines=lines,
            )
        )
    return records


def parse_matrix(buffer, source: str | None = None, name: str | None = None) -> TestMatrix:
    """Read a test matrix from an open text buffer (see :func:`read_matrix`)."""
    text = buffer if isinstance(buffer, str) else buffer.read()
    lines = text.splitlines()
    numbered = [
        (i + 1, s) for i, s in enumerate(lines) if s.strip() and not s.startswith("#")
    ]
    if not numbered:
        raise TableError("expected a test matrix table, found an empty file", source=source)
    header_line, header_text = numbered[0]
    columns: list[tuple[str, str, str | None]] = []
    seen: set[str] = set()
    for label in _split_row(header_text):
        name_part, _, unit = _parse_label(label, source, header_line, allow_text=True)
        key = name_part.strip().lower().replace(" ", "_")
        if key in seen:
            raise TableError(
                f"expected each column once, found '{key}' twice",
                source=source,
                line=header_line,
                field=key,
            )
        seen.add(key)
        if key in TEXT_FIELDS:
            if unit is not None:
                raise UnitError(
                    f"expected no unit for the text column '{key}', found '[{unit}]'",
                    source=source,
                    line=header_line,
                    field=key,
                )
            columns.append((key, name_part, None))
            continue
        kind = QUANTITY_FIELDS.get(key)
        if unit is None:
            raise UnitError(
                f"expected a column header '{name_part} [unit]', found no unit",
                source=source,
                line=header_line,
                field=key,
            )
        unit = (
            parse_unit(unit, kind, field=key, source=source, line=header_line)
            if kind
            else _check_extra_unit(unit, key, source, header_line)
        )
        columns.append((key, name_part, unit))
    if "test_id" not in seen:
        raise MissingFieldError(
            "expected a 'test_id' column, found none",
            source=source,
            line=header_line,
            field="test_id",
        )
    cells: dict[str, list] = {key: [] for key, _, _ in columns}
    row_lines = []
    for lineno, row_text in numbered[1:]:
        row = _split_row(row_text)
        if len(row) != len(columns):
            raise TableError(
                f"expected {len(columns)} comma-separated cells, found {len(row)}",
                source=source,
                line=lineno,
            )
        for (key, label, unit), cell in zip(columns, row, strict=True):
            cell = cell.strip()
            if unit is None:
                cells[key].append(cell)
                continue
            if not cell:
                cells[key].append(math.nan)
                continue
            try:
                value = float(cell)
            except ValueError:
                raise TableError(
                    f"expected a number, found '{cell}'",
                    source=source,
                    line=lineno,
                    field=label,
                ) from None
            if not math.isfinite(value):
                raise TableError(
                    f"expected a finite number, found '{cell}'",
                    source=source,
                    line=lineno,
                    field=label,
                )
            cells[key].append(value)
        row_lines.append(lineno)
    if not row_lines:
        raise TableError(
            "expected rows after the column header, found none",
            source=source,
            line=header_line,
        )
    table = pd.DataFrame(
        {
            key: pd.Series(cells[key], dtype=object if unit is None else float)
            for key, _, unit in columns
        }
    )
    ids = [str(x).strip() for x in table["test_id"]]
    for k, test_id in enumerate(ids):
        if not test_id:
            raise MissingFieldError(
                "expected a test_id in every row, found an empty cell",
                source=source,
                line=row_lines[k],
                field="test_id",
            )
    stem = name or (Path(source).stem if source else "matrix")
    records = _matrix_records(stem, columns, table, source, row_lines)
    return TestMatrix(
        name=stem, columns=columns, table=table, records=records, source=source
    )


def read_matrix(path) -> TestMatrix:
    """Read a test matrix CSV: one test per row, units in the column headers.

    Parameters
    ----------
    path : str or pathlib.Path
        The matrix file.

    Returns
    -------
    TestMatrix
    """
    path = Path(path)
    return parse_matrix(_read_text(path), source=str(path))


def format_matrix(matrix: TestMatrix) -> str:
    """Write a test matrix as CSV text."""
    out = io.StringIO()
    out.write(
        ",".join(
            _quote(label if unit is None else f"{label} [{unit}]")
            for _, label, unit in matrix.columns
        )
        + "\n"
    )
    for i in range(len(matrix.table)):
        cells = []
        for key, _, unit in matrix.columns:
            value = matrix.table[key].iloc[i]
            cells.append(
                _quote(str(value)) if unit is None else format_number(float(value))
            )
        out.write(",".join(cells) + "\n")
    return out.getvalue()


def write_matrix(matrix: TestMatrix, path) -> Path:
    """Write a test matrix to ``path`` as CSV, whole or not at all."""
    from parashock.io.atomic import atomic_write_text

    return atomic_write_text(Path(path), format_matrix(matrix))


def read_csv_file(path) -> TestRecord | TestMatrix:
    """Read a CSV that is either a record or a test matrix, telling them apart.

    A record starts with ``# parashock record``; a matrix's first row is a header
    with a ``test_id`` column.
    """
    path = Path(path)
    text = _read_text(path)
    first = next((s.strip() for s in text.splitlines() if s.strip()), "")
    if first.startswith("#"):
        return parse_record(text, source=str(path))
    labels = [c.strip().lower() for c in _split_row(first)]
    if "test_id" in labels:
        return parse_matrix(text, source=str(path))
    raise HeaderError(
        f"expected a record (first line '{RECORD_MAGIC}') or a test matrix (a header row "
        f"with a test_id column), found '{first[:60]}'",
        source=str(path),
        line=1,
    )
