"""A chunk of the batch solver's cases solved whole: the final pass and its summary.

Owns :class:`Chunk`: the filling times of its cases (or the imposed ones), the final
pass over every segment at them, the force peak refined between nodes on the cubic
Hermite interpolant of the states (:mod:`parashock.forward.peaks`), the summary
columns and the histories, failed cases reported by name.
"""

from __future__ import annotations

import numpy as np

from parashock.forward.fillingtime import FillingTimeChunk
from parashock.forward.peaks import segment_peaks
from parashock.forward.results import history_columns
from parashock.forward.stages import stage_row
from parashock.physics.dynamics import (
    INFLATION,
    INITIAL,
    MAX_INITIAL_PHASE_END,
    OPEN,
    initial_phase_end,
)

__all__ = ["Chunk", "SUMMARY_KEYS"]

SUMMARY_KEYS = (
    "max_force",
    "peak_time",
    "filling_time",
    "velocity_at_fill",
    "opening_force_factor",
    "initial_phase_end",
)


class Chunk(FillingTimeChunk):
    """A chunk of cases solved together."""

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
        for key in SUMMARY_KEYS:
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
        values = stage_row(self.stage_values(kind, T[None, :], cases, pair), 0)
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


def _padding(nodes: np.ndarray) -> np.ndarray:
    """Mask of the nodes that repeat the one before them (zero-length padding steps)."""
    mask = np.zeros(nodes.shape, dtype=bool)
    mask[:, 1:] = nodes[:, 1:] <= nodes[:, :-1]
    return mask
