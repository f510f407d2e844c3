"""The rows of a sweep written chunk by chunk, and their units.

Owns the kind of quantity of every column (:data:`COLUMN_KINDS`), the columns' SI
units, the rows relabelled in imperial or SI units (:func:`labelled`), and
:class:`Writer`, which appends the rows to Parquet (units in the schema's metadata),
CSV or HDF5 (units as each dataset's attribute).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from parashock.exceptions import OptionsError
from parashock.sweeps.spec import VARIABLE

__all__ = [
    "COLUMN_KINDS",
    "OUTPUT_SUFFIXES",
    "si_units",
    "labelled",
    "Writer",
    "check_writer",
]


#: The kind of quantity of each column a sweep writes.
COLUMN_KINDS = {
    **VARIABLE,
    "max_force": "force",
    "max_force_low": "force",
    "max_force_high": "force",
    "peak_time": "time",
    "filling_time": "time",
    "opening_force_factor": "dimensionless",
}


def si_units(columns) -> dict[str, str]:
    """The SI unit of each column of a sweep's rows (``""`` for plain numbers)."""
    from parashock.units import unit_table

    table = unit_table("si")
    return {c: table[COLUMN_KINDS[c]] for c in columns if c in COLUMN_KINDS}


def labelled(frame: pd.DataFrame, units: str | None) -> pd.DataFrame:
    """The rows in ``units`` (``"imperial"``/``"si"``), each name with its unit."""
    if units is None:
        return frame
    from parashock.units import from_si, unit_table

    table = unit_table(units)
    out = {}
    for name in frame.columns:
        kind = COLUMN_KINDS.get(name)
        if kind is None or kind == "dimensionless":
            out[name] = frame[name]
        else:
            unit = table[kind]
            out[f"{name} [{unit}]"] = from_si(frame[name].to_numpy(dtype=float), unit, kind)
    return pd.DataFrame(out)


class Writer:
    """Rows appended chunk by chunk to Parquet, CSV or HDF5."""

    def __init__(self, path: Path):
        self.path = path
        self.suffix = path.suffix.lower()
        self.parquet = None
        self.h5 = None
        self.rows = 0

    def write(self, frame: pd.DataFrame) -> None:
        """Append the rows of ``frame``."""
        if self.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(frame, preserve_index=False)
            if self.parquet is None:
                units = json.dumps(si_units(frame.columns))
                schema = table.schema.with_metadata({"parashock_units": units})
                self.parquet = pq.ParquetWriter(self.path, schema)
            self.parquet.write_table(table.cast(self.parquet.schema))
        elif self.suffix == ".csv":
            frame.to_csv(
                self.path,
                mode="a",
                header=self.rows == 0,
                index=False,
                float_format="%.17g",
            )
        else:
            self._write_h5(frame)
        self.rows += len(frame)

    def _write_h5(self, frame: pd.DataFrame) -> None:
        import h5py

        if self.h5 is None:
            self.h5 = h5py.File(self.path, "w")
            group = self.h5.create_group("sweep")
            units = si_units(frame.columns)
            for name in frame.columns:
                numeric = pd.api.types.is_numeric_dtype(frame[name])
                kind = "f8" if numeric else h5py.string_dtype()
                if name == "case":
                    kind = "i8"
                data = group.create_dataset(name, shape=(0,), maxshape=(None,), dtype=kind)
                data.attrs["unit"] = units.get(name, "")
        group = self.h5["sweep"]
        for name in frame.columns:
            data = group[name]
            data.resize((self.rows + len(frame),))
            numeric = pd.api.types.is_numeric_dtype(frame[name])
            data[self.rows :] = frame[name].to_numpy(dtype=None if numeric else object)

    def close(self) -> None:
        """Close the file (the CSV needs nothing)."""
        if self.parquet is not None:
            self.parquet.close()
        if self.h5 is not None:
            self.h5.close()


OUTPUT_SUFFIXES = (".parquet", ".csv", ".h5")


def check_writer(path: Path) -> None:
    """Refuse an output the sweep cannot write (its suffix, or no pyarrow)."""
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        raise OptionsError(
            f"--out: expected RESULTS.parquet, .csv or .h5, found '{path.name}'"
        )
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise OptionsError(
                "--out .parquet needs pyarrow: pip install 'parashock[distributed]' "
                "(or write .csv or .h5)"
            ) from None
