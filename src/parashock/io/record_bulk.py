"""The bulk path of the record reader: a well-formed table parsed in one go.

The line-by-line reader (:mod:`parashock.io.record_csv`) names the line at fault;
on a well-formed record's long table this path reads the same numbers with pandas'
C parser, chunk by chunk, in memory bounded by the file's. Either it returns the
whole table, or ``None`` and the caller parses line by line.
"""

from __future__ import annotations

import io
import warnings

import numpy as np
import pandas as pd

__all__ = ["numeric_body", "samples_valid", "bad_area"]

_NUMERIC_BYTES = np.zeros(256, dtype=bool)
_NUMERIC_BYTES[np.frombuffer(b"0123456789.,eE+- \t\r\n", dtype=np.uint8)] = True
_BLOCK = 1 << 22  # bytes checked at a time: bounded temporaries on long records
_CHUNK_ROWS = 1 << 17  # rows parsed at a time, into one preallocated array


def numeric_body(raw: bytes, offset: int, width: int) -> np.ndarray | None:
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


def samples_valid(array: np.ndarray, canon: list[str]) -> bool:
    """Time present and strictly increasing; areas and diameters valid (see bad_area)."""
    time = array[:, canon.index("time")]
    if np.isnan(time).any() or np.any(np.diff(time) <= 0):
        return False
    for key in ("projected_area", "projected_diameter"):
        if key in canon and bad_area(array[:, canon.index(key)]) is not None:
            return False
    return True


def bad_area(column: np.ndarray) -> int | None:
    """The first bad cell of a ``projected_area``/``projected_diameter`` column, or None.

    A cell is bad when it is negative, or zero after the column's first value > 0:
    a zero reads "no canopy to see yet" (line stretch, the frames before the canopy
    shows), never a canopy that vanished in the fill. Empty cells (NaN) are missing
    values; a non-finite number never reaches here (the readers refuse it).

    Parameters
    ----------
    column : numpy.ndarray
        The column's values in its unit (NaN for an empty cell).

    Returns
    -------
    int or None
        The row of the first bad cell.
    """
    negative = column < 0
    positive = column > 0
    zero_after = (column == 0) & (np.cumsum(positive) > 0)
    bad = np.flatnonzero(negative | zero_after)
    return int(bad[0]) if bad.size else None
