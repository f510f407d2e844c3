"""Time bases of raw logs, rates, and the time zero of a record (the snatch).

A log's clock may be a numeric column with its unit, a clock string
(``12:46:12.269``) or a date-time (``2020-11-11 13:25:02.320``), whole seconds
plus a sample index within the second, a TDMS waveform's own time track, or
nothing (then the sample rate makes it). :func:`log_time` reads any of them to
seconds on the log's clock.

The record's time zero is the snatch-force peak (the format's definition of
T = 0): :func:`find_snatch` finds the first prominent local maximum of the force,
:func:`find_line_stretch` the threshold crossing on the rise before it.

The names live in three modules, gathered here: times and rates as text
(:mod:`~parashock.ingest.clocktext`), the log's clock
(:mod:`~parashock.ingest.clocks`) and the snatch (:mod:`~parashock.ingest.snatch`).
"""

# ``X as X``: a name kept at this path, outside ``__all__``
from parashock.ingest.clocks import EPOCH_LIMIT as EPOCH_LIMIT
from parashock.ingest.clocks import EPOCH_THRESHOLD as EPOCH_THRESHOLD
from parashock.ingest.clocks import (
    TIME_NAMES,
    Clock,
    log_time,
    read_clock,
)
from parashock.ingest.clocktext import LOG_SPAN_LIMIT as LOG_SPAN_LIMIT
from parashock.ingest.clocktext import RATE_LIMITS as RATE_LIMITS
from parashock.ingest.clocktext import parse_rate
from parashock.ingest.snatch import (
    LINE_STRETCH_LEVEL,
    PRE_TRIGGER_FRACTION,
    SNATCH_MIN_RISE,
    SNATCH_PROMINENCE,
    find_line_stretch,
    find_snatch,
)
from parashock.ingest.snatch import SNATCH_NOISE_FACTOR as SNATCH_NOISE_FACTOR
from parashock.ingest.snatch import pre_trigger_level as pre_trigger_level

__all__ = [
    "TIME_NAMES",
    "Clock",
    "read_clock",
    "log_time",
    "parse_rate",
    "find_snatch",
    "find_line_stretch",
    "SNATCH_MIN_RISE",
    "SNATCH_PROMINENCE",
    "LINE_STRETCH_LEVEL",
    "PRE_TRIGGER_FRACTION",
]
