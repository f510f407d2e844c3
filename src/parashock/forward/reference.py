"""Reference forward solver: one case with scipy's ``solve_ivp`` at tight tolerance.

The integration runs in T = t / t_f, piecewise over [0, T_0], [T_0, 1] and
[1, T_end], since a(T) and its derivative have kinks there. The filling time comes
from continuity (METHOD.md "Filling time from continuity"):

- ``prescribed_area``: V(1) - V(0) = t_f * integral_0^1 S_in phi v dT, solved for
  t_f by a bracketed root (Brent), with the integral carried as a state;
- ``continuity``: the projected diameter is a state, dDp/dt = S_in phi v / (dV/dDp),
  and t_f is the time at which Dp first reaches Dp_max: the root of T*(t_f) = 1,
  where T* is the crossing found by an event of the integrator (phi beyond T = 1
  is held at phi(1) while t_f is iterated).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from parashock.conditions import Conditions
from parashock.exceptions import ConditionsError, SolverError
from parashock.forward.model import (
    MAX_INITIAL_PHASE_END,
    Cases,
    case_label,
    continuity_area,
    dynamics,
    filling_start,
    imposed_filling_times,
    initial_phase_end,
    knacke_filling_time,
)
from parashock.forward.peaks import segment_peaks
from parashock.forward.results import ForwardResult, history_columns
from parashock.functions import InputFunctions
from parashock.options import ModelOptions

__all__ = ["solve", "filling_time_bracket_guess"]

_SEARCH_END = 6.0  # T up to which a continuity run looks for Dp reaching Dp_max
_INITIAL, _INFLATION, _OPEN = "initial", "inflation", "open"


def filling_time_bracket_guess(conditions: Conditions) -> float:
    """A first guess of t_f: Knacke's filling distance n = 8, t_f = 8 D0 / v_s. [s]"""
    c = conditions
    return float(knacke_filling_time(c.nominal_diameter, c.snatch_velocity))


class _Case:
    """One case prepared for ``solve_ivp``."""

    def __init__(self, functions, conditions, options, method, rtol, atol):
        self.functions = functions
        self.conditions = conditions
        self.options = options
        self.cases = Cases.from_conditions([conditions], options)
        self.method = method
        self.rtol = rtol
        self.continuity = options.mode == "continuity"
        geometry = self.cases.geometry
        self.dp_max = float(geometry.max_projected_diameter[0])
        z0, gain = filling_start(
            self.cases, float(functions.area(0.0)), float(np.max(functions.area_ratio))
        )
        self.z0 = float(z0[0])
        if self.continuity:
            self.z_scale = self.dp_max
        else:
            self.volume_gain = float(gain[0])
            v_s = conditions.snatch_velocity
            self.z_scale = float(geometry.max_projected_area[0]) * v_s
        self.atol = atol * self.state_scales()
        self.nfev = 0

    # state layout: (v, theta, z) with z = Dp (continuity) or q = int S_in phi v dT
    z_index = 2
    theta_index = 1

    def state_scales(self):
        return np.array([self.conditions.snatch_velocity, 1.0, self.z_scale])

    # ------------------------------------------------------------------ physics

    def state_terms(self, kind, T, v, z, tf):
        """Area ratio, its T-rate, and dz/dT for a segment kind, driven by v."""
        f = self.functions
        if kind == _OPEN:
            one = np.ones_like(np.asarray(T, dtype=float))
            return one, 0.0 * one, 0.0 * one
        if self.continuity:
            return continuity_area(self.cases, z, f.inflow(T), v, tf)
        a = f.area(T)
        s_in = self.cases.geometry.inlet_area(
            self.cases.geometry.projected_diameter(a), check=False
        )
        return a, f.area_rate(T), s_in * f.inflow(T) * v

    def terms(self, kind, T, y, tf):
        """Dynamics, area ratio and dz/dT at (T, y)."""
        a, rate, dz = self.state_terms(kind, T, y[0], y[2], tf)
        inflating, open_canopy = kind != _INITIAL, kind == _OPEN
        dyn = dynamics(
            self.cases, T, y[0], y[1], a, rate, tf, inflating, open_canopy=open_canopy
        )
        return dyn, a, dz

    def evaluate(self, kind, T, y, tf):
        """Dynamics and area ratio at (T, y)."""
        dyn, a, _ = self.terms(kind, T, y, tf)
        return dyn, a

    def rates(self, kind, T, y, tf):
        """dy/dT at (T, y), one entry per state."""
        dyn, _, dz = self.terms(kind, T, y, tf)
        return tf * dyn.dv_dt, tf * dyn.dtheta_dt, dz

    def rhs(self, kind, tf):
        def fun(T, y):
            self.nfev += 1
            return np.array([float(np.ravel(r)[0]) for r in self.rates(kind, T, y, tf)])

        return fun

    def integrate(self, kind, t_span, y0, tf, *, dense=False, events=()):
        def stalled(T, y):
            return y[0] - 1e-6 * self.conditions.snatch_velocity

        stalled.terminal = True
        stalled.direction = -1
        sol = solve_ivp(
            self.rhs(kind, tf),
            t_span,
            y0,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
            dense_output=dense,
            events=(stalled, *events),
        )
        if sol.status == -1:
            raise SolverError(
                f"case '{self.label}': integration failed on T in [{t_span[0]:.4g}, "
                f"{t_span[1]:.4g}] ({sol.message})"
            )
        if sol.t_events[0].size:
            raise SolverError(
                f"case '{self.label}': the velocity fell to zero at T = "
                f"{sol.t_events[0][0]:.4g} (t_f = {tf:.6g} s): the canopy stops the load "
                "before it fills"
            )
        return sol

    @property
    def label(self) -> str:
        return case_label(self.conditions)

    def y0(self):
        c = self.conditions
        return np.array([c.snatch_velocity, c.trajectory_angle, self.z0])

    # ---------------------------------------------------------- filling time

    def t0(self, tf) -> float:
        return float(initial_phase_end(self.cases, tf)[0])

    def residual(self, tf: float) -> float:
        """Prescribed area: t_f q(1)/dV - 1. Continuity: T* - 1."""
        t0 = self.t0(tf)
        if self.continuity:

            def full(T, y):
                return y[self.z_index] - self.dp_max

            full.terminal = True
            full.direction = 1
            sol = self.integrate(_INITIAL, (0.0, t0), self.y0(), tf, events=(full,))
            if sol.t_events[1].size:
                return float(sol.t_events[1][0]) - 1.0
            sol = self.integrate(
                _INFLATION, (t0, _SEARCH_END), sol.y[:, -1], tf, events=(full,)
            )
            if sol.t_events[1].size:
                return float(sol.t_events[1][0]) - 1.0
            return _SEARCH_END - 1.0
        sol = self.integrate(_INITIAL, (0.0, t0), self.y0(), tf)
        sol = self.integrate(_INFLATION, (t0, 1.0), sol.y[:, -1], tf)
        return tf * float(sol.y[self.z_index, -1]) / self.volume_gain - 1.0

    def solve_filling_time(self) -> tuple[float, int]:
        cache: dict[float, float] = {}

        def r(tf):
            if tf not in cache:
                cache[tf] = self.residual(tf)
            return cache[tf]

        # r increases with t_f in prescribed-area mode and decreases in continuity mode
        sign = -1.0 if self.continuity else 1.0
        guess = filling_time_bracket_guess(self.conditions)
        lo = hi = guess
        if sign * r(guess) > 0:
            for _ in range(60):
                lo /= 1.5
                if sign * r(lo) <= 0:
                    break
                hi = lo
            else:
                raise SolverError(f"case '{self.label}': no filling time brackets the root")
        else:
            for _ in range(60):
                hi *= 1.5
                if sign * r(hi) >= 0:
                    break
                lo = hi
            else:
                raise SolverError(f"case '{self.label}': no filling time brackets the root")
        if r(lo) == 0:
            return lo, len(cache)
        if r(hi) == 0:
            return hi, len(cache)
        tf, info = brentq(r, lo, hi, xtol=1e-14 * guess, rtol=1e-13, full_output=True)
        if not info.converged:  # pragma: no cover - brentq raises first
            raise SolverError(f"case '{self.label}': filling time did not converge")
        return float(tf), len(cache)

    # ---------------------------------------------------------------- final run

    def run(self, tf: float, n_points: int, iterations: int, t_eval=None) -> ForwardResult:
        t0 = self.t0(tf)
        if self.options.initial_phase == "transit" and t0 >= MAX_INITIAL_PHASE_END:
            raise SolverError(
                f"case '{self.label}': T_0 = D0/(2 v_s t_f) reaches {t0:.3g}: no inflation"
            )
        t_end = self.options.end_time
        bounds = [(_INITIAL, 0.0, t0), (_INFLATION, t0, 1.0), (_OPEN, 1.0, t_end)]
        solutions = []
        y = self.y0()
        for kind, lo, hi in bounds:
            if kind == _OPEN and self.continuity:
                y = y.copy()
                y[self.z_index] = self.dp_max
            if hi > lo:
                sol = self.integrate(kind, (lo, hi), y, tf, dense=True)
                solutions.append((kind, lo, hi, sol))
                y = sol.y[:, -1]
        v_fill = next(float(sol.sol(1.0)[0]) for _, _, hi, sol in solutions if hi == 1.0)
        # history on a grid; on the default grid T_0 and T = 1 appear twice, with the
        # one-sided values of the force (which jumps there); given times appear once,
        # a time on a boundary belonging to the segment after it
        if t_eval is None:
            grid = np.unique(np.concatenate([np.linspace(0.0, t_end, n_points), [t0, 1.0]]))
        else:
            times = t_eval(tf) if callable(t_eval) else t_eval
            grid = np.asarray(times, dtype=float) / tf
            if np.any(np.diff(grid) <= 0) or grid[0] < 0 or grid[-1] > t_end * (1 + 1e-12):
                raise ConditionsError(
                    f"t_eval: expected increasing times in [0, {t_end * tf:.6g}] s",
                    field="t_eval",
                )
            grid = np.minimum(grid, t_end)
        columns = {k: [] for k in ("T", "v", "theta", "Sp", "a", "mi", "ma", "F")}
        for j, (kind, lo, hi, sol) in enumerate(solutions):
            closed = t_eval is None or j == len(solutions) - 1
            pts = grid[(grid >= lo) & ((grid < hi) | (closed & (grid <= hi)))]
            if pts.size == 0:
                continue
            ys = sol.sol(pts)
            dyn, a = self.evaluate(kind, pts, ys, tf)
            for key, values in (
                ("T", pts),
                ("v", ys[0]),
                ("theta", ys[self.theta_index]),
                ("Sp", dyn.projected_area),
                ("a", a),
                ("mi", dyn.included_mass),
                ("ma", dyn.apparent_mass),
                ("F", dyn.force),
            ):
                columns[key].append(np.broadcast_to(values, pts.shape))
        c = {k: np.concatenate(v) for k, v in columns.items()}
        history = pd.DataFrame(
            history_columns(
                c["T"], c["v"], c["theta"], c["Sp"], c["a"], c["mi"], c["ma"], c["F"], tf
            )
        )
        # peak: per segment on a fine node grid, refined on the dense output
        nodes, forces, evaluators = [], [], []
        for kind, lo, hi, sol in solutions:
            pts = np.linspace(lo, hi, 401)
            dyn, _ = self.evaluate(kind, pts, sol.sol(pts), tf)
            nodes.append(pts[None, :])
            forces.append(np.broadcast_to(dyn.force, pts.shape)[None, :].copy())

            def at(T, k, cases, kind=kind, sol=sol):
                ys = sol.sol(T)
                return np.broadcast_to(self.evaluate(kind, T, ys, tf)[0].force, T.shape)

            evaluators.append(at)
        t_peak, f_max = segment_peaks(nodes, forces, evaluators)
        c = self.conditions
        reference = float(self.cases.reference_force()[0])
        return ForwardResult(
            history=history,
            max_force=float(f_max[0]),
            peak_time=float(t_peak[0]) * tf,
            filling_time=tf,
            velocity_at_fill=v_fill,
            opening_force_factor=float(f_max[0]) / reference,
            initial_phase_end=t0,
            conditions=c,
            options=self.options,
            info={
                "solver": "solve_ivp",
                "method": self.method,
                "rtol": self.rtol,
                "nfev": self.nfev,
                "filling_time_evaluations": iterations,
            },
        )


def solve(
    functions: InputFunctions,
    conditions: Conditions,
    options: ModelOptions | None = None,
    *,
    filling_time=None,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    n_points: int = 301,
    t_eval=None,
    lines=None,
) -> ForwardResult:
    """Force-time history of one case (reference solver, ``solve_ivp``).

    Implements the forward model of Eqs. 2, 3, 5, 13 and 14 with the masses of
    Eqs. 16-19 and the filling time from continuity (Eqs. 4, 6, 11).

    Parameters
    ----------
    functions : InputFunctions
        Area and inflow functions a(T), phi(T).
    conditions : Conditions
        The case.
    options : ModelOptions, optional
        Model options (mode, cap, apparent mass, T_0 rule...).
    filling_time : None, "measured" or float, optional
        ``None`` (default): t_f from continuity. ``"measured"``: the conditions'
        filling time. A number imposes t_f [s]. Only ``None`` is allowed in
        ``continuity`` mode, where t_f is the time Dp reaches Dp_max.
    method : str, optional
        ``solve_ivp`` method (default ``"DOP853"``).
    rtol, atol : float, optional
        Relative tolerance; absolute tolerance relative to the state scales
        (v_s, 1 rad, Dp_max or Sp_max v_s).
    n_points : int, optional
        Points of the output history on [0, T_end].
    t_eval : array_like or callable, optional
        Times of the output history instead (increasing, within [0, T_end t_f]), or
        a function of t_f returning them. [s]
    lines : ElasticLines, optional
        Elastic suspension lines between load and canopy: solve the two-body model
        of :mod:`parashock.forward.twobody` instead of the single-body model.

    Returns
    -------
    ForwardResult

    Raises
    ------
    SolverError
        If the integration fails (the message names the case and the reason).
    ConditionsError
        If the conditions or the filling-time choice are not usable.
    """
    options = options or ModelOptions()
    if lines is not None:
        from parashock.forward.twobody import solve_two_body

        if filling_time is not None:
            raise ConditionsError(
                "the two-body model takes t_f from continuity; expected filling_time=None",
                field="filling_time",
            )

        return solve_two_body(
            functions,
            conditions,
            lines,
            options,
            method=method,
            rtol=rtol,
            atol=atol,
            n_points=n_points,
            t_eval=t_eval,
        )
    case = _Case(functions, conditions, options, method, rtol, atol)
    imposed = imposed_filling_times(filling_time, [conditions], options)
    if imposed is None:
        tf, iterations = case.solve_filling_time()
    else:
        tf, iterations = float(imposed[0]), 0
    return case.run(tf, n_points, iterations, t_eval)
