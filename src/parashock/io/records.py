"""Reading a CSV that may be either a record or a test matrix."""

from __future__ import annotations

import re
from pathlib import Path

from parashock.exceptions import (
    HeaderError,
)
from parashock.io.csvtext import RECORD_MAGIC, check_text, read_bytes, split_row
from parashock.io.matrix_csv import TestMatrix, parse_matrix
from parashock.io.record_csv import parse_record
from parashock.records import TestRecord

__all__ = ["read_csv_file"]

_RECORD_START = re.compile(rb"(?:\xef\xbb\xbf)?\s*#")
"""A record's first non-blank line is a comment line (its magic)."""


def read_csv_file(path) -> TestRecord | TestMatrix:
    """Read a CSV that is either a record or a test matrix, telling them apart.

    A record starts with ``# parashock record``; a matrix's first row is a header
    with a ``test_id`` column.
    """
    path = Path(path)
    raw = read_bytes(path)
    if _RECORD_START.match(raw):
        return parse_record(raw, source=str(path))  # in bulk: records can be long
    text = check_text(raw, str(path))
    first = next((s.strip() for s in text.splitlines() if s.strip()), "")
    labels = [c.strip().lower() for c in split_row(first)]
    if "test_id" in labels:
        return parse_matrix(text, source=str(path))
    raise HeaderError(
        f"expected a record (first line '{RECORD_MAGIC}') or a test matrix (a header row "
        f"with a test_id column), found '{first[:60]}'",
        source=str(path),
        line=1,
    )
