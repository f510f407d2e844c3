"""``parashock convert``: a dataset between a folder of CSVs and one HDF5 file."""

from __future__ import annotations

from pathlib import Path

from parashock.cli._common import UsageError, count, register


def _configure(p):
    p.add_argument(
        "dataset", nargs="+", help="record CSVs, test matrices, folders, .h5 files"
    )
    p.add_argument("--out", required=True, help="FILE.h5 or a folder of CSVs")


def _run(args) -> int:
    from parashock.io import read_dataset, write_dataset

    dataset = read_dataset(args.dataset)
    if not dataset.records and not dataset.matrices:
        raise UsageError(
            f"expected records or test matrices in {', '.join(args.dataset)}, found none"
        )
    written = write_dataset(dataset, Path(args.out))
    records = count(len(dataset.records), "record")
    matrices = count(len(dataset.matrices), "test matrix", "test matrices")
    files = count(len(written), "file")
    print(f"converted {records} and {matrices} ({files})")
    return 0


register(
    "convert",
    "convert a dataset between a folder of CSVs and one HDF5 file",
    _configure,
    _run,
)
