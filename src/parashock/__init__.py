"""parashock: parachute opening-shock analysis.

The data's way through the package, one module per stage:

record (:mod:`parashock.io`) -> force fit (:mod:`~parashock.extraction.forcefit`)
-> impulse velocity (:mod:`~parashock.extraction.velocity`, Eq. 7) -> canopy
geometry (:mod:`~parashock.physics.geometry`, Eqs. 8-10, 20-21) -> inflow
(:mod:`~parashock.extraction.inflow`, Eqs. 11-12) -> averaging
(:mod:`~parashock.averaging`) -> forward solver (:mod:`parashock.forward`, Eqs. 2-5,
13-14, 16-19) -> validation and prediction (:mod:`~parashock.validation`).

The names below load their modules on first use (``ps.extract`` imports the
extraction), so that ``import parashock`` and the command line start at once and
an interrupt during the start is the command line's to take.
"""

from parashock._lazy import attach as _attach
from parashock._version import __version__

_NAMES = {
    "DerivedFunctions": "parashock.averaging",
    "derive": "parashock.averaging",
    "knacke": "parashock.baselines",
    "pflanz": "parashock.baselines",
    "Conditions": "parashock.conditions",
    "ReefedStage": "parashock.conditions",
    "balance_reefing": "parashock.design",
    "reefing_for_limit": "parashock.design",
    "StagedExtraction": "parashock.extraction",
    "extract_stages": "parashock.extraction",
    "solve_staged": "parashock.forward.staged",
    "solve_staged_batch": "parashock.forward.staged_batch",
    "staged_pflanz": "parashock.stage_baselines",
    "ExtractionResult": "parashock.extraction",
    "extract": "parashock.extraction",
    "extract_many": "parashock.extraction",
    "solve_batch": "parashock.forward.batch",
    "solve": "parashock.forward.reference",
    "ElasticLines": "parashock.forward.twobody",
    "nylon_lines": "parashock.forward.twobody",
    "InputFunctions": "parashock.functions",
    "import_campaign": "parashock.ingest",
    "import_test": "parashock.ingest",
    "read_film": "parashock.ingest",
    "read_log": "parashock.ingest",
    "Dataset": "parashock.io",
    "TestMatrix": "parashock.io",
    "TestRecord": "parashock.io",
    "make_record": "parashock.io",
    "read_dataset": "parashock.io",
    "read_matrix": "parashock.io",
    "read_record": "parashock.io",
    "write_dataset": "parashock.io",
    "write_matrix": "parashock.io",
    "write_record": "parashock.io",
    "read_functions": "parashock.io.tables",
    "write_functions": "parashock.io.tables",
    "BandOptions": "parashock.options",
    "ExtractionOptions": "parashock.options",
    "ModelOptions": "parashock.options",
    "CanopyGeometry": "parashock.physics.geometry",
    "report": "parashock.reports",
    "read_spec": "parashock.sweeps",
    "sweep": "parashock.sweeps",
    "ValidationReport": "parashock.validation",
    "leave_one_out": "parashock.validation",
    "validate": "parashock.validation",
}
"""Each top-level name and the module it comes from."""


__getattr__, __dir__ = _attach(__name__, _NAMES, globals())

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
    "ReefedStage",
    "StagedExtraction",
    "balance_reefing",
    "reefing_for_limit",
    "extract_stages",
    "solve_staged",
    "solve_staged_batch",
    "staged_pflanz",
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
    "report",
    "validate",
    "write_dataset",
    "write_functions",
    "write_matrix",
    "write_record",
]
