"""Batch forward solver: many cases at once, integrated with numpy arrays.

The same equations as the reference solver (:mod:`parashock.physics.dynamics`),
integrated by the classical fourth-order Runge-Kutta method with fixed steps in T,
cases along one axis. The steps are aligned with the knots of the function table
(``steps_per_interval`` steps per table interval) and with the segment boundaries
T_0 and 1, so that the piecewise-cubic input functions are smooth inside every step
and the method keeps its order. The velocity is integrated by its horizontal and
vertical components, in which the equations of motion need no trigonometric
function (see :meth:`_Chunk._integrate`), and the stages evaluate the coefficients
of :class:`~parashock.physics.dynamics.Motion`. In ``prescribed_area`` mode a(T),
the masses and the inlet area depend on T only: on a grid shared by the cases (a
fixed T_0) their coefficients are evaluated once per chunk and serve every pass of
the filling-time iteration.

The filling time is found per case by a safeguarded secant iteration on the same
continuity condition as the reference solver: ``prescribed_area``,
t_f * integral S_in phi v dT = V(1) - V(0); ``continuity``, Dp(T = 1) = Dp_max, with
the continuity rate held at its Dp_max value beyond it so that the condition is
smooth in t_f (Dp grows strictly, so this is "Dp first reaches Dp_max at T = 1").
The force peak is refined between nodes on the cubic Hermite interpolant of the
states (:mod:`parashock.forward.peaks`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from parashock.conditions import Conditions
from parashock.exceptions import (
    ConditionsError,
    FunctionTableError,
    OptionsError,
    SolverError,
)
from parashock.forward.peaks import segment_peaks
from parashock.forward.results import BatchResult, extrapolation_note, history_columns
from parashock.functions import InputFunctions, area_interpolant, inflow_interpolant
from parashock.options import ModelOptions
from parashock.physics.dynamics import (
    INFLATION,
    INITIAL,
    MAX_INITIAL_PHASE_END,
    OPEN,
    Cases,
    case_label,
    continuity_area,
    dynamics,
    filling_start,
    imposed_filling_times,
    initial_phase_end,
    knacke_filling_time,
    mass_terms,
    motion,
)

__all__ = ["solve_batch"]

_SUMMARY_KEYS = (
    "max_force",
    "peak_time",
    "filling_time",
    "velocity_at_fill",
    "opening_force_factor",
    "initial_phase_end",
)

_STALL = 1e3  # residual sentinel of a pass whose load stopped (t_f far too large)


class _Stack:
    """Several function pairs on one grid, evaluated per case."""

    def __init__(self, functions: Sequence[InputFunctions]):
        grid = functions[0].T
        for f in functions[1:]:
            if f.T.shape != grid.shape or not np.array_equal(f.T, grid):
                raise FunctionTableError(
                    "expected every function pair of a batch on one grid of T, found "
                    "different grids (resample them with InputFunctions.on_grid)",
                    field="T",
                )
        self.grid = grid
        area = np.stack([f.area_ratio for f in functions], axis=1)
        inflow = np.stack([f.inflow_ratio for f in functions], axis=1)
        self.area = area_interpolant(grid, area)
        self.area_rate = self.area.derivative()
        self.inflow = inflow_interpolant(grid, inflow)
        self.a0 = area[0]
        self.a_max = area.max(axis=0)

    def evaluate(self, T, pair, which):
        """Values of ``which`` splines at T: shared T (m,) or per case T (m, n)."""
        splines = [getattr(self, name) for name in which]
        T = np.asarray(T, dtype=float)
        if T.ndim == 1:
            return [s(T)[:, pair] for s in splines]
        return [_pp_diagonal(s, T, pair) for s in splines]


def _pp_diagonal(spline, T, pair):
    """Evaluate a stacked piecewise cubic at per-case times T (m, n), case j -> pair."""
    x = spline.x
    idx = np.clip(np.searchsorted(x, T, side="right") - 1, 0, x.size - 2)
    dx = T - x[idx]
    c = spline.c  # (order, intervals, pairs)
    cols = np.broadcast_to(pair[None, :], T.shape)
    out = c[0, idx, cols]
    for k in range(1, c.shape[0]):
        out = out * dx + c[k, idx, cols]
    return out


_SCALED = ("g_u", "g_w", "drag")
"""The stage terms that scale with t_f (the others are T-rates already)."""


def _scaled(terms: dict, tf) -> dict:
    """The stage terms of :meth:`_Chunk.known_area_terms` scaled by t_f."""
    return {k: t * tf if (t is not None and k in _SCALED) else t for k, t in terms.items()}


def _gravity_shares(cases: Cases):
    """Gravity's shares along (u, w): (0, 1) free, cos(theta) (sin, cos) fixed.

    ``None`` for the horizontal share when every trajectory is free.
    """
    sin0, cos0 = np.sin(cases.trajectory_angle), np.cos(cases.trajectory_angle)
    along_w = np.where(cases.free, 1.0, cos0 * cos0)
    if cases.all_free:
        return None, along_w
    return np.where(cases.free, 0.0, sin0 * cos0), along_w


def _stage_times(nodes: np.ndarray) -> np.ndarray:
    """RK4 stage times along the last axis: P[2j] = T_j, P[2j+1] = (T_j + T_j+1)/2."""
    stage_t = np.empty((*nodes.shape[:-1], 2 * nodes.shape[-1] - 1))
    stage_t[..., 0::2] = nodes
    stage_t[..., 1::2] = 0.5 * (nodes[..., :-1] + nodes[..., 1:])
    return stage_t


def _refine(points: np.ndarray, steps: int) -> np.ndarray:
    """Subdivide each interval of ``points`` into ``steps`` equal steps."""
    fractions = np.arange(steps) / steps
    inner = (points[:-1, None] + np.diff(points)[:, None] * fractions[None, :]).ravel()
    return np.append(inner, points[-1])


class _Chunk:
    """A chunk of cases solved together."""

    def __init__(self, stack, pair, cases: Cases, steps: int):
        self.stack = stack
        self.pair = pair
        self.cases = cases
        self.options = cases.options
        self.steps = steps
        self.continuity = self.options.mode == "continuity"
        self.dp_max = cases.geometry.max_projected_diameter
        h_knot = float(np.min(np.diff(stack.grid)))
        self.h = h_knot / steps
        self.fill_start, self.volume_gain = filling_start(
            cases, stack.a0[pair], stack.a_max[pair]
        )
        self._terms_cache: dict = {}
        self._buffers: dict = {}

    # ------------------------------------------------------------------ nodes

    def nodes(self, lo, hi):
        """Node times of a segment: shared (K,) when lo, hi are common, else (n, K)."""
        lo, hi = np.broadcast_arrays(
            np.atleast_1d(np.asarray(lo, dtype=float)),
            np.atleast_1d(np.asarray(hi, dtype=float)),
        )
        grid = self.stack.grid
        if np.all(lo == lo.flat[0]) and np.all(hi == hi.flat[0]):
            a, b = float(lo.flat[0]), float(hi.flat[0])
            if b <= 1.0:
                inner = grid[(grid > a + 1e-12) & (grid < b - 1e-12)]
                points = np.concatenate([[a], inner, [b]])
                return _refine(points, self.steps)
            count = max(1, math.ceil((b - a) / self.h - 1e-9))
            return np.linspace(a, b, count + 1)
        if np.all(hi <= 1.0):
            # knot-aligned nodes per case; shorter rows are padded with zero-length
            # steps at their end (an RK4 step of length 0 changes nothing)
            rows = []
            for a, b in zip(lo, hi, strict=True):
                inner = grid[(grid > a + 1e-12) & (grid < b - 1e-12)]
                rows.append(_refine(np.concatenate([[a], inner, [b]]), self.steps))
            width = max(r.size for r in rows)
            return np.array([np.pad(r, (0, width - r.size), mode="edge") for r in rows])
        span = float(np.max(hi - lo))
        count = max(1, math.ceil(span / self.h - 1e-9))
        s = np.linspace(0.0, 1.0, count + 1)
        return lo[:, None] + (hi - lo)[:, None] * s[None, :]

    # --------------------------------------------------------------- physics

    def stage_values(self, kind, T, cases, pair):
        """Per-T inputs at the stage times: (a, da/dT, phi, S_in, masses) or None."""
        if kind == OPEN:
            return None
        if self.continuity:
            (phi,) = self.stack.evaluate(T, pair, ("inflow",))
            return {"phi": phi}
        a, rate, phi = self.stack.evaluate(T, pair, ("area", "area_rate", "inflow"))
        inlet = cases.geometry.inlet_area(cases.geometry.projected_diameter(a), check=False)
        TT = T if np.ndim(T) == 2 else T[:, None]
        masses = mass_terms(cases, TT, a, rate, inflating=kind != INITIAL)
        return {"a": a, "rate": rate, "phi": phi, "inlet": inlet, "masses": masses}

    def derivatives(self, kind, T, y, tf, values, cases):
        """dy/dT for the states y = (v, theta, fill) of the cases, and the dynamics.

        ``fill`` is Dp (``continuity``) or the inflow integral (``prescribed_area``).
        """
        v, theta, fill = y
        if kind == OPEN:
            one = np.ones_like(v)
            dyn = dynamics(
                cases, T, v, theta, one, 0.0 * one, tf, inflating=True, open_canopy=True
            )
            return (tf * dyn.dv_dt, tf * dyn.dtheta_dt, 0.0 * one), dyn, one
        if self.continuity:
            # fill is the projected diameter Dp, driven by continuity
            a, a_rate, dfill = continuity_area(cases, fill, values["phi"], v, tf)
            dyn = dynamics(cases, T, v, theta, a, a_rate, tf, inflating=kind != INITIAL)
            return (tf * dyn.dv_dt, tf * dyn.dtheta_dt, dfill), dyn, a
        # fill is the inflow integral of S_in phi v over T
        a = values["a"]
        dyn = dynamics(
            cases,
            T,
            v,
            theta,
            a,
            values["rate"],
            tf,
            inflating=kind != INITIAL,
            masses=values["masses"],
        )
        dfill = values["inlet"] * values["phi"] * v
        return (tf * dyn.dv_dt, tf * dyn.dtheta_dt, dfill), dyn, a

    def integrate(self, kind, nodes, y0, tf, cases, pair, store, index=None):
        """RK4 over the nodes; returns node states (3, n, K) or the end state.

        ``cases`` are the chunk's cases at ``index`` (``None``: all of them).
        """
        shared = nodes.ndim == 1
        if kind != OPEN and not self.continuity and shared:
            # the stage terms of a shared grid serve every pass: computed once
            key = (kind, nodes.tobytes())
            if key not in self._terms_cache:
                values = self.stage_values(kind, _stage_times(nodes), self.cases, self.pair)
                self._terms_cache[key] = self.known_area_terms(kind, values, self.cases)
            terms = self._pass_terms(key, tf, index)
            return self._integrate(nodes, self._known_stages(terms), y0, cases, store)
        # stage times (stages,) or (stages, n): nodes and midpoints interleaved
        times = _stage_times(nodes) if shared else _stage_times(nodes).T
        values = self.stage_values(kind, times, cases, pair)
        if kind == OPEN or not self.continuity:
            stages = self._known_stages(
                _scaled(self.known_area_terms(kind, values, cases), tf)
            )
        else:
            stages = self._continuity_stages(kind, times, values, tf, cases)
        return self._integrate(nodes, stages, y0, cases, store)

    def known_area_terms(self, kind, values, cases):
        """The motion's coefficients at the stages of a segment whose canopy is known.

        In ``prescribed_area`` mode (and on the open canopy in both modes) a(T), the
        masses and the inlet area do not depend on the state, so the coefficients
        of the equation of motion (:class:`~parashock.physics.dynamics.Motion`) are
        evaluated once for every stage of the pass (with t_f = 1: ``inertia`` is
        the T-rate k_m t_f, free of t_f, and ``weight`` and ``drag`` are free of it).

        Returns
        -------
        dict
            ``g_u`` (``None`` when every trajectory is free), ``g_w`` [m/s^2],
            ``drag`` [1/m], ``inertia`` [-] and ``flow`` = S_in phi [m^2] (``None``
            on the open canopy), each ``(stages, n)`` or ``(n,)``.
        """
        if kind == OPEN:
            one = np.ones(cases.n)
            masses = mass_terms(
                cases, 1.0, one, 0.0 * one, inflating=True, open_canopy=True
            )
            terms = motion(cases, one, masses, 1.0, inflating=True)
            flow = None
        else:
            terms = motion(
                cases, values["a"], values["masses"], 1.0, inflating=kind != INITIAL
            )
            flow = values["inlet"] * values["phi"]  # dfill/dT = S_in phi v
        along_u, along_w = _gravity_shares(cases)
        return {
            "g_u": None if along_u is None else terms.weight * along_u,
            "g_w": terms.weight * along_w,
            "drag": terms.drag,
            "inertia": terms.inflow,
            "flow": flow,
        }

    def _pass_terms(self, key, tf, index):
        """The cached stage terms of the cases at ``index``, scaled by their t_f.

        Written into buffers that every pass reuses: a pass takes no fresh memory
        (whose first touch, page by page, costs as much as the copy).
        """
        terms = self._terms_cache[key]
        stages, n = terms["g_w"].shape
        m = n if index is None else len(index)
        buffers = self._buffers.setdefault(
            key, {k: np.empty(stages * n) for k, t in terms.items() if t is not None}
        )
        out = {}
        for k, t in terms.items():
            if t is None or (index is None and k not in _SCALED):
                out[k] = t
                continue
            b = buffers[k][: stages * m].reshape(stages, m)
            if index is None:
                np.multiply(t, tf, out=b)
            else:
                np.take(t, index, axis=1, out=b)
                if k in _SCALED:
                    np.multiply(b, tf, out=b)
            out[k] = b
        return out

    @staticmethod
    def _known_stages(terms):
        """``stage(p, v, fill)`` of a known canopy from its t_f-scaled terms."""
        gu, gw, drag = terms["g_u"], terms["g_w"], terms["drag"]
        inertia, flow = terms["inertia"], terms["flow"]

        def row(array, p):
            return array if array.ndim == 1 else array[p]

        def stage(p, v, fill):
            dfill = 0.0 if flow is None else flow[p] * v
            u_term = None if gu is None else row(gu, p)
            return u_term, row(gw, p), row(drag, p), row(inertia, p), dfill

        return stage

    def _continuity_stages(self, kind, times, values, tf, cases):
        """``stage(p, v, Dp)`` of a continuity-driven canopy (Eqs. 4, 6, 11).

        The canopy follows the state Dp, so the motion's coefficients are evaluated
        at every stage.
        """
        inflating = kind != INITIAL
        phi = values["phi"]
        along_u, along_w = _gravity_shares(cases)

        def stage(p, v, fill):
            a, a_rate, dfill = continuity_area(cases, fill, phi[p], v, tf)
            masses = mass_terms(cases, times[p], a, a_rate, inflating=inflating)
            terms = motion(cases, a, masses, tf, inflating=inflating)
            weight = tf * terms.weight
            u_term = None if along_u is None else weight * along_u
            return u_term, weight * along_w, tf * terms.drag, tf * terms.inflow, dfill

        return stage

    def _integrate(self, nodes, stage, y0, cases, store):
        """RK4 in T over the nodes, the velocity by its components.

        The velocity is integrated by its components along the horizontal and the
        vertical, u = v sin(theta) and w = v cos(theta), in which Eqs. 2-3 (13-14)
        read::

            du/dt = g_u - K u,   dw/dt = g_w - K w,   K = k_d v + k_m

        with (g_u, g_w) = k_g (0, 1) on a free trajectory and k_g cos(theta_0)
        (sin(theta_0), cos(theta_0)) on a fixed one, where v is the speed along the
        path (signed: a reversal is a stop): the same system as in (v, theta),
        without trigonometric functions at the stages. ``stage(p, v, fill)`` gives
        the coefficients at stage ``p`` scaled by t_f (so that the rates are
        d/dT), and d(fill)/dT. The node states are returned as (v, theta, fill),
        theta = atan2(u, w) (theta_0 on a fixed trajectory).

        Returns
        -------
        tuple
            Node states ``(3, n, K)`` (``store``) or the end state ``(3, n)``, and
            the T at which each case stopped (inf where it did not).
        """
        n = cases.n
        shared = nodes.ndim == 1
        k_count = nodes.shape[-1]
        v0, theta0, fill0 = (np.array(c, dtype=float) for c in y0)
        sin0, cos0 = np.sin(theta0), np.cos(theta0)

        def speed(u, w):
            # along the path: signed on a fixed trajectory (negative once reversed)
            if cases.all_free:
                return np.sqrt(u * u + w * w)
            along = u * sin0 + w * cos0
            if cases.all_fixed:
                return along
            return np.where(cases.free, np.sqrt(u * u + w * w), along)

        def rates(p, u, w, fill):
            v = speed(u, w)
            g_u, g_w, drag, inertia, dfill = stage(p, v, fill)
            k = drag * v + inertia
            du = -k * u if g_u is None else g_u - k * u
            return v, du, g_w - k * w, dfill

        def node_state(v, u, w, fill):
            theta = theta0 if cases.all_fixed else np.arctan2(u, w)
            if not (cases.all_free or cases.all_fixed):
                theta = np.where(cases.free, theta, theta0)
            return v, theta, fill

        u, w, fill, v = v0 * sin0, v0 * cos0, fill0, v0
        stalled = np.full(n, np.inf)
        floor = 1e-6 * cases.snatch_velocity
        if store:
            out = np.empty((3, n, k_count))
            out[:, :, 0] = (v0, theta0, fill0)
        for j in range(k_count - 1):
            h = nodes[j + 1] - nodes[j] if shared else nodes[:, j + 1] - nodes[:, j]
            half = 0.5 * h
            p1, p2, p4 = 2 * j, 2 * j + 1, 2 * j + 2
            _, du1, dw1, df1 = rates(p1, u, w, fill)
            _, du2, dw2, df2 = rates(p2, u + half * du1, w + half * dw1, fill + half * df1)
            _, du3, dw3, df3 = rates(p2, u + half * du2, w + half * dw2, fill + half * df2)
            _, du4, dw4, df4 = rates(p4, u + h * du3, w + h * dw3, fill + h * df3)
            sixth = h / 6
            u = u + sixth * (du1 + 2 * (du2 + du3) + du4)
            w = w + sixth * (dw1 + 2 * (dw2 + dw3) + dw4)
            fill = fill + sixth * (df1 + 2 * (df2 + df3) + df4)
            v = speed(u, w)
            # stopped: the speed at the floor, or (free flight) a horizontal velocity
            # reversed within one step, which drag alone cannot do
            bad = ~(v > floor)
            if not cases.all_fixed:
                bad |= cases.free & (u < 0)
            if np.any(bad):
                newly = bad & ~np.isfinite(stalled)
                stalled[newly] = nodes[j + 1] if shared else nodes[newly, j + 1]
                # a stalled case has failed; its state is held finite
                u = np.where(bad, floor * sin0, u)
                w = np.where(bad, floor * cos0, w)
                v = np.where(bad, floor, v)
                fill = np.where(np.isfinite(fill), fill, fill0)
            if store:
                out[:, :, j + 1] = node_state(v, u, w, fill)
        if store:
            return out, stalled
        return np.array(node_state(v, u, w, fill)), stalled

    # ----------------------------------------------------------- filling time

    def residual(self, tf, index):
        """Continuity condition of the cases ``index`` at filling times ``tf``."""
        cases = self.cases.take(index)
        pair = self.pair[index]
        t0 = initial_phase_end(cases, tf)
        y = np.array(
            [cases.snatch_velocity, cases.trajectory_angle, self.fill_start[index]]
        )
        stalled = np.full(cases.n, np.inf)
        for kind, lo, hi in ((INITIAL, 0.0, t0), (INFLATION, t0, 1.0)):
            if np.all(np.asarray(hi) <= np.asarray(lo)):
                continue
            nodes = self.nodes(lo, hi)
            y, s = self.integrate(kind, nodes, y, tf, cases, pair, False, index)
            stalled = np.minimum(stalled, s)
        if self.continuity:
            r = y[2] / cases.geometry.max_projected_diameter - 1.0
            full = r >= 0
        else:
            r = tf * y[2] / self.volume_gain[index] - 1.0
            full = np.ones(cases.n, dtype=bool)
        stall = np.isfinite(stalled)
        hopeless = stall & ~full  # the load stops before the canopy fills
        r = np.where(stall, _STALL, r)
        return r, hopeless, stalled

    def first_guess(self, index):
        """t_f estimates: prescribed, dV / (v_s int S_in phi dT); continuity, 8 D0/v_s."""
        cases = self.cases.take(index)
        if self.continuity:
            return knacke_filling_time(cases.nominal_diameter, cases.snatch_velocity)
        nodes = self.nodes(0.0, 1.0)
        values = self.stage_values(INFLATION, nodes, cases, self.pair[index])
        integrand = values["inlet"] * values["phi"]
        integral = np.trapezoid(integrand, nodes, axis=0)
        return self.volume_gain[index] / (cases.snatch_velocity * integral)

    def solve_filling_time(self, tol, max_iterations, guess=None):
        """t_f of every case: safeguarded secant iteration on the continuity condition.

        The iteration stops when the next secant step is below ``tol`` relative
        (superlinear convergence: the step bounds the error of the point it leads
        to) and takes that point.
        """
        n = self.cases.n
        all_idx = np.arange(n)
        x0 = self.first_guess(all_idx)
        if guess is not None:
            x0 = np.where(np.isfinite(guess) & (guess > 0), guess, x0)
        r0, hopeless, _ = self.residual(x0, all_idx)
        failures = {
            int(k): "the load stops before the canopy fills"
            for k in np.flatnonzero(hopeless)
        }
        # second point: a one-step model of the condition
        if self.continuity:
            growth = np.log(self.dp_max / self.fill_start)
            x1 = x0 / (1.0 + np.log1p(np.maximum(r0, -0.9)) / growth)
        else:
            # the fixed point t_f = dV / int S_in phi v dT, exact if v did not depend on t_f
            x1 = x0 / (1.0 + np.maximum(r0, -0.5))
        x1 = np.where(r0 >= _STALL, x0 / 2, x1)
        lo = np.where(r0 < 0, x0, 0.0)
        hi = np.where(r0 > 0, x0, np.inf)
        xa, ra, xb = x0, r0, x1
        done = np.zeros(n, dtype=bool)
        done[list(failures)] = True
        tf = np.full(n, np.nan)
        evaluations = np.ones(n, dtype=int)
        for _ in range(max_iterations):
            active = np.flatnonzero(~done)
            if active.size == 0:
                break
            r_act, hopeless, _ = self.residual(xb[active], active)
            evaluations[active] += 1
            for k in active[hopeless]:
                failures[int(k)] = "the load stops before the canopy fills"
                done[k] = True
            rb = np.zeros(n)
            rb[active] = r_act
            live = ~done
            lo = np.where(live & (rb < 0), np.maximum(lo, xb), lo)
            hi = np.where(live & (rb > 0), np.minimum(hi, xb), hi)
            # next point: secant inside the bracket, else bisection or expansion
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = xb - rb * (xb - xa) / (rb - ra)
            inside = np.isfinite(secant) & (secant > lo) & (secant < hi) & (rb < _STALL)
            bracketed = np.isfinite(hi) & (lo > 0)
            fallback = np.where(
                bracketed,
                np.sqrt(np.where(lo > 0, lo, 1.0) * np.where(np.isfinite(hi), hi, 1.0)),
                np.where(rb > 0, xb / 2, xb * 2),
            )
            xn = np.where(inside, secant, fallback)
            # converged: a residual at round-off, a step below tol, or a bracket
            # narrower than tol (the secant may sit on a bracket end near the root)
            exact = live & (np.abs(rb) <= 1e-14)
            small = live & ~exact & (np.abs(xn - xb) <= tol * xb)
            narrow = live & ~exact & ~small & bracketed & (hi - lo <= tol * xb)
            tf = np.where(
                exact, xb, np.where(small, xn, np.where(narrow, 0.5 * (lo + hi), tf))
            )
            done |= exact | small | narrow
            xa, ra = np.where(done, xa, xb), np.where(done, ra, rb)
            xb = np.where(done, xb, xn)
        active = np.flatnonzero(~done)
        for k in active:
            failures[int(k)] = (
                f"no filling time found in {max_iterations} iterations (last t_f = "
                f"{xb[k]:.4g} s; a load this light for the canopy stops within one "
                "fixed step: use the reference solver)"
            )
        for k in failures:
            tf[k] = np.nan
        return tf, failures, evaluations

    # --------------------------------------------------------------- final pass

    def run(self, tf, histories):
        """Integrate every segment at the filling times ``tf`` and summarise."""
        cases = self.cases
        n = cases.n
        t0 = initial_phase_end(cases, tf)
        y = np.array([cases.snatch_velocity, cases.trajectory_angle, self.fill_start])
        segments = []
        failures = {}
        stalled = np.full(n, np.inf)
        for kind, lo, hi in (
            (INITIAL, 0.0, t0),
            (INFLATION, t0, 1.0),
            (OPEN, 1.0, self.options.end_time),
        ):
            if kind == OPEN and self.continuity:
                y = y.copy()
                y[2] = self.dp_max
            nodes = self.nodes(lo, hi)
            states, s = self.integrate(kind, nodes, y, tf, cases, self.pair, True)
            stalled = np.minimum(stalled, s)
            y = states[:, :, -1]
            segments.append((kind, nodes, states))
        for k in np.flatnonzero(np.isfinite(stalled)):
            failures[int(k)] = f"the velocity fell to zero at T = {stalled[k]:.4g}"
        for k, where in _non_finite(segments).items():
            failures.setdefault(k, f"the state became non-finite at T = {where:.4g}")
        if self.options.initial_phase == "transit":
            for k in np.flatnonzero(t0 >= MAX_INITIAL_PHASE_END):
                failures[int(k)] = f"T_0 = D0/(2 v_s t_f) reaches {t0[k]:.3g}: no inflation"
        # dynamics at every node (one-sided at the segment boundaries)
        node_list, force_list, evaluators, derived = [], [], [], []
        for kind, nodes, states in segments:
            full_nodes = (
                np.broadcast_to(nodes, (n, nodes.shape[-1])) if nodes.ndim == 1 else nodes
            )
            tt = full_nodes.T  # (K, n)
            values = self.stage_values(
                kind, nodes if nodes.ndim == 1 else tt, cases, self.pair
            )
            yk = [states[i].T for i in range(3)]  # (K, n)
            (dv, dth, dz), dyn, a = self.derivatives(kind, tt, yk, tf, values, cases)
            node_list.append(full_nodes)
            force_list.append(np.asarray(dyn.force).T.copy())
            derived.append((kind, full_nodes, states, (dv.T, dth.T, dz.T), dyn, a))

            def force_at(
                T,
                k,
                idx,
                kind=kind,
                full_nodes=full_nodes,
                states=states,
                slopes=(dv.T, dth.T, dz.T),
            ):
                return self._hermite_force(kind, T, k, idx, full_nodes, states, slopes, tf)

            evaluators.append(force_at)
        t_peak, f_max = segment_peaks(node_list, force_list, evaluators)
        for k in np.flatnonzero(~np.isfinite(f_max)):
            failures.setdefault(int(k), "the force history is not finite")
        # v at T = 1: the end of the inflation segment
        v_fill = segments[1][2][0, :, -1]
        result = {
            "max_force": f_max,
            "peak_time": t_peak * tf,
            "filling_time": tf,
            "velocity_at_fill": v_fill,
            "opening_force_factor": f_max / cases.reference_force(),
            "initial_phase_end": t0,
        }
        hist = None
        if histories:
            hist = self._histories(derived, tf)
        return result, hist, failures

    def solve(self, imposed, histories, tol, max_iterations, guess=None):
        """Filling times (or the imposed ones), the final pass, failed cases NaN.

        A failing case may overflow: floating-point warnings are silenced here, and
        every case with a non-finite state or force is reported by name.

        Returns
        -------
        tuple
            ``(summary, histories, failures, evaluations)``: summary columns and
            history arrays with NaN for the failed cases, their reasons by index,
            and the filling-time evaluations per case.
        """
        n = self.cases.n
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if imposed is None:
                tf, failures, evaluations = self.solve_filling_time(
                    tol, max_iterations, guess
                )
            else:
                tf, failures, evaluations = imposed, {}, np.zeros(n, dtype=int)
            ok = np.isfinite(tf)
            values, hist, run_failures = self.run(np.where(ok, tf, 1.0), histories)
        failures.update({k: v for k, v in run_failures.items() if ok[k]})
        bad = np.zeros(n, dtype=bool)
        bad[list(failures)] = True
        summary = {}
        for key in _SUMMARY_KEYS:
            summary[key] = np.where(bad, np.nan, np.asarray(values[key], dtype=float))
        if hist is not None:
            hist = {k: np.where(bad[:, None], np.nan, v) for k, v in hist.items()}
        return summary, hist, failures, evaluations

    def _hermite_force(self, kind, T, k, idx, nodes, states, slopes, tf):
        """Force at T inside node interval k, on the cubic Hermite state interpolant."""
        t_lo = nodes[idx, k]
        t_hi = nodes[idx, k + 1]
        h = t_hi - t_lo
        s = (T - t_lo) / h
        h00 = (1 + 2 * s) * (1 - s) ** 2
        h10 = s * (1 - s) ** 2
        h01 = s * s * (3 - 2 * s)
        h11 = s * s * (s - 1)
        y = [
            h00 * states[i][idx, k]
            + h10 * h * slopes[i][idx, k]
            + h01 * states[i][idx, k + 1]
            + h11 * h * slopes[i][idx, k + 1]
            for i in range(3)
        ]
        cases = self.cases.take(idx)
        pair = self.pair[idx]
        values = _stage_row(self.stage_values(kind, T[None, :], cases, pair), 0)
        _, dyn, _ = self.derivatives(kind, T, y, tf[idx], values, cases)
        return dyn.force

    def _histories(self, derived, tf):
        columns = {k: [] for k in ("T", "v", "theta", "Sp", "a", "mi", "ma", "F")}
        for _, nodes, states, _, dyn, a in derived:
            # every node, so T_0 and T = 1 appear twice: the force's one-sided values
            nodes = np.where(_padding(nodes), np.nan, nodes)

            def per_node(values, nodes=nodes):
                return np.broadcast_to(np.asarray(values).T, nodes.shape)

            columns["T"].append(nodes)
            columns["v"].append(states[0])
            columns["theta"].append(states[1])
            columns["Sp"].append(per_node(dyn.projected_area))
            columns["a"].append(per_node(a))
            columns["mi"].append(per_node(dyn.included_mass))
            columns["ma"].append(per_node(dyn.apparent_mass))
            columns["F"].append(per_node(dyn.force))
        c = {k: np.concatenate(v, axis=1) for k, v in columns.items()}
        return history_columns(
            c["T"],
            c["v"],
            c["theta"],
            c["Sp"],
            c["a"],
            c["mi"],
            c["ma"],
            c["F"],
            tf[:, None],
        )


def _non_finite(segments) -> dict[int, float]:
    """Cases with a non-finite state at some node, and the first such T."""
    first: dict[int, float] = {}
    for _, nodes, states in segments:
        bad = ~np.all(np.isfinite(states), axis=0)  # (n, K)
        for k in np.flatnonzero(bad.any(axis=1)):
            j = int(np.argmax(bad[k]))
            T = nodes[j] if nodes.ndim == 1 else nodes[k, j]
            first.setdefault(int(k), float(T))
    return first


def _stage_row(values, p):
    """The stage inputs of :meth:`_Chunk.stage_values` at stage ``p`` (first axis)."""
    if values is None:
        return None
    return {
        key: tuple(m[p] for m in val) if key == "masses" else val[p]
        for key, val in values.items()
    }


def _padding(nodes: np.ndarray) -> np.ndarray:
    """Mask of the nodes that repeat the one before them (zero-length padding steps)."""
    mask = np.zeros(nodes.shape, dtype=bool)
    mask[:, 1:] = nodes[:, 1:] <= nodes[:, :-1]
    return mask


def _as_list(functions, n):
    if isinstance(functions, InputFunctions):
        return [functions], np.zeros(n, dtype=int)
    functions = list(functions)
    if len(functions) == 1:
        return functions, np.zeros(n, dtype=int)
    if len(functions) != n:
        raise ConditionsError(
            f"expected one function pair or one per case ({n}), found {len(functions)}",
            field="functions",
        )
    return functions, np.arange(n)


def solve_batch(
    functions,
    conditions: Sequence[Conditions],
    options: ModelOptions | None = None,
    *,
    filling_time=None,
    steps_per_interval: int = 4,
    histories: bool = True,
    errors: str = "raise",
    chunk_size: int = 2048,
    tol: float = 1e-10,
    max_iterations: int = 40,
    progress: bool = False,
    filling_time_guess=None,
) -> BatchResult:
    """Force-time histories of many cases at once (batch solver).

    Same model as :func:`parashock.forward.reference.solve` (Eqs. 2-5, 13-14,
    16-19, continuity), integrated by fixed-step RK4 with cases along one axis.

    Parameters
    ----------
    functions : InputFunctions or sequence of InputFunctions
        One pair for every case, or one pair per case (all on one grid of T).
    conditions : sequence of Conditions
        The cases.
    options : ModelOptions, optional
        Model options (shared by all cases).
    filling_time : None, "measured" or array_like, optional
        ``None``: t_f from continuity (default). ``"measured"``: each case's
        measured t_f. An array imposes t_f per case [s]. Only ``None`` in
        ``continuity`` mode.
    steps_per_interval : int, optional
        RK4 steps per interval of the function table (default 4: on the 0.01
        grid, over the paper's range of cases, F_max agrees with the reference
        solver to 5e-9, t_f to 6e-10 and the peak time to 2e-8 of t_f; 2 is ~16
        times less exact and twice as fast).
    histories : bool, optional
        Return the histories at the solver's nodes (``False`` for summaries only).
    errors : {"raise", "report"}, optional
        ``"raise"`` (default): a failed case raises :class:`SolverError` naming the
        case and the reason. ``"report"``: failed cases get NaN summaries and are
        listed in ``BatchResult.failures``.
    chunk_size : int, optional
        Cases integrated together (memory bound).
    tol : float, optional
        Relative tolerance of the filling-time iteration.
    max_iterations : int, optional
        Most filling-time iterations.
    progress : bool, optional
        Show a progress bar over the chunks.
    filling_time_guess : array_like, optional
        A first guess of t_f per case (NaN: none), for t_f from continuity: from a
        solve of nearby cases, as in an iterative fit. From a close guess the
        iteration needs fewer passes; its result agrees with that of the default
        start to ``tol``, not bit for bit. [s]

    Returns
    -------
    BatchResult

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Eqs. 2-6, 13-19.
    """
    options = options or ModelOptions()
    conditions = [conditions] if isinstance(conditions, Conditions) else list(conditions)
    n = len(conditions)
    if n == 0:
        raise ConditionsError("expected at least one case, found none")
    if errors not in ("raise", "report"):
        raise OptionsError(f"errors: expected 'raise' or 'report', found {errors!r}")
    function_list, pair_of_case = _as_list(functions, n)
    stack = _Stack(function_list)
    imposed = imposed_filling_times(filling_time, conditions, options)
    guesses = None
    if filling_time_guess is not None:
        guesses = np.broadcast_to(np.asarray(filling_time_guess, dtype=float), (n,))
    summary = {k: np.full(n, np.nan) for k in _SUMMARY_KEYS}
    chunk_histories: list[dict] = []
    failures: dict[int, str] = {}
    evaluations = np.zeros(n, dtype=int)
    starts = range(0, n, chunk_size)
    if progress:
        from tqdm.auto import tqdm

        starts = tqdm(starts, desc="forward", unit="chunk")
    for start in starts:
        part = slice(start, min(start + chunk_size, n))
        cases = Cases.from_conditions(conditions[part], options)
        chunk = _Chunk(stack, pair_of_case[part], cases, steps_per_interval)
        tf = None if imposed is None else imposed[part].copy()
        guess = None if guesses is None else guesses[part]
        values, hist, chunk_failures, evals = chunk.solve(
            tf, histories, tol, max_iterations, guess
        )
        evaluations[part] = evals
        for key in _SUMMARY_KEYS:
            summary[key][part] = values[key]
        failures.update({start + k: why for k, why in chunk_failures.items()})
        if hist is not None:
            chunk_histories.append(hist)
    extrapolated = _flag_results(summary, conditions, failures)
    if failures and errors == "raise":
        k = min(failures)
        raise SolverError(
            f"{len(failures)} of {n} cases failed; case {k} "
            f"({case_label(conditions[k])}): {failures[k]}"
        )
    return BatchResult(
        histories=_joined_histories(chunk_histories) if histories else None,
        failures=failures,
        extrapolated=extrapolated,
        options=options,
        info={
            "solver": "batch RK4",
            "steps_per_interval": steps_per_interval,
            "filling_time_evaluations": evaluations,
        },
        **summary,
    )


def _flag_results(summary, conditions, failures) -> dict[int, str]:
    """Cases whose result is not a number the model stands behind.

    A result that is not finite and positive (F_max, t_f) becomes a failure with its
    reason; the others outside the model's range are marked
    (:func:`~parashock.forward.results.extrapolation_note`). Returns ``case ->
    note`` of the marked ones.
    """
    force, tf, peak = summary["max_force"], summary["filling_time"], summary["peak_time"]
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(force) & (force > 0) & np.isfinite(tf) & (tf > 0))
    for k in np.flatnonzero(bad):
        if int(k) not in failures:
            failures[int(k)] = (
                f"the result is not finite and positive (F_max = {force[k]:.4g} N, "
                f"t_f = {tf[k]:.4g} s)"
            )
    for key in summary:
        summary[key][bad] = np.nan
    notes: dict[int, str] = {}
    for k in np.flatnonzero(~bad):
        note = extrapolation_note(conditions[int(k)], peak[k], tf[k])
        if note:
            notes[int(k)] = note
    return notes


def _joined_histories(parts: list[dict]) -> dict[str, np.ndarray]:
    """The chunks' histories as one array per column, rows padded with NaN."""
    out = {}
    for key in parts[0]:
        width = max(p[key].shape[1] for p in parts)
        padded = [
            np.pad(p[key], ((0, 0), (0, width - p[key].shape[1])), constant_values=np.nan)
            for p in parts
        ]
        out[key] = np.concatenate(padded, axis=0)
    return out
