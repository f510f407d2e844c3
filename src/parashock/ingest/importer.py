"""Raw test data to records: a force (or acceleration) log, a film table, a test sheet.

:func:`import_test` turns the files a test produces into a record v1: the log's
clock shifted to the snatch-force peak (or line stretch, or kept), pre-trigger rows
dropped and counted, the load-cell offset removed on request, the film's frames on
the same clock, the test sheet's keys as the header, and the filling time from the
sheet or, failing that, from the film. :func:`import_campaign` does it for every
row of a manifest.

The parts live in their own modules, gathered here: the test sheet
(:mod:`~parashock.ingest.sheet`), the riser force of a log
(:mod:`~parashock.ingest.force`), a log read whole and its openings
(:mod:`~parashock.ingest.scan`), one test's record (:mod:`~parashock.ingest.record`)
and the campaign (:mod:`~parashock.ingest.campaign`).
"""

from parashock.exceptions import EventChoiceError
from parashock.ingest.campaign import MANIFEST_OPTIONS, import_campaign, read_manifest
from parashock.ingest.force import ACCELERATION_KINDS, ACCELERATION_UNITS

# ``X as X``: a name kept at this path, outside ``__all__`` (the classes are
# documented where they are defined)
from parashock.ingest.force import ACCELERATION_LIMIT as ACCELERATION_LIMIT
from parashock.ingest.record import TIME_ZEROS, import_events, import_test
from parashock.ingest.record import ImportResult as ImportResult
from parashock.ingest.scan import SCAN_OPTIONS as SCAN_OPTIONS
from parashock.ingest.scan import TARE_FREE_FALL as TARE_FREE_FALL
from parashock.ingest.scan import TARE_MIN_FALL as TARE_MIN_FALL
from parashock.ingest.scan import TARE_SPAN as TARE_SPAN
from parashock.ingest.scan import FlightLog as FlightLog
from parashock.ingest.scan import no_opening_error as no_opening_error
from parashock.ingest.scan import scan_log
from parashock.ingest.sheet import read_test_sheet

__all__ = [
    "TIME_ZEROS",
    "ACCELERATION_KINDS",
    "EventChoiceError",
    "scan_log",
    "import_events",
    "read_test_sheet",
    "import_test",
    "import_campaign",
    "ACCELERATION_UNITS",
    "read_manifest",
    "MANIFEST_OPTIONS",
]
