"""The time zero of a record: the snatch-force peak, and line stretch before it.

Owns the pre-trigger level and noise of a force, :func:`find_snatch` (the first
prominent local maximum of the force, the format's T = 0) and
:func:`find_line_stretch` (the threshold crossing on the rise before it), with the
levels that define them.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from parashock.exceptions import TableError

__all__ = [
    "SNATCH_MIN_RISE",
    "SNATCH_PROMINENCE",
    "SNATCH_NOISE_FACTOR",
    "PRE_TRIGGER_FRACTION",
    "LINE_STRETCH_LEVEL",
    "pre_trigger_level",
    "find_snatch",
    "find_line_stretch",
]

SNATCH_MIN_RISE = 0.01
"""A snatch peak rises at least this fraction of the log's largest rise above the
pre-trigger level (the smallest snatch of the shipped records is 1.9 % of F_max). [-]"""

SNATCH_PROMINENCE = 0.1
"""...and stands out from the samples around it by at least this fraction of its own
rise (its prominence), so that a wiggle on the opening-force rise is not taken. [-]"""

SNATCH_NOISE_FACTOR = 6.0
"""...and rises above the pre-trigger level by at least this many standard
deviations of the pre-trigger noise (robust: 1.4826 MAD). [-]"""

PRE_TRIGGER_FRACTION = 0.05
"""The first 5 % of the samples (at least 5) give the pre-trigger level and noise. [-]"""

LINE_STRETCH_LEVEL = 0.10
"""Line stretch: the first sample of the rise to the snatch peak at or above this
fraction of the peak's rise above the pre-trigger level. [-]"""


def pre_trigger_level(force: np.ndarray) -> tuple[float, float]:
    """The force before the line loads and its noise (robust). [N], [N]"""
    k = max(5, int(PRE_TRIGGER_FRACTION * force.size))
    head = force[:k]
    level = float(np.median(head))
    noise = 1.4826 * float(np.median(np.abs(head - level)))
    # a log that starts on the snatch has no quiet samples: its lowest ones instead
    low = float(np.percentile(force, 1))
    if low < level - SNATCH_NOISE_FACTOR * noise:
        level, noise = low, 0.0
    return level, noise


def find_snatch(
    force: np.ndarray,
    *,
    source: str | None = None,
    pre_trigger=None,
    min_height: float = 0.0,
    prominence: float = SNATCH_PROMINENCE,
) -> int:
    """Index of the snatch-force peak: the first prominent local maximum.

    A candidate is a local maximum (the first sample counts: a log may start on
    it) that rises above the pre-trigger level by at least :data:`SNATCH_MIN_RISE`
    of the log's largest rise and :data:`SNATCH_NOISE_FACTOR` noise deviations,
    with a prominence of at least ``prominence`` (default
    :data:`SNATCH_PROMINENCE`) of its rise, and at least ``min_height`` above the
    pre-trigger level (in the force's unit).

    Raises
    ------
    TableError
        No such peak.
    """
    level, noise = pre_trigger if pre_trigger is not None else pre_trigger_level(force)
    rise = force - level
    top = float(np.max(rise))
    height = max(SNATCH_MIN_RISE * top, SNATCH_NOISE_FACTOR * noise, min_height)
    if top > 0:
        padded = np.r_[min(0.0, float(rise[0])), rise]
        peaks, props = find_peaks(padded, height=height, prominence=0.0)
        for p, prominence_p in zip(peaks - 1, props["prominences"], strict=True):
            if prominence_p >= prominence * rise[p]:
                return int(p)
    raise TableError(
        "expected a snatch-force peak, found none: searched for the first local "
        f"maximum rising {height:.4g} above the pre-trigger level {level:.4g} (in the "
        f"force's unit) and standing out by {prominence:.0%} of its rise; use "
        "--time-zero keep to keep the log's own zero",
        source=source,
        field="force",
    )


def find_line_stretch(
    force: np.ndarray, peak: int, level: float = LINE_STRETCH_LEVEL, pre_trigger=None
) -> int:
    """Index of line stretch, on the rise just before the snatch peak.

    The first sample at or above ``level`` of the snatch peak's rise above the
    pre-trigger level (``pre_trigger``: :func:`pre_trigger_level` of ``force``,
    when the caller has it already).
    """
    base, _ = pre_trigger if pre_trigger is not None else pre_trigger_level(force)
    threshold = base + level * (force[peak] - base)
    below = np.flatnonzero(force[: peak + 1] < threshold)
    return int(below[-1]) + 1 if below.size else 0
