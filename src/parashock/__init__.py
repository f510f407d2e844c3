"""parashock: parachute opening-shock analysis.

Test records -> force fit -> impulse velocity -> canopy geometry -> inflow function
-> averaging into near-unique functions -> forward solver -> validation and
prediction.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("parashock")
except PackageNotFoundError:  # pragma: no cover - running from a bare source tree
    __version__ = "0+unknown"

from parashock.conditions import Conditions
from parashock.io import (
    Dataset,
    TestMatrix,
    TestRecord,
    make_record,
    read_dataset,
    read_matrix,
    read_record,
    write_dataset,
    write_matrix,
    write_record,
)

__all__ = [
    "__version__",
    "Conditions",
    "Dataset",
    "TestMatrix",
    "TestRecord",
    "make_record",
    "read_dataset",
    "read_matrix",
    "read_record",
    "write_dataset",
    "write_matrix",
    "write_record",
]
