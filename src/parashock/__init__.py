"""parashock: parachute opening-shock analysis.

The data's way through the package, one module per stage:

record (:mod:`parashock.io`) -> force fit (:mod:`~parashock.extraction.forcefit`)
-> impulse velocity (:mod:`~parashock.extraction.velocity`, Eq. 7) -> canopy
geometry (:mod:`~parashock.physics.geometry`, Eqs. 8-10, 20-21) -> inflow
(:mod:`~parashock.extraction.inflow`, Eqs. 11-12) -> averaging
(:mod:`~parashock.averaging`) -> forward solver (:mod:`parashock.forward`, Eqs. 2-5,
13-14, 16-19) -> validation and prediction (:mod:`~parashock.validation`).
"""

from parashock._version import __version__
from parashock.averaging import DerivedFunctions, derive
from parashock.baselines import knacke, pflanz
from parashock.conditions import Conditions
from parashock.extraction import ExtractionResult, extract, extract_many
from parashock.forward.batch import solve_batch
from parashock.forward.reference import solve
from parashock.forward.twobody import ElasticLines, nylon_lines
from parashock.functions import InputFunctions
from parashock.ingest import import_campaign, import_test, read_film, read_log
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
from parashock.io.tables import read_functions, write_functions
from parashock.options import BandOptions, ExtractionOptions, ModelOptions
from parashock.physics.geometry import CanopyGeometry
from parashock.sweeps import read_spec, sweep
from parashock.validation import ValidationReport, leave_one_out, validate

__all__ = [
    "__version__",
    "BandOptions",
    "CanopyGeometry",
    "Conditions",
    "Dataset",
    "DerivedFunctions",
    "ElasticLines",
    "ExtractionOptions",
    "ExtractionResult",
    "InputFunctions",
    "ModelOptions",
    "TestMatrix",
    "TestRecord",
    "ValidationReport",
    "derive",
    "extract",
    "extract_many",
    "import_campaign",
    "import_test",
    "knacke",
    "leave_one_out",
    "make_record",
    "nylon_lines",
    "pflanz",
    "read_dataset",
    "read_film",
    "read_log",
    "read_functions",
    "read_matrix",
    "read_record",
    "solve",
    "solve_batch",
    "sweep",
    "read_spec",
    "validate",
    "write_dataset",
    "write_functions",
    "write_matrix",
    "write_record",
]
