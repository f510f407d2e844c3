"""Results of the forward solvers: histories and the summary of one or many cases."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from parashock.conditions import Conditions
from parashock.exceptions import OptionsError
from parashock.options import ModelOptions

__all__ = [
    "ForwardResult",
    "BatchResult",
    "EXTRAPOLATED_FILLING_DISTANCE",
    "EXTRAPOLATED_FILLING_TIME",
    "extrapolation_note",
    "history_columns",
]


def history_columns(T, velocity, angle, area, area_ratio, included, apparent, force, tf):
    """The history columns of :data:`HISTORY_COLUMNS` from the solver's arrays (SI)."""
    return {
        "t": T * tf,
        "T": T,
        "velocity": velocity,
        "trajectory_angle": angle,
        "projected_area": area,
        "area_ratio": area_ratio,
        "included_mass": included,
        "apparent_mass": apparent,
        "force": force,
    }


@dataclass
class ForwardResult:
    """The force-time history of one case and its summary.

    Attributes
    ----------
    history : pandas.DataFrame
        Columns of :data:`HISTORY_COLUMNS` in SI (on the default grid T_0 and T = 1
        appear twice, with the one-sided values where the force jumps): ``t`` [s],
        ``T`` [-],
        ``velocity`` [m/s], ``trajectory_angle`` [rad], ``projected_area`` [m^2],
        ``area_ratio`` [-], ``included_mass`` and ``apparent_mass`` [kg],
        ``force`` [N].
    max_force : float
        F_max. [N]
    peak_time : float
        Time of F_max. [s]
    filling_time : float
        t_f. [s]
    velocity_at_fill : float
        v(T = 1). [m/s]
    opening_force_factor : float
        C_k = F_max / (0.5 rho v_s^2 C_Dp Sp_max). [-]
    initial_phase_end : float
        T_0. [-]
    conditions : Conditions
    options : ModelOptions
    info : dict
        Solver details (method, tolerances, evaluations, t_f iterations).
    """

    history: pd.DataFrame
    max_force: float
    peak_time: float
    filling_time: float
    velocity_at_fill: float
    opening_force_factor: float
    initial_phase_end: float
    conditions: Conditions
    options: ModelOptions
    info: dict = field(default_factory=dict)

    def summary(self) -> dict[str, float]:
        """The summary quantities in SI."""
        return {
            "max_force": self.max_force,
            "peak_time": self.peak_time,
            "filling_time": self.filling_time,
            "velocity_at_fill": self.velocity_at_fill,
            "opening_force_factor": self.opening_force_factor,
        }

    def force_at(self, t) -> np.ndarray:
        """Force at times ``t`` (linear between history points; NaN outside). [N]"""
        h = self.history
        return np.interp(t, h["t"], h["force"], left=np.nan, right=np.nan)


EXTRAPOLATED_FILLING_DISTANCE = 20.0
"""A filling time beyond this many D0/v_s (2.5 times Knacke's filling distance of
solid flat canopies, 8; the shipped tests lie at 6-9)... [-]"""

EXTRAPOLATED_FILLING_TIME = 60.0
"""...or beyond this long (ten times the longest fill of the shipped tests, 6 s) lies
outside anything the functions were derived from. [s]"""


def extrapolation_note(conditions, peak_time: float, filling_time: float) -> str | None:
    """Why a solved case lies outside the model's range, or None.

    ``extrapolated: peak at snatch``: the force peaks at t = 0, the drag of the
    stretched-out canopy above any opening peak (a lightly loaded large canopy at high
    speed). ``extrapolated: t_f = ... beyond 20 D0/v_s`` (or ``beyond 60 s``): a
    filling time past :data:`EXTRAPOLATED_FILLING_DISTANCE` nominal diameters of
    travel, or :data:`EXTRAPOLATED_FILLING_TIME`. The physics is kept; the result is
    marked.

    Parameters
    ----------
    conditions : Conditions
    peak_time, filling_time : float
        The case's result. [s]
    """
    if peak_time <= 1e-9 * filling_time:
        return "extrapolated: peak at snatch"
    limit = EXTRAPOLATED_FILLING_DISTANCE * conditions.nominal_diameter
    limit /= conditions.snatch_velocity
    if filling_time > limit:
        return (
            f"extrapolated: t_f = {filling_time:.3g} s beyond "
            f"{EXTRAPOLATED_FILLING_DISTANCE:g} D0/v_s ({limit:.3g} s)"
        )
    if filling_time > EXTRAPOLATED_FILLING_TIME:
        return (
            f"extrapolated: t_f = {filling_time:.3g} s beyond "
            f"{EXTRAPOLATED_FILLING_TIME:g} s"
        )
    return None


@dataclass
class BatchResult:
    """Summaries (and optionally histories) of many cases solved together.

    Attributes
    ----------
    max_force, peak_time, filling_time, velocity_at_fill, opening_force_factor,
    initial_phase_end : numpy.ndarray
        Shape ``(n,)``, as in :class:`ForwardResult`; NaN for failed cases.
    histories : dict of str to numpy.ndarray or None
        Columns of :data:`HISTORY_COLUMNS` at the solver's nodes, each of shape
        ``(n, K)``; T_0 and T = 1 appear twice (one-sided values), NaN pads.
    failures : dict of int to str
        Case index -> why its integration failed (or why its result is not finite
        and positive).
    options : ModelOptions
    info : dict
    extrapolated : dict of int to str
        Case index -> why its result lies outside the model's range
        (``extrapolated: peak at snatch``, ``extrapolated: t_f = ... beyond 20
        D0/v_s``); the result stands, marked.
    """

    max_force: np.ndarray
    peak_time: np.ndarray
    filling_time: np.ndarray
    velocity_at_fill: np.ndarray
    opening_force_factor: np.ndarray
    initial_phase_end: np.ndarray
    histories: dict[str, np.ndarray] | None
    failures: dict[int, str]
    options: ModelOptions
    info: dict = field(default_factory=dict)
    extrapolated: dict[int, str] = field(default_factory=dict)

    def status(self, i: int) -> str:
        """``"ok"``, ``"failed: ..."`` or ``"extrapolated: ..."`` for case ``i``."""
        if i in self.failures:
            return f"failed: {self.failures[i]}"
        return self.extrapolated.get(i, "ok")

    def __len__(self) -> int:
        return self.max_force.size

    def history(self, i: int) -> pd.DataFrame:
        """The history of case ``i`` as a DataFrame (SI)."""
        return pd.DataFrame(self.history_arrays(i))

    def history_arrays(self, i: int) -> dict[str, np.ndarray]:
        """The history of case ``i``, one array per column (SI): no DataFrame built."""
        if self.histories is None:
            raise OptionsError("the batch was solved with histories=False")
        # rows of NaN times pad cases with fewer nodes
        keep = np.isfinite(self.histories["T"][i])
        return {k: v[i][keep] for k, v in self.histories.items()}

    def summary(self) -> pd.DataFrame:
        """One row per case with the summary quantities (SI)."""
        return pd.DataFrame(
            {
                "max_force": self.max_force,
                "peak_time": self.peak_time,
                "filling_time": self.filling_time,
                "velocity_at_fill": self.velocity_at_fill,
                "opening_force_factor": self.opening_force_factor,
            }
        )
