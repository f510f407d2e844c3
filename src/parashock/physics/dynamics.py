"""The physics of the forward model, shared by the reference and the batch solver.

The equations are written out in :mod:`~parashock.physics.equations`.

The names live in three modules, gathered here: the per-case constants
(:mod:`~parashock.physics.cases`), the equations (:mod:`~parashock.physics.equations`)
and the filling time's estimate, bounds and start (:mod:`~parashock.physics.filling`).
"""

from parashock.physics.cases import Cases, case_label, measured_filling_times
from parashock.physics.equations import (
    INFLATION,
    INITIAL,
    OPEN,
    Dynamics,
    Motion,
    continuity_area,
    continuity_rate,
    dynamics,
    mass_terms,
    motion,
)
from parashock.physics.filling import (
    KNACKE_FILLING_DISTANCE,
    MAX_INITIAL_PHASE_END,
    filling_start,
    imposed_filling_times,
    initial_phase_end,
    knacke_filling_time,
)

__all__ = [
    "INITIAL",
    "INFLATION",
    "OPEN",
    "Cases",
    "Dynamics",
    "Motion",
    "motion",
    "dynamics",
    "mass_terms",
    "continuity_rate",
    "initial_phase_end",
    "imposed_filling_times",
    "measured_filling_times",
    "continuity_area",
    "filling_start",
    "knacke_filling_time",
    "case_label",
    "MAX_INITIAL_PHASE_END",
    "KNACKE_FILLING_DISTANCE",
]
