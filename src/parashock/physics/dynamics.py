"""The physics of the forward model, shared by the reference and the batch solver.

Everything here works on numpy arrays of cases (and on scalars), so that the
reference solver (one case, ``solve_ivp``) and the batch solver (many cases at once)
evaluate the very same equations.

Initial phase, 0 <= T < T_0 (Eqs. 13, 14)::

    dv/dt     = g cos(theta) - (rho v^2/2) [(C_D S)_l + (C_D S)_p] / (m_l + m_p)
    dtheta/dt = -g sin(theta) / v

Inflation, T_0 <= T (Eqs. 2, 3)::

    m_T dv/dt = (m_l + m_p) g cos(theta) - (rho v^2/2) [(C_D S)_l + C_Dp Sp]
                - (v/t_f) (dm_i/dT + dm_a/dT)
    dtheta/dt = -(m_l + m_p) g sin(theta) / (m_T v)

Riser force (Eq. 5, with the load's own drag): F = m_l (g cos(theta) - dv/dt) - D_l.

In ``continuity`` mode the projected diameter is a state (continuity, Eqs. 4, 6)::

    dDp/dt = S_in(Dp) phi(T) v / (dV/dDp)         while Dp < Dp_max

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
