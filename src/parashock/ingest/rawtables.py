"""The table a raw log is read as, whatever its format, and its columns' names.

Owns :class:`RawColumn` and :class:`RawTable` (each column's values as read, with the
line of each row, so that every later error can name the line at fault), the
folding of names for matching, the split of a label into its name and unit, and
the finiteness check every reader makes of its numbers. The readers are
:mod:`~parashock.ingest.textlogs`, :mod:`~parashock.ingest.workbooks` and
:mod:`~parashock.ingest.tdmslogs`; :func:`~parashock.ingest.logs.read_log` picks one.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from parashock.exceptions import MissingFieldError, TableError

__all__ = ["RawColumn", "RawTable", "fold_name", "split_label", "check_finite", "LABEL"]

#: A column label with its unit: ``name [unit]`` or ``name (unit)``. The name is
#: empty or ends in a non-space character and the spaces around it are possessive,
#: so that a match takes a time linear in the label, however long a damaged cell's
#: run of spaces (the same labels and groups as a lazy name between ``\s*``).
LABEL = re.compile(r"^\s*+((?:.*?\S)?)\s*+(?:\[([^\[\]]*)\]|\(([^()]*)\))\s*$")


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
    match = LABEL.match(label)
    name, unit = (label.strip(), None)
    if match and match.group(1):
        name = match.group(1)
        unit = match.group(2) if match.group(2) is not None else match.group(3)
    if unit is None and unit_row:
        text = unit_row.strip()
        inner = re.match(r"^[\[(](.*)[\])]$", text)
        unit = inner.group(1) if inner else text
    return name, (unit.strip() if unit is not None and unit.strip() else None)


def check_finite(values: np.ndarray, name: str, lines, source: str) -> None:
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
