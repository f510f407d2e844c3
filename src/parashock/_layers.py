"""The import rule of the package: which part may import which.

parashock is built in floors, from the ground up. A module may import from its own
floor and the floors below it, never from a floor above; nothing may form an import
circle (between modules, counting imports inside functions too); and no module
imports a private name (``_name``) from another module. The package's
``__init__`` and the ``__main__`` modules are entry points: they may import
anything, and no module imports them (``__version__`` comes from
:mod:`parashock._version`).

``tests/test_layers.py`` reads every module's imports with :mod:`ast` and holds the
code to this rule; ``docs/architecture.rst`` draws it.
"""

__all__ = ["LAYERS", "ENTRY_POINTS"]

LAYERS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    (
        "ground",
        (
            "_version",
            "_layers",
            "_lazy",
            "exceptions",
            "units",
            "atmosphere",
            "progress",
            "blasthreads",
            "interrupts",
        ),
        "errors and warnings, units, the standard atmosphere, the version, names "
        "loaded on first use, whether to show progress bars, BLAS in one thread for "
        "the fits, Ctrl-C remembered",
    ),
    (
        "vocabulary",
        ("conditions", "options", "data"),
        "test and design conditions and their grouping; every option of the method "
        "and the calibrated constants of the bands; where the shipped tables are",
    ),
    (
        "data",
        ("records", "functions"),
        "a test record and a pair of input functions: plain data",
    ),
    (
        "physics",
        ("physics",),
        "canopy geometry, included and apparent masses, the model's state terms",
    ),
    (
        "formats",
        ("io",),
        "every file format read and written: records, matrices, HDF5, datasets, "
        "function tables, histories",
    ),
    (
        "solvers and readers",
        ("forward", "ingest"),
        "the forward model (reference, batch, two-body); raw logger files",
    ),
    (
        "extraction",
        ("extraction",),
        "one record's functions: the paper's steps, the joint fit, the bands",
    ),
    (
        "methods",
        ("averaging", "baselines", "stage_baselines", "cluster"),
        "averaging into a unique pair; the classic methods (and per reefed stage); "
        "the Dask cluster",
    ),
    (
        "validation",
        ("intervals", "validation", "validation_stages", "prediction"),
        "grouped leave-out, CV+ intervals, Table 1, a design's interval",
    ),
    (
        "studies",
        ("sweeps", "synth", "design"),
        "design sweeps; synthetic records, logs and flights; reefing design",
    ),
    ("figures", ("plots",), "one module per figure family; matplotlib only here"),
    ("reports", ("reports",), "a campaign's validation as one self-contained HTML page"),
    ("command line", ("cli",), "one module per subcommand, on the library"),
)
"""The floors, bottom first: ``(name, parts, what they own)``. A part is a top-level
module or subpackage of ``parashock``."""

ENTRY_POINTS = ("parashock", "parashock.__main__", "parashock.data.__main__")
"""Modules outside the floors: they may import anything; nothing imports them."""
