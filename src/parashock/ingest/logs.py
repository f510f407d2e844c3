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

The result, :class:`~parashock.ingest.rawtables.RawTable`, holds each column's
values as read (numbers, or text for clock times) with the line of each row, so that
every later error can name the line at fault.

The readers live in their own modules, gathered here: the table and its columns'
names (:mod:`~parashock.ingest.rawtables`), text logs
(:mod:`~parashock.ingest.textlogs`), workbooks (:mod:`~parashock.ingest.workbooks`)
and TDMS files (:mod:`~parashock.ingest.tdmslogs`); :func:`read_log` picks one by
the file's suffix.
"""

from __future__ import annotations

from pathlib import Path

from parashock.exceptions import FileFormatError
from parashock.ingest.rawtables import RawColumn as RawColumn
from parashock.ingest.rawtables import RawTable as RawTable
from parashock.ingest.rawtables import fold_name, split_label
from parashock.ingest.tdmslogs import read_tdms
from parashock.ingest.textlogs import MAX_LINE_LENGTH, SNIFF_LINES, is_unit, read_text_log
from parashock.ingest.workbooks import read_workbook

__all__ = [
    "read_log",
    "fold_name",
    "is_unit",
    "split_label",
    "SNIFF_LINES",
    "MAX_LINE_LENGTH",
]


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
        return read_tdms(path)
    if suffix in (".xlsx", ".xlsm"):
        return read_workbook(path, sheet)
    return read_text_log(path)
