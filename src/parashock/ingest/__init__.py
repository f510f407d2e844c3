"""Import of raw test data: acquisition logs, film tables and test sheets to records.

- :mod:`~parashock.ingest.logs`: delimited text, ``.xlsx`` and NI ``.tdms`` logs read
  as tables (delimiter sniffed, decimal comma, preamble, units rows), through
  :mod:`~parashock.ingest.rawtables`, :mod:`~parashock.ingest.textlogs`,
  :mod:`~parashock.ingest.workbooks` and :mod:`~parashock.ingest.tdmslogs`;
- :mod:`~parashock.ingest.timebase`: the log's clock (of several, the strictly
  increasing one; whole seconds and a counter; Unix time made relative), and the
  record's time zero (snatch-force peak, line stretch), through
  :mod:`~parashock.ingest.clocktext`, :mod:`~parashock.ingest.clocks` and
  :mod:`~parashock.ingest.snatch`;
- :mod:`~parashock.ingest.events`: the openings of a whole-flight log (free fall,
  snatch, a load carried), each timed from its own snatch and cropped where the load
  settles;
- :mod:`~parashock.ingest.film`: film tables (frames, averaged diameter readings)
  and the filling time read off the film;
- :mod:`~parashock.ingest.importer`: :func:`import_test` and
  :func:`import_campaign`, through :mod:`~parashock.ingest.sheet` (the test sheet),
  :mod:`~parashock.ingest.force` (the riser force of a log),
  :mod:`~parashock.ingest.scan` (a log read whole), :mod:`~parashock.ingest.record`
  (one test to a record) and :mod:`~parashock.ingest.campaign` (a manifest).
"""

from parashock.ingest.events import Event, find_events, format_events
from parashock.ingest.film import Film, film_filling_time, read_film
from parashock.ingest.importer import (
    ACCELERATION_KINDS,
    TIME_ZEROS,
    FlightLog,
    ImportResult,
    import_campaign,
    import_events,
    import_test,
    read_manifest,
    read_test_sheet,
    scan_log,
)
from parashock.ingest.logs import RawColumn, RawTable, read_log
from parashock.ingest.timebase import (
    Clock,
    find_line_stretch,
    find_snatch,
    log_time,
    read_clock,
)

__all__ = [
    "ACCELERATION_KINDS",
    "Clock",
    "Event",
    "FlightLog",
    "find_events",
    "format_events",
    "import_events",
    "read_clock",
    "scan_log",
    "Film",
    "ImportResult",
    "RawColumn",
    "RawTable",
    "TIME_ZEROS",
    "film_filling_time",
    "find_line_stretch",
    "find_snatch",
    "import_campaign",
    "import_test",
    "log_time",
    "read_film",
    "read_log",
    "read_manifest",
    "read_test_sheet",
]
