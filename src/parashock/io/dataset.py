"""Datasets: folders of record CSVs and test matrices, or one HDF5 file.

:func:`read_dataset` accepts any mix of folders, CSV files and ``.h5`` files and
returns a :class:`Dataset`, which iterates over every test (records first, then the
rows of the test matrices). :func:`write_dataset` writes one back as a folder or as
an HDF5 file; the two directions are lossless.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from parashock.exceptions import FileFormatError, InputError, OutputError
from parashock.io.atomic import check_not_input, write_files
from parashock.io.csvtext import safe_name
from parashock.io.hdf5 import is_hdf5_path, read_hdf5, write_hdf5
from parashock.io.matrix_csv import TestMatrix, format_matrix
from parashock.io.record_write import format_record
from parashock.io.records import read_csv_file
from parashock.records import TestRecord

__all__ = ["Dataset", "read_dataset", "write_dataset", "dataset_files"]


@dataclass
class Dataset:
    """Records and test matrices read together.

    Attributes
    ----------
    records : list of TestRecord
        Records with histories.
    matrices : list of TestMatrix
        Test matrices (peak-only results).
    skipped : list of tuple
        ``(path, message)`` of files left out by ``skip_bad=True``.
    inputs : list of pathlib.Path
        Every file and folder that was read.
    """

    records: list[TestRecord] = field(default_factory=list)
    matrices: list[TestMatrix] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    inputs: list[Path] = field(default_factory=list)

    def __iter__(self) -> Iterator[TestRecord]:
        """Every test: the records, then each matrix's rows."""
        yield from self.records
        for matrix in self.matrices:
            yield from matrix.records

    def __len__(self) -> int:
        return len(self.records) + sum(len(m.records) for m in self.matrices)

    @property
    def tests(self) -> list[TestRecord]:
        """Every test as a list (records, then matrix rows)."""
        return list(self)

    def by_id(self, test_id: str) -> TestRecord:
        """The test with ``test_id``."""
        for record in self:
            if record.test_id == test_id:
                return record
        raise KeyError(test_id)


def dataset_files(paths: Iterable) -> list[Path]:
    """Expand folders into their ``.csv``/``.h5`` files (sorted), keep files as given."""
    files: list[Path] = []
    for item in paths:
        path = Path(item)
        if path.is_dir():
            found = sorted(
                p
                for p in path.iterdir()
                if p.is_file() and p.suffix.lower() in {".csv", ".h5", ".hdf5"}
            )
            if not found:
                raise FileFormatError(
                    "expected a folder holding record CSVs or .h5 files, found none",
                    source=str(path),
                )
            files.extend(found)
        elif path.exists():
            files.append(path)
        else:
            raise FileFormatError("file or folder not found", source=str(path))
    return files


def read_dataset(paths, *, skip_bad: bool = False) -> Dataset:
    """Read records and test matrices from folders, CSV files and HDF5 files.

    Parameters
    ----------
    paths : str, pathlib.Path or iterable of them
        Folders (their ``.csv`` and ``.h5`` files are read, sorted by name), record
        or matrix CSV files, and parashock ``.h5`` files.
    skip_bad : bool, optional
        Leave out files that cannot be read, listing them in ``Dataset.skipped``,
        instead of raising on the first.

    Returns
    -------
    Dataset

    Raises
    ------
    InputError
        A file cannot be read (unless ``skip_bad``), or two tests share a test id.
    """
    if isinstance(paths, str | Path):
        paths = [paths]
    paths = [Path(p) for p in paths]
    dataset = Dataset(inputs=list(paths))
    for path in dataset_files(paths):
        dataset.inputs.append(path)
        try:
            if is_hdf5_path(path):
                records, matrices = read_hdf5(path)
                dataset.records.extend(records)
                dataset.matrices.extend(matrices)
            else:
                item = read_csv_file(path)
                if isinstance(item, TestMatrix):
                    dataset.matrices.append(item)
                else:
                    dataset.records.append(item)
        except InputError as exc:
            if not skip_bad:
                raise
            dataset.skipped.append((str(path), str(exc)))
    seen: dict[str, str] = {}
    for record in dataset:
        if record.test_id in seen:
            raise InputError(
                f"expected unique test ids, found '{record.test_id}' also in "
                f"{seen[record.test_id]}",
                source=record.source,
                field="test_id",
            )
        seen[record.test_id] = record.source or "?"
    return dataset


def write_dataset(dataset: Dataset, out, *, inputs: Iterable = ()) -> list[Path]:
    """Write a dataset as one HDF5 file (``.h5`` path) or as a folder of CSVs.

    Parameters
    ----------
    dataset : Dataset
        What to write.
    out : str or pathlib.Path
        ``FILE.h5`` or a folder. Every file is written whole (temp file, then
        rename); a folder's files are all staged before the first is moved in.
    inputs : iterable of path-like, optional
        Input files and folders that must not be written over (besides
        ``dataset.inputs``).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    OutputError
        If the output would overwrite an input or land in an input folder.
    """
    out = Path(out)
    protected = [*dataset.inputs, *map(Path, inputs)]
    if is_hdf5_path(out):
        check_not_input([out], protected)
        return [write_hdf5(dataset.records, dataset.matrices, out)]
    names: dict[str, object] = {}
    for record in dataset.records:
        names.setdefault(f"{safe_name(record.test_id)}.csv", []).append(record)
    for matrix in dataset.matrices:
        names.setdefault(f"{safe_name(matrix.name)}.csv", []).append(matrix)
    clash = [name for name, items in names.items() if len(items) > 1]
    if clash:
        raise OutputError(
            f"expected one file per test or matrix, found several named '{clash[0]}'",
            source=str(out),
        )
    check_not_input([out, *(out / n for n in names)], protected)
    writers = {}
    for name, (item,) in names.items():
        text = format_record(item) if isinstance(item, TestRecord) else format_matrix(item)
        writers[name] = lambda p, text=text: p.write_text(text, encoding="utf-8")
    return write_files(out, writers)
