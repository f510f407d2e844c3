"""The filling time's side of the forward model: its estimate, bounds and start.

Owns Knacke's first estimate of t_f, the end of the initial phase T_0 (fixed, or
the ``transit`` value capped while t_f is iterated), the state the filling starts
from and the volume it must fill, and the filling times a caller imposes.
"""

from __future__ import annotations

import numpy as np

from parashock.exceptions import ConditionsError
from parashock.options import ModelOptions
from parashock.physics.cases import Cases, measured_filling_times

__all__ = [
    "MAX_INITIAL_PHASE_END",
    "KNACKE_FILLING_DISTANCE",
    "knacke_filling_time",
    "filling_start",
    "initial_phase_end",
    "imposed_filling_times",
]

MAX_INITIAL_PHASE_END = 0.95
"""Cap of the ``transit`` T_0 while t_f is iterated (see :func:`initial_phase_end`)."""

KNACKE_FILLING_DISTANCE = 8.0
"""Knacke's filling distance n = t_f v_s / D0 of solid flat circular canopies. [-]"""


def knacke_filling_time(nominal_diameter, snatch_velocity):
    """A first estimate of the filling time, t_f = n D0 / v_s with Knacke's n = 8.

    Parameters
    ----------
    nominal_diameter : float or array_like
        D0. [m]
    snatch_velocity : float or array_like
        v_s. [m/s]

    Returns
    -------
    float or numpy.ndarray
        t_f. [s]
    """
    return KNACKE_FILLING_DISTANCE * np.asarray(nominal_diameter) / snatch_velocity


def filling_start(cases: Cases, initial_area, max_area):
    """The state the filling starts from, and the volume it must fill.

    ``continuity``: the projected diameter Dp(0) (the option ``initial_diameter``,
    or Dp_max sqrt(a(0))), which must lie in (0, Dp_max). ``prescribed_area``: the
    continuity integral starts at 0; the area function must stay in the canopy
    model's domain, and the volume gained is V(Dp_max) - V(Dp(0)).

    Parameters
    ----------
    cases : Cases
        Per-case constants.
    initial_area : array_like
        a(0) per case. [-]
    max_area : array_like
        Largest a(T) of the table per case. [-]

    Returns
    -------
    tuple of numpy.ndarray
        ``(z0, volume_gain)``: Dp(0) [m] or zeros, and the volume [m^3] (``None``
        in ``continuity`` mode).
    """
    geometry = cases.geometry
    dp_max = geometry.max_projected_diameter
    if cases.options.mode == "continuity":
        if cases.options.initial_diameter is not None:
            dp0 = np.full(cases.n, float(cases.options.initial_diameter))
        else:
            dp0 = geometry.projected_diameter(initial_area) * np.ones(cases.n)
        outside = ~((dp0 > 0) & (dp0 < dp_max))
        if np.any(outside):
            k = int(np.flatnonzero(outside)[0])
            which = f"case {k}: " if cases.n > 1 else ""
            raise ConditionsError(
                f"{which}expected 0 < Dp(0) < Dp_max = {dp_max[k]:.6g} m, found "
                f"{dp0[k]:.6g} m",
                field="initial_diameter",
            )
        return dp0, None
    geometry.check(geometry.projected_diameter(max_area))
    start = geometry.volume(geometry.projected_diameter(initial_area))
    gain = geometry.volume(dp_max) - start
    return np.zeros(cases.n), gain


def initial_phase_end(cases: Cases, filling_time) -> np.ndarray:
    """T_0, the end of the initial phase: fixed, or D0 / (2 v_s t_f) (``transit``).

    The ``transit`` value is capped at :data:`MAX_INITIAL_PHASE_END` so that the
    inflation phase never vanishes while t_f is being iterated; solvers refuse a
    converged case whose T_0 reaches the cap.
    """
    options = cases.options
    if options.initial_phase == "fixed":
        return np.full(cases.n, options.initial_phase_end)
    t0 = cases.nominal_diameter / (2 * cases.snatch_velocity * np.asarray(filling_time))
    return np.minimum(t0, MAX_INITIAL_PHASE_END)


def imposed_filling_times(filling_time, conditions, options: ModelOptions):
    """The filling times a caller imposes, per case, or ``None`` for continuity's.

    Parameters
    ----------
    filling_time : None, "measured" or float or array_like
        ``None``: t_f from continuity. ``"measured"``: each case's own. Numbers:
        imposed [s] (not in ``continuity`` mode, where t_f is the time Dp reaches
        Dp_max).
    conditions : sequence of Conditions
        The cases.
    options : ModelOptions
        The model options (their mode).

    Returns
    -------
    numpy.ndarray or None
        Imposed t_f per case. [s]
    """
    if filling_time is None:
        return None
    if options.mode == "continuity":
        raise ConditionsError(
            "continuity mode determines t_f itself (the time Dp reaches Dp_max); "
            "expected filling_time=None",
            field="filling_time",
        )
    n = len(conditions)
    if isinstance(filling_time, str):
        if filling_time != "measured":
            raise ConditionsError(
                f"expected None, 'measured' or numbers, found {filling_time!r}",
                field="filling_time",
            )
        imposed = measured_filling_times(conditions)
        missing = np.flatnonzero(~np.isfinite(imposed))
        if missing.size:
            raise ConditionsError(
                f"case {missing[0]}: expected a measured filling time, found none",
                field="filling_time",
            )
        return imposed
    imposed = np.broadcast_to(np.asarray(filling_time, dtype=float), (n,)).copy()
    if not np.all(imposed > 0):
        raise ConditionsError(
            f"expected filling times > 0 s, found {imposed.min():g} s", field="filling_time"
        )
    return imposed
