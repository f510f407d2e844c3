"""The batch solver's stage terms: the inputs and coefficients at the RK4 stages.

Owns the function pairs of a batch stacked on one grid of T (:class:`FunctionStack`),
the RK4 stage times of a segment, and :class:`ChunkStages`: a chunk of cases with
its constants, the inputs at the stage times (a(T), phi(T), the masses, the inlet
area), the state derivatives and the coefficients of the equation of motion at every
stage (known once per pass in ``prescribed_area`` mode, and on the open canopy;
per stage from the state Dp in ``continuity`` mode). The integration over the stages
is :mod:`parashock.forward.integrator`'s.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from parashock.exceptions import FunctionTableError
from parashock.functions import InputFunctions, area_interpolant, inflow_interpolant
from parashock.physics.dynamics import (
    INITIAL,
    OPEN,
    Cases,
    continuity_area,
    dynamics,
    filling_start,
    mass_terms,
    motion,
)

__all__ = [
    "FunctionStack",
    "ChunkStages",
    "scaled_terms",
    "stage_times",
    "stage_row",
]


class FunctionStack:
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


def scaled_terms(terms: dict, tf) -> dict:
    """The stage terms of :meth:`ChunkStages.known_area_terms` scaled by t_f."""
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


def stage_times(nodes: np.ndarray) -> np.ndarray:
    """RK4 stage times along the last axis: P[2j] = T_j, P[2j+1] = (T_j + T_j+1)/2."""
    stage_t = np.empty((*nodes.shape[:-1], 2 * nodes.shape[-1] - 1))
    stage_t[..., 0::2] = nodes
    stage_t[..., 1::2] = 0.5 * (nodes[..., :-1] + nodes[..., 1:])
    return stage_t


def stage_row(values, p):
    """The stage inputs of :meth:`ChunkStages.stage_values` at stage ``p`` (first axis)."""
    if values is None:
        return None
    return {
        key: tuple(m[p] for m in val) if key == "masses" else val[p]
        for key, val in values.items()
    }


class ChunkStages:
    """A chunk of cases solved together: its constants and the terms of its stages."""

    def __init__(self, stack, pair, cases: Cases, steps: int, search_steps: int = 0):
        self.stack = stack
        self.pair = pair
        self.cases = cases
        self.options = cases.options
        self.steps = steps
        self.search_steps = search_steps
        self.continuity = self.options.mode == "continuity"
        self.dp_max = cases.geometry.max_projected_diameter
        h_knot = float(np.min(np.diff(stack.grid)))
        self.h = h_knot / steps
        self.fill_start, self.volume_gain = filling_start(
            cases, stack.a0[pair], stack.a_max[pair]
        )
        self._terms_cache: dict = {}
        self._buffers: dict = {}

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
