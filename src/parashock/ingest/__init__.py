"""Import of raw test data: acquisition logs, film tables and test sheets to records.

- :mod:`~parashock.ingest.logs`: delimited text, ``.xlsx`` and NI ``.tdms`` logs read
  as tables (delimiter sniffed, decimal comma, preamble, units rows);
- :mod:`~parashock.ingest.timebase`: the log's clock, and the record's time zero
  (snatch-force peak, line stretch);
- :mod:`~parashock.ingest.film`: film tables (frames, averaged diameter readings)
  and the filling time read off the film;
- :mod:`~parashock.ingest.importer`: :func:`import_test` and
  :func:`import_campaign`.
"""

from parashock.ingest.film import Film, film_filling_time, read_film
from parashock.ingest.importer import (
    TIME_ZEROS,
    ImportResult,
    import_campaign,
    import_test,
    read_manifest,
    read_test_sheet,
)
from parashock.ingest.logs import RawColumn, RawTable, read_log
from parashock.ingest.timebase import find_line_stretch, find_snatch, log_time

__all__ = [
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
