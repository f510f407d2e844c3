"""A campaign of tests imported from a manifest, one row per test.

Owns the manifest (:func:`read_manifest`: a CSV of ``log``, ``film``, ``conditions``
and the options of :func:`~parashock.ingest.record.import_test` per row) and
:func:`import_campaign`, which imports every row, stopping at a bad test or leaving
it out and reporting it.
"""

from __future__ import annotations

import math
from pathlib import Path

from parashock.exceptions import EventChoiceError, FileFormatError, InputError
from parashock.ingest.record import import_test

__all__ = ["MANIFEST_OPTIONS", "read_manifest", "import_campaign"]

#: Columns a manifest row may give, beside its files: the options of import_test.
MANIFEST_OPTIONS = (
    "force_column",
    "acceleration_column",
    "acceleration_unit",
    "acceleration_kind",
    "counter_column",
    "event",
    "duration",
    "force_unit",
    "force_scale",
    "time_column",
    "sample_rate",
    "log_start",
    "sheet",
    "frame_rate",
    "frame_zero",
    "skip_bad_frames",
    "time_zero",
    "tare",
)


def read_manifest(path) -> list[dict]:
    """The rows of a campaign manifest: ``log``, ``film``, ``conditions`` and options.

    Paths are relative to the manifest's folder; an empty cell is absent.
    """
    import csv

    from parashock.io.csvtext import read_text

    path = Path(path)
    lines = read_text(path).splitlines()
    try:
        rows = list(csv.DictReader(lines))
    except csv.Error as exc:
        raise FileFormatError(
            f"expected a CSV table, found: {exc}", source=str(path)
        ) from None
    header = list(rows[0]) if rows else []
    if not rows or None in header or ("log" not in header and "force" not in header):
        raise FileFormatError(
            "expected a CSV with a 'log' column (and 'film', 'conditions'), found "
            + (", ".join(f"'{c}'" for c in header if c is not None) if rows else "no rows"),
            source=str(path),
        )
    known = {"log", "force", "film", "conditions", "test_id", *MANIFEST_OPTIONS}
    unknown = [c for c in header if c and c not in known]
    if unknown:
        raise FileFormatError(
            f"expected columns among {', '.join(sorted(known))}, found "
            + ", ".join(unknown),
            source=str(path),
            line=1,
        )
    out = []
    for number, row in enumerate(rows, start=2):
        if None in row:
            raise FileFormatError(
                f"expected at most {len(header)} cells (the header's), found "
                f"{len(header) + len(row[None])}",
                source=str(path),
                line=number,
            )
        cells = {k: v.strip() for k, v in row.items() if k and v and v.strip()}
        entry = {"line": number}
        for key in ("log", "force", "film", "conditions"):
            if key in cells:
                entry["force" if key == "log" else key] = path.parent / cells.pop(key)
        if "force" not in entry:
            raise FileFormatError(
                "expected a log file, found an empty cell",
                source=str(path),
                line=number,
                field="log",
            )
        if "tare" in cells:
            cells["tare"] = cells["tare"].lower() in ("1", "true", "yes")
        if "skip_bad_frames" in cells:
            cells["skip_bad_frames"] = _flag(
                cells["skip_bad_frames"], path, number, "skip_bad_frames"
            )
        if "frame_zero" in cells:
            try:
                cells["frame_zero"] = float(cells["frame_zero"])
            except ValueError:
                raise FileFormatError(
                    f"expected a frame number, found '{cells['frame_zero']}'",
                    source=str(path),
                    line=number,
                    field="frame_zero",
                ) from None
            if not math.isfinite(cells["frame_zero"]):
                raise FileFormatError(
                    f"expected a finite frame number, found '{cells['frame_zero']}'",
                    source=str(path),
                    line=number,
                    field="frame_zero",
                )
        if "test_id" in cells:
            entry["fields"] = {"test_id": cells.pop("test_id")}
        entry.update(cells)
        out.append(entry)
    return out


_TRUE = ("1", "true", "yes")
_FALSE = ("0", "false", "no")


def _flag(text: str, path: Path, line: int, column: str) -> bool:
    """A manifest cell that is true or false (``true``/``false``, ``yes``/``no``, 1/0)."""
    word = text.strip().lower()
    if word not in _TRUE + _FALSE:
        raise FileFormatError(
            f"expected true or false, found '{text}'",
            source=str(path),
            line=line,
            field=column,
        )
    return word in _TRUE


def import_campaign(manifest, *, skip_bad: bool = False, progress: bool = False, **options):
    """Import every test of a manifest.

    Parameters
    ----------
    manifest : str or pathlib.Path
        CSV with one row per test (:func:`read_manifest`).
    skip_bad : bool, optional
        Leave out a test whose files are bad and report it, rather than stop.
    progress : bool, optional
        Show a progress bar.
    **options
        Defaults for every row (a row's own cells win).

    Returns
    -------
    tuple
        ``(records, failures)``: the records, and ``(manifest line, message)`` of
        each test left out.
    """
    from tqdm import tqdm

    rows = read_manifest(manifest)
    records, failures = [], []
    bar = tqdm(
        rows, disable=None if progress else True, desc="import", unit="test", leave=False
    )
    for row in bar:
        line = row.pop("line")
        arguments = {**options, **row}
        try:
            records.append(import_test(**arguments))
        except InputError as exc:
            text = str(exc)
            if isinstance(exc, EventChoiceError):
                text = text.replace(
                    "with --event N, or --event all --out DIR",
                    "in the row's 'event' column (a number)",
                )
            if not skip_bad:
                raise InputError(f"{manifest} line {line}: {text}") from None
            failures.append((line, text))
    ids = [r.test_id for r in records]
    twice = sorted({i for i in ids if ids.count(i) > 1})
    if twice:
        raise InputError(
            f"{manifest}: expected one row per test, found test ids twice: "
            + ", ".join(twice)
        )
    return records, failures
