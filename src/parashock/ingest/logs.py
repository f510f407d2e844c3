"""Raw acquisition logs read as tables: delimited text, Excel workbooks, NI TDMS.

Loggers write what they write. :func:`read_log` meets them where they are:

- the delimiter of a text log is sniffed (tab, semicolon, comma or white space), and
  a decimal comma is accepted when the delimiter is not a comma;
- preamble lines before the column header (``StartTime: 2020-11-16 12:46:12.268``)
  are kept as ``key -> value``;
- units come from the header (``force [lbf]``, ``force (N)``, ``ax(g)``) or from a
  row of their own under it;
- empty columns (a trailing delimiter, an unused channel) are dropped;
- a TDMS file gives one column per channel, ``GROUP/CHANNEL``, with the unit of its
  ``unit_string`` property and the time of its waveform properties.

The result, :class:`RawTable`, holds each column's values as read (numbers, or text
for clock times) with the line of each row, so that every later error can name the
line at fault.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from parashock.exceptions import FileFormatError, InputError, MissingFieldError, TableError

__all__ = [
    "RawColumn",
    "RawTable",
    "read_log",
    "fold_name",
    "is_unit",
    "split_label",
    "SNIFF_LINES",
    "MAX_LINE_LENGTH",
]

SNIFF_LINES = 400
"""Lines of a text log read to find its delimiter, header and first data row."""

MAX_LINE_LENGTH = 65536
"""The longest line a text log may have (a logger's row is some hundred characters):
a longer one is a damaged file, refused before any parsing. [characters]"""

_DELIMITERS = {"\t": "tab", ";": "semicolon", ",": "comma", " ": "white space"}
_NUMBER = re.compile(r"^[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")
_DECIMAL_COMMA = re.compile(r"^[-+]?\d*,\d+(?:[eE][-+]?\d+)?$")
_CLOCK = re.compile(
    r"^(?:\d{4}-\d{2}-\d{2}[ T])?\d{1,2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?$|"
    r"^\d{4}-\d{2}-\d{2}[ T]\d{1,2}:\d{2}:\d{2}(?:[.,]\d+)?$"
)
_LABEL = re.compile(r"^\s*(.*?)\s*(?:\[([^\[\]]*)\]|\(([^()]*)\))\s*$")


@dataclass
class RawColumn:
    """One column of a raw log.

    Attributes
    ----------
    name : str
        The column's name as written, without its unit.
    unit : str or None
        The unit as written (``None`` when the log gives none).
    values : numpy.ndarray
        Floats for a numeric column (NaN for an empty cell), else the cells' text.
    unit_source : str
        Where the unit was written, for messages: ``"header"``, ``"units row
        (line N)"`` or ``"channel properties"``.
    """

    name: str
    unit: str | None
    values: np.ndarray
    unit_source: str = "header"

    @property
    def numeric(self) -> bool:
        """Whether every cell is a number or empty."""
        return self.values.dtype.kind == "f"


@dataclass
class RawTable:
    """A raw log as columns, with where each row came from.

    Attributes
    ----------
    source : str
        The file.
    columns : dict of str to RawColumn
        By name as written, in file order.
    lines : numpy.ndarray
        The line (text), row (spreadsheet) or sample number (TDMS) of each row,
        1-based, for messages.
    preamble : dict of str to str
        ``key: value`` lines before the column header.
    row_word : str
        What ``lines`` counts (``"line"``, ``"row"``, ``"sample"``).
    time : numpy.ndarray or None
        The time of each row from the file's own time base (TDMS waveforms). [s]
    """

    source: str
    columns: dict[str, RawColumn]
    lines: np.ndarray
    preamble: dict[str, str] = field(default_factory=dict)
    row_word: str = "line"
    time: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.lines.size)

    def names(self) -> str:
        """The column names, for messages."""
        return ", ".join(f"'{n}'" for n in self.columns)

    def column(self, name: str, option: str) -> RawColumn:
        """The column called ``name`` (or its 1-based number), with a named error.

        Names are matched as written, then ignoring case, spaces and underscores;
        a name given with its unit as the header writes it (``Time(s)``) is the
        column ``Time``.
        """
        name = str(name)
        if name in self.columns:
            return self.columns[name]
        bare = split_label(name)[0]
        if bare != name and bare and not name.isdigit():
            try:
                return self.column(bare, option)
            except MissingFieldError:
                pass
        wanted = fold_name(name)
        matches = [c for key, c in self.columns.items() if fold_name(key) == wanted]
        if not matches and "/" not in name:  # a TDMS channel named without its group
            matches = [
                c
                for key, c in self.columns.items()
                if fold_name(key.split("/")[-1]) == wanted
            ]
        if len(matches) == 1:
            return matches[0]
        if name.isdigit() and len(name) < 9 and 1 <= int(name) <= len(self.columns):
            return list(self.columns.values())[int(name) - 1]
        raise MissingFieldError(
            f"expected a column '{name}' ({option}), found columns {self.names()}",
            source=self.source,
            field=name,
        )

    def numbers(self, column: RawColumn) -> np.ndarray:
        """A column's values as floats, with a named error at the first text cell."""
        if column.numeric:
            return column.values
        values = pd.to_numeric(pd.Series(column.values), errors="coerce").to_numpy(float)
        text = np.array([isinstance(v, str) and v.strip() != "" for v in column.values])
        bad = np.flatnonzero(np.isnan(values) & text)
        if bad.size:
            k = int(bad[0])
            raise TableError(
                f"expected a number, found '{column.values[k]}'",
                source=self.source,
                line=int(self.lines[k]),
                field=column.name,
            )
        return values


def fold_name(name: str) -> str:
    """A name folded for matching: lower case, no spaces, underscores or dashes."""
    return re.sub(r"[\s_\-]+", "", name.strip().lower())


def split_label(label: str, unit_row: str | None = None) -> tuple[str, str | None]:
    """``"force [lbf]"``, ``"force (N)"``, ``"ax(g)"`` -> ``(name, unit)``.

    A cell of the units row under the header, when there is one, gives the unit of a
    name written without one (``"[N]"``, ``"(N)"`` or ``"N"``).
    """
    match = _LABEL.match(label)
    name, unit = (label.strip(), None)
    if match and match.group(1):
        name = match.group(1)
        unit = match.group(2) if match.group(2) is not None else match.group(3)
    if unit is None and unit_row:
        text = unit_row.strip()
        inner = re.match(r"^[\[(](.*)[\])]$", text)
        unit = inner.group(1) if inner else text
    return name, (unit.strip() if unit is not None and unit.strip() else None)


def read_log(path, *, sheet: str | None = None) -> RawTable:
    """Read a raw log (delimited text, ``.xlsx`` or ``.tdms``) as a table.

    Parameters
    ----------
    path : str or pathlib.Path
        The log.
    sheet : str, optional
        Worksheet of a workbook (default: the first).

    Returns
    -------
    RawTable

    Raises
    ------
    FileFormatError, TableError, MissingFieldError
        With the file, and the line or column at fault.
    """
    path = Path(path)
    try:
        found, is_file = path.exists(), path.is_file()
    except OSError as exc:  # a name too long, say
        raise FileFormatError(f"cannot read ({exc.strerror})", source=str(path)) from None
    if not is_file:
        raise FileFormatError(
            "file not found" if not found else "expected a file, found a folder",
            source=str(path),
        )
    suffix = path.suffix.lower()
    if suffix == ".tdms":
        return _read_tdms(path)
    if suffix in (".xlsx", ".xlsm"):
        return _read_workbook(path, sheet)
    return _read_text(path)


# ------------------------------------------------------------------------ text logs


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


def _layout(lines: list[str], delimiter: str, decimal: str, source: str):
    """Indices of the header row and a units row (or None) and of the first data row."""
    rows = [_split(s, delimiter) if s.strip() else None for s in lines]
    data = [r is not None and _is_data_row(r, decimal) for r in rows]
    for k in range(len(rows)):
        ahead = [i for i in range(k, len(rows)) if rows[i] is not None][:6]
        if data[k] and all(data[i] for i in ahead):
            break
    else:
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
    if any(_LABEL.match(c) and _LABEL.match(c).group(1) for c in filled):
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
    from parashock.units import _parse_units

    try:
        _parse_units(text.replace("counts", "count"))
    except Exception:  # pint raises several kinds (and AssertionError) on odd text
        return False
    return True


def _preamble(lines: list[str], end: int) -> dict[str, str]:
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


def _check_finite(values: np.ndarray, name: str, lines, source: str) -> None:
    """A number of a log is finite ('inf', '1e400' are damage): a named error."""
    bad = np.isinf(values)
    if bad.any():
        k = int(np.argmax(bad))
        raise TableError(
            f"expected a finite number, found {values[k]!r}",
            source=source,
            line=None if lines is None else int(lines[k]),
            field=name,
        )


def _columns_from_frame(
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
            _check_finite(values, name, lines, source)
        else:
            values = np.array(["" if _missing(v) else str(v) for v in values], dtype=object)
        where = f"units row (line {units_line})" if from_row and units_line else "header"
        columns[name] = RawColumn(name, unit, values, where)
    return columns


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and np.isnan(value))


def _read_text(path: Path) -> RawTable:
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
    delimiter, decimal = _sniff(head, source)
    header, units, first = _layout(head, delimiter, decimal, source)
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
    frame = frame.apply(lambda s: _numeric_or_text(s, decimal))
    columns = _columns_from_frame(
        frame,
        labels,
        unit_cells,
        source,
        units + 1 if units is not None else None,
        line_numbers,
    )
    preamble = _preamble(lines, header if header is not None else first)
    return RawTable(source, columns, line_numbers, preamble, "line")


def _StringIO(text: str):
    import io

    return io.StringIO(text)


def _numeric_or_text(series: pd.Series, decimal: str) -> pd.Series:
    """A column of numbers as floats (decimal comma read), anything else unchanged."""
    text = series.astype("string").str.strip()
    if decimal == ",":
        text = text.str.replace(",", ".", regex=False)
    numbers = pd.to_numeric(text, errors="coerce")
    filled = text.notna() & (text != "")
    if filled.any() and numbers[filled].notna().all():
        return numbers.astype(float)
    return series


# ------------------------------------------------------------------------ workbooks


def _read_workbook(path: Path, sheet: str | None) -> RawTable:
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
        ["" if _missing(v) else _cell_text(v) for v in row]
        for row in frame.itertuples(index=False)
    ]
    lines = [
        ",".join(c.replace(",", ";") for c in row) if any(row) else ""
        for row in cells[:SNIFF_LINES]
    ]
    header, units, first = _layout(lines, ",", ".", f"{source} (sheet '{name}')")
    labels = cells[header] if header is not None else []
    unit_cells = cells[units] if units is not None else []
    body = frame.iloc[first:].reset_index(drop=True)
    line_numbers = np.arange(first + 1, first + 1 + len(body))
    blank = body.isna().all(axis=1).to_numpy()
    body, line_numbers = body[~blank].reset_index(drop=True), line_numbers[~blank]
    body = body.apply(
        lambda s: _numeric_or_text(
            s.map(lambda v: "" if _missing(v) else _cell_text(v)), "."
        )
    )
    columns = _columns_from_frame(
        body,
        labels,
        unit_cells,
        source,
        units + 1 if units is not None else None,
        line_numbers,
    )
    preamble = _preamble(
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


# ----------------------------------------------------------------------------- TDMS


def _read_tdms(path: Path) -> RawTable:
    from nptdms import TdmsFile

    source = str(path)
    try:
        with _quiet_nptdms():
            return _tdms_table(TdmsFile.read(path), source)
    except InputError:
        raise
    except Exception as exc:  # npTDMS raises ValueError, KeyError... on a broken file
        raise FileFormatError(
            "expected an NI TDMS file, found one it cannot read "
            f"({exc.__class__.__name__})",
            source=source,
        ) from None


def _quiet_nptdms():
    """The npTDMS log silenced while it reads.

    It logs its complaints about a damaged file to stderr; the one named error here
    says it instead.
    """
    import contextlib
    import logging

    @contextlib.contextmanager
    def quiet():
        names = ["nptdms", "nptdms.reader", "nptdms.tdms", "nptdms.tdms_segment"]
        names += [n for n in logging.root.manager.loggerDict if n.startswith("nptdms")]
        loggers = [logging.getLogger(n) for n in dict.fromkeys(names)]
        before = [(x.disabled, x.level) for x in loggers]
        for logger in loggers:
            logger.disabled = True
            logger.setLevel(logging.CRITICAL + 1)
        try:
            yield
        finally:
            for logger, (disabled, level) in zip(loggers, before, strict=True):
                logger.disabled, logger.level = disabled, level

    return quiet()


def _tdms_table(tdms, source: str) -> RawTable:
    columns: dict[str, RawColumn] = {}
    time = None
    length = None
    for group in tdms.groups():
        for channel in group.channels():
            data = np.asarray(channel[:], dtype=float)
            if length is None:
                length = data.size
            if data.size != length:
                continue  # channels at another rate: not this table's
            unit = channel.properties.get("unit_string") or None
            name = f"{group.name}/{channel.name}"
            _check_finite(data, name, np.arange(1, data.size + 1), source)
            columns[name] = RawColumn(name, unit, data, "channel properties")
            if time is None and "wf_increment" in channel.properties:
                with np.errstate(all="ignore"):
                    time = np.asarray(channel.time_track(), dtype=float)
                if not np.isfinite(time).all():
                    raise TableError(
                        "expected a finite time base (wf_increment, wf_start_offset), "
                        f"found {channel.properties.get('wf_increment')!r}, "
                        f"{channel.properties.get('wf_start_offset')!r}",
                        source=source,
                        field=name,
                    )
    if not columns:
        raise TableError("expected channels of samples, found none", source=source)
    return RawTable(source, columns, np.arange(1, length + 1), {}, "sample", time)
