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
  (one test to a record) and :mod:`~parashock.ingest.campaign` (a manifest);
- :mod:`~parashock.ingest.choices`: the words the import's options take.

The names below load their modules on first use.
"""

from parashock._lazy import attach as _attach

_NAMES = {
    "Event": "parashock.ingest.events",
    "find_events": "parashock.ingest.events",
    "format_events": "parashock.ingest.events",
    "Film": "parashock.ingest.film",
    "film_filling_time": "parashock.ingest.film",
    "read_film": "parashock.ingest.film",
    "ACCELERATION_KINDS": "parashock.ingest.choices",
    "TIME_ZEROS": "parashock.ingest.choices",
    "FlightLog": "parashock.ingest.importer",
    "ImportResult": "parashock.ingest.importer",
    "import_campaign": "parashock.ingest.importer",
    "import_events": "parashock.ingest.importer",
    "import_test": "parashock.ingest.importer",
    "read_manifest": "parashock.ingest.importer",
    "read_test_sheet": "parashock.ingest.importer",
    "scan_log": "parashock.ingest.importer",
    "RawColumn": "parashock.ingest.logs",
    "RawTable": "parashock.ingest.logs",
    "read_log": "parashock.ingest.logs",
    "Clock": "parashock.ingest.timebase",
    "find_line_stretch": "parashock.ingest.timebase",
    "find_snatch": "parashock.ingest.timebase",
    "log_time": "parashock.ingest.timebase",
    "read_clock": "parashock.ingest.timebase",
}
"""Each public name and the module it comes from, loaded on first use (so that a
module of the package, such as :mod:`~parashock.ingest.choices`, loads without
the readers' libraries)."""

__getattr__, __dir__ = _attach(__name__, _NAMES, globals())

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
