"""Extraction of the input functions from test records (paper Section III).

One module per stage, in the order :func:`~parashock.extraction.pipeline.extract`
runs them:

- :mod:`~parashock.extraction.forcefit`: least-squares polynomial F(T);
- :mod:`~parashock.extraction.velocity`: v(T) from the impulse (Eq. 7) or the load's
  equation of motion;
- :mod:`~parashock.extraction.areafit`: smooth, monotone fit of the film's Sp(T);
- :mod:`~parashock.extraction.inflow`: the net inflow function, Eqs. 11-12, and its
  blend to phi(0) = 1 near T = 0;
- :mod:`~parashock.extraction.pipeline`: one record through all of it;
- :mod:`~parashock.extraction.fullopen`: the full-open area a film measures;
- :mod:`~parashock.extraction.joint`: the test's continuity model fitted to force
  and film together (the default extraction);
- :mod:`~parashock.extraction.bands`: bootstrap bands of the paper's extraction.
"""

from parashock.extraction.pipeline import (
    DEFAULT_GRID,
    EXTRACTION_COLUMNS,
    ExtractionResult,
    extract,
    extract_many,
)

__all__ = [
    "DEFAULT_GRID",
    "EXTRACTION_COLUMNS",
    "ExtractionResult",
    "extract",
    "extract_many",
]
