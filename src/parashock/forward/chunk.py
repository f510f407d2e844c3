"""A chunk of the batch solver's cases solved whole: the final pass and its summary.

Owns :class:`Chunk`: the filling times of its cases (or the imposed ones), the final
pass over every segment at them, the force peak refined between nodes on the cubic
Hermite interpolant of the states (:mod:`parashock.forward.peaks`), the summary
columns and the histories, failed cases reported by name.
"""

from __future__ import annotations

import numpy as np

from parashock.forward.fillingtime import FillingTimeChunk
from parashock.forward.peaks import BATCH_PEAK_ITERATIONS, segment_peaks
from parashock.forward.results import history_columns
from parashock.forward.stages import stage_row
from parashock.physics.dynamics import (
    INFLATION,
    INITIAL,
    MAX_INITIAL_PHASE_END,
    OPEN,
    initial_phase_end,
)

__all__ = ["Chunk", "SUMMARY_KEYS", "END_KEYS"]

SUMMARY_KEYS = (
    "max_force",
    "peak_time",
    "filling_time",
    "velocity_at_fill",
    "opening_force_factor",
    "initial_phase_end",
)

END_KEYS = (
    "end_T",
    "end_velocity",
    "end_trajectory_angle",
    "end_projected_area",
    "start_projected_area",
)
"""The summary columns of a windowed run (:meth:`Chunk.run` with ``stop`` or
``start``): the T at which each case's run ends, its velocity [m/s], trajectory
angle [rad] and projected area [m^2] there, and the projected area where the run
starts [m^2]."""

_NO_FORCE = np.finfo(float).min
"""The force of a segment a case does not reach: below every force, and finite."""


class Chunk(FillingTimeChunk):
    """A chunk of cases solved together."""

    def run(self, tf, histories, stop=None, start=None):
        """Integrate every segment at the filling times ``tf`` and summarise.

        Parameters
        ----------
        tf : numpy.ndarray
            The filling times, shape ``(n,)``. [s]
        histories : bool
            Return the histories at the nodes.
        stop, start : array_like, optional
            A window of T: the run starts at ``start`` (default 0, the snatch; 1
            follows the open canopy alone from the cases' initial state) and ends
            at ``stop`` (default ``options.end_time``), per case. Given, the
            segments are clipped to [start, stop], a segment empty for a case does
            not count in its peak, the peak time is counted from ``start``, and the
            summary also holds :data:`END_KEYS`. Not given, the run is the plain
            one, unchanged.

        Returns
        -------
        tuple
            ``(summary, histories, failures)``.
        """
        cases = self.cases
        n = cases.n
        t0 = initial_phase_end(cases, tf)
        y = np.array([cases.snatch_velocity, cases.trajectory_angle, self.fill_start])
        bounds = [
            (INITIAL, 0.0, t0),
            (INFLATION, t0, 1.0),
            (OPEN, 1.0, self.options.end_time),
        ]
        windowed = stop is not None or start is not None
        first = 0.0
        if windowed:
            first, bounds = self._window(bounds, start, stop)
        segments = []
        empties = []
        failures = {}
        stalled = np.full(n, np.inf)
        v_fill = None
        for kind, lo, hi in bounds:
            if kind == OPEN and self.continuity:
                y = y.copy()
                y[2] = self.dp_max
            if windowed:
                empty = np.broadcast_to(np.asarray(hi) <= np.asarray(lo), (n,))
                if np.all(empty):
                    if kind == INFLATION:
                        v_fill = y[0].copy()
                    continue
                empties.append(empty)
            nodes = self.nodes(lo, hi, capped=windowed)
            states, s = self.integrate(kind, nodes, y, tf, cases, self.pair, True)
            stalled = np.minimum(stalled, s)
            y = states[:, :, -1]
            segments.append((kind, nodes, states))
            if kind == INFLATION:
                # v at T = 1 (or at the stop): the end of the inflation segment
                v_fill = states[0, :, -1]
        for k in np.flatnonzero(np.isfinite(stalled)):
            failures[int(k)] = f"the velocity fell to zero at T = {stalled[k]:.4g}"
        for k, where in _non_finite(segments).items():
            failures.setdefault(k, f"the state became non-finite at T = {where:.4g}")
        if self.options.initial_phase == "transit":
            for k in np.flatnonzero(t0 >= MAX_INITIAL_PHASE_END):
                failures[int(k)] = f"T_0 = D0/(2 v_s t_f) reaches {t0[k]:.3g}: no inflation"
        node_list, force_list, evaluators, derived = self._node_dynamics(segments, tf)
        for force, empty in zip(force_list, empties, strict=False):
            # a segment a case does not reach: below every force, and finite
            force[empty, :] = _NO_FORCE
        t_peak, f_max = segment_peaks(
            node_list, force_list, evaluators, BATCH_PEAK_ITERATIONS, parabola=True
        )
        for k in np.flatnonzero(~np.isfinite(f_max)):
            failures.setdefault(int(k), "the force history is not finite")
        result = {
            "max_force": f_max,
            "peak_time": t_peak * tf if not windowed else (t_peak - first) * tf,
            "filling_time": tf,
            "velocity_at_fill": v_fill,
            "opening_force_factor": f_max / cases.reference_force(),
            "initial_phase_end": t0,
        }
        if windowed:
            result.update(_end_state(derived, empties, y))
        hist = None
        if histories:
            hist = self._histories(derived, tf, empties if windowed else None)
        return result, hist, failures

    def _window(self, bounds, start, stop):
        """The segment bounds clipped to [start, stop], and the start (per case T)."""
        n = self.cases.n
        first = np.zeros(n) if start is None else np.broadcast_to(start, (n,)) * 1.0
        last = self.options.end_time if stop is None else stop
        last = np.maximum(np.broadcast_to(np.asarray(last, dtype=float), (n,)), first)
        # the open canopy runs to the stop, before or after options.end_time
        clipped = [
            (
                kind,
                np.clip(lo, first, last),
                last if kind == OPEN else np.clip(hi, first, last),
            )
            for kind, lo, hi in bounds
        ]
        return first, clipped

    def _node_dynamics(self, segments, tf):
        """The dynamics at every node of the segments.

        Returns per segment the nodes (n, K), the forces (n, K), the Hermite force
        evaluators and the derived values (kind, nodes, states, slopes, dynamics, a).
        """
        n = self.cases.n
        cases = self.cases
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
        return node_list, force_list, evaluators, derived

    def solve(
        self, imposed, histories, tol, max_iterations, guess=None, duration=None, start=None
    ):
        """Filling times (or the imposed ones), the final pass, failed cases NaN.

        A failing case may overflow: floating-point warnings are silenced here, and
        every case with a non-finite state or force is reported by name.

        Parameters
        ----------
        imposed : numpy.ndarray or None
            Imposed t_f per case [s], or ``None`` (from continuity).
        histories : bool
            Return the histories.
        tol, max_iterations : float, int
            Of the filling-time iteration.
        guess : numpy.ndarray, optional
            First t_f guesses [s].
        duration : numpy.ndarray, optional
            Per case, the run's length from its start [s] (inf: to
            ``options.end_time``): the final pass ends at T = start + duration / t_f
            (a windowed run, :meth:`run`; its summary holds :data:`END_KEYS`).
        start : float, optional
            T at which the final pass starts (default 0); 1 follows the open canopy
            alone (then t_f is the run's time scale, imposed).

        Returns
        -------
        tuple
            ``(summary, histories, failures, evaluations)``: summary columns and
            history arrays with NaN for the failed cases, their reasons by index,
            and the filling-time evaluations per case (fine passes, search
            passes).
        """
        n = self.cases.n
        keys = SUMMARY_KEYS
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if imposed is None:
                tf, failures, *evaluations = self.solve_filling_time(
                    tol, max_iterations, guess
                )
            else:
                tf, failures = imposed, {}
                evaluations = [np.zeros(n, dtype=int), np.zeros(n, dtype=int)]
            ok = np.isfinite(tf)
            tf_run = np.where(ok, tf, 1.0)
            if duration is None and start is None:
                values, hist, run_failures = self.run(tf_run, histories)
            else:
                keys = SUMMARY_KEYS + END_KEYS
                stop = self._stop(tf_run, ok, duration, start)
                values, hist, run_failures = self.run(tf_run, histories, stop, start)
        failures.update({k: v for k, v in run_failures.items() if ok[k]})
        bad = np.zeros(n, dtype=bool)
        bad[list(failures)] = True
        summary = {}
        for key in keys:
            summary[key] = np.where(bad, np.nan, np.asarray(values[key], dtype=float))
        if hist is not None:
            hist = {k: np.where(bad[:, None], np.nan, v) for k, v in hist.items()}
        return summary, hist, failures, evaluations

    def _stop(self, tf, ok, duration, start):
        """The T at which each case's windowed run ends."""
        first = 0.0 if start is None else float(start)
        end = self.options.end_time
        if duration is None:
            return np.full(self.cases.n, end)
        duration = np.broadcast_to(np.asarray(duration, dtype=float), (self.cases.n,))
        finite = ok & np.isfinite(duration)
        return np.where(finite, first + np.where(finite, duration, 0.0) / tf, end)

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
        values = stage_row(self.stage_values(kind, T[None, :], cases, pair), 0)
        _, dyn, _ = self.derivatives(kind, T, y, tf[idx], values, cases)
        return dyn.force

    def _histories(self, derived, tf, empties=None):
        columns = {k: [] for k in ("T", "v", "theta", "Sp", "a", "mi", "ma", "F")}
        for j, (_, nodes, states, _, dyn, a) in enumerate(derived):
            # every node, so T_0 and T = 1 appear twice: the force's one-sided values
            nodes = np.where(_padding(nodes), np.nan, nodes)
            if empties is not None:
                # a segment a case does not reach has no rows in its history
                nodes = np.where(empties[j][:, None], np.nan, nodes)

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


def _end_state(derived, empties, y) -> dict[str, np.ndarray]:
    """The :data:`END_KEYS` of a windowed run from its segments' node dynamics.

    The projected areas are those of the last (first) segment each case reaches, at
    its last (first) node; ``y`` is the state where the run ends.
    """
    n = y.shape[1]
    end_t = np.full(n, np.nan)
    end_area = np.full(n, np.nan)
    start_area = np.full(n, np.nan)
    for (_, nodes, _, _, dyn, _), empty in zip(derived, empties, strict=True):
        area = np.broadcast_to(np.asarray(dyn.projected_area).T, nodes.shape)
        reached = ~empty
        end_t = np.where(reached, nodes[:, -1], end_t)
        end_area = np.where(reached, area[:, -1], end_area)
        start_area = np.where(reached & np.isnan(start_area), area[:, 0], start_area)
    return {
        "end_T": end_t,
        "end_velocity": y[0],
        "end_trajectory_angle": y[1],
        "end_projected_area": end_area,
        "start_projected_area": start_area,
    }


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


def _padding(nodes: np.ndarray) -> np.ndarray:
    """Mask of the nodes that repeat the one before them (zero-length padding steps)."""
    mask = np.zeros(nodes.shape, dtype=bool)
    mask[:, 1:] = nodes[:, 1:] <= nodes[:, :-1]
    return mask
