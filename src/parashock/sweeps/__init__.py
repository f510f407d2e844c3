"""Design sweeps and Monte Carlo dispersions: many cases through the batch solver.

Loads analysts run dispersions: weight, velocity, altitude, trajectory angle and
canopy size drawn from distributions, thousands to millions of cases, to find the
design opening load and its probability. :func:`sweep` takes the cases from a test
matrix (a design table) or from a Monte Carlo specification (:func:`read_spec`),
solves them in chunks with the batch solver, in process or on a Dask cluster
(``workers`` local processes, or an existing scheduler by address), and writes one
row per case, chunk by chunk, so that memory stays flat with the case count.

The batch solver's result for a case does not depend on the other cases of its
batch (fixed steps per case, element-wise arithmetic), so the rows are
bit-identical whatever the chunk size, the number of workers or the scheduler.

A Monte Carlo specification (TOML)::

    cases = 100000
    seed = 1
    sampling = "lhs"            # "random", "lhs" or "sobol" (scipy.stats.qmc)

    [nominal]                   # the record header keys of the design
    nominal_diameter = "35 ft"
    suspended_weight = "600 lbf"
    snatch_velocity = "250 ft/s"
    altitude = "5000 ft"

    [vary.suspended_weight]     # one table per dispersed quantity
    distribution = "normal"
    mean = "600 lbf"            # default: the nominal value
    std = "30 lbf"

    [vary.snatch_velocity]
    distribution = "uniform"
    low = "220 ft/s"
    high = "280 ft/s"

Distributions: ``normal`` (``mean``, ``std``), ``uniform`` (``low``, ``high``),
``lognormal`` (``median``, ``sigma``: the standard deviation of ln x, a plain
number), ``triangular`` (``low``, ``mode``, ``high``) and ``list`` (``values``, and
optional ``weights``).

The parts: the specification (:mod:`~parashock.sweeps.spec`), its sampling
(:mod:`~parashock.sweeps.sampling`), the engine that runs the chunks
(:mod:`~parashock.sweeps.engine`) and the writers of the rows
(:mod:`~parashock.sweeps.writers`).
"""

from parashock.sweeps.engine import DEFAULT_CHUNK, SWEEP_COLUMNS, SweepSummary, sweep

# ``X as X``: a name kept at this path, outside ``__all__``
from parashock.sweeps.engine import PERCENTILES as PERCENTILES
from parashock.sweeps.sampling import sample
from parashock.sweeps.spec import DISTRIBUTIONS, SAMPLINGS, Distribution, Spec, read_spec
from parashock.sweeps.spec import VARIABLE as VARIABLE
from parashock.sweeps.writers import COLUMN_KINDS as COLUMN_KINDS
from parashock.sweeps.writers import OUTPUT_SUFFIXES as OUTPUT_SUFFIXES
from parashock.sweeps.writers import labelled as labelled
from parashock.sweeps.writers import si_units as si_units

__all__ = [
    "DISTRIBUTIONS",
    "SAMPLINGS",
    "SWEEP_COLUMNS",
    "Distribution",
    "Spec",
    "read_spec",
    "sample",
    "sweep",
    "SweepSummary",
    "DEFAULT_CHUNK",
]
