"""Locating the force peak between solver nodes, for many cases at once.

The force has jumps where the model changes phase (at T_0 the added masses start; at
T = 1 the mass-flux term stops), so the peak is searched segment by segment: the
largest node of a segment, refined by a golden-section search on the solver's own
interpolant when it is interior, or the segment's one-sided end value when it lies
on a boundary. The reference and the batch solver share this code.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["maximize", "segment_peaks", "BATCH_PEAK_ITERATIONS"]

_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0

BATCH_PEAK_ITERATIONS = 32
"""Golden-section reductions of the batch solver's peak search (its kernel's too).

They shrink the two node intervals around the largest node by 0.618^32 ~ 2e-7: to
1.1e-9 in T at the default 0.0025 steps (2.1e-9 at the fits' 0.005). Round-off in
the force alone sets a smooth maximum's location no closer than ~ sqrt(2 eps F /
F''), some 5e-9 in T for a peak 0.1 wide, so further reductions move the peak time
by round-off, not towards the maximum; the force there is exact to ~ F'' dT^2, far
below round-off. The reference solver, whose steps may be 20 times longer, keeps 64.
[-]"""


def maximize(
    f: Callable[[np.ndarray], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int = 64,
) -> tuple[np.ndarray, np.ndarray]:
    """Golden-section search for the maximum of ``f`` on ``[lo, hi]``, per case.

    Parameters
    ----------
    f : callable
        ``f(x)`` for an array ``x`` of shape ``(n,)`` (one point per case).
    lo, hi : numpy.ndarray
        Brackets, shape ``(n,)``.
    iterations : int, optional
        Bracket reductions; 64 shrink it by 0.618^64 ~ 4e-14.

    Returns
    -------
    tuple of numpy.ndarray
        ``(x_max, f(x_max))``.
    """
    a = np.array(lo, dtype=float)
    b = np.array(hi, dtype=float)
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc = f(c)
    fd = f(d)
    for _ in range(iterations):
        left = fc > fd  # the maximum lies in [a, d]: d becomes the new upper end
        a, b = np.where(left, a, c), np.where(left, d, b)
        x = np.where(left, b - _INV_PHI * (b - a), a + _INV_PHI * (b - a))
        fx = f(x)
        c, d, fc, fd = (
            np.where(left, x, d),
            np.where(left, c, x),
            np.where(left, fx, fd),
            np.where(left, fc, fx),
        )
    x = 0.5 * (a + b)
    return x, f(x)


def segment_peaks(
    nodes: Sequence[np.ndarray],
    forces: Sequence[np.ndarray],
    force_at: Sequence[Callable[[np.ndarray, np.ndarray], np.ndarray]],
    iterations: int = 64,
) -> tuple[np.ndarray, np.ndarray]:
    """The force peak over several segments, refined between nodes.

    Parameters
    ----------
    nodes : sequence of numpy.ndarray
        Per segment, the node times, shape ``(n, K)`` (cases by nodes), first and
        last node on the segment's boundaries.
    forces : sequence of numpy.ndarray
        Per segment, the force at the nodes (one-sided limits at the boundaries).
    force_at : sequence of callable
        Per segment, ``force_at(T, k, cases)``: the force of the cases ``cases``
        (integer indices) at times ``T`` lying in their node interval
        ``[k, k+1]`` of that segment.
    iterations : int, optional
        Golden-section reductions of the search around the largest node
        (:func:`maximize`; the batch solver's: :data:`BATCH_PEAK_ITERATIONS`).

    Returns
    -------
    tuple of numpy.ndarray
        ``(T_peak, F_max)``, shape ``(n,)``; NaN for a case whose force is not
        finite at every node (the solvers report it as failed).
    """
    best_t = None
    best_f = None
    for t_nodes, f_nodes, evaluate in zip(nodes, forces, force_at, strict=True):
        n, k_count = f_nodes.shape
        rows = np.arange(n)
        finite = np.all(np.isfinite(f_nodes), axis=1)
        k = np.argmax(np.where(finite[:, None], f_nodes, 0.0), axis=1)
        t_peak = t_nodes[rows, k]
        f_peak = f_nodes[rows, k]
        interior = finite & (k > 0) & (k < k_count - 1)
        if np.any(interior):
            # a node next to a zero-length (padding) interval is a segment end
            kc = np.clip(k, 1, k_count - 2)
            interior &= (t_nodes[rows, kc + 1] > t_nodes[rows, kc]) & (
                t_nodes[rows, kc] > t_nodes[rows, kc - 1]
            )
        if np.any(interior):
            idx = np.flatnonzero(interior)
            kk = k[idx]
            lo = t_nodes[idx, kk - 1]
            mid = t_nodes[idx, kk]
            hi = t_nodes[idx, kk + 1]

            def f(T, idx=idx, kk=kk, mid=mid, evaluate=evaluate):
                interval = np.where(T < mid, kk - 1, kk)
                return evaluate(T, interval, idx)

            t_ref, f_ref = maximize(f, lo, hi, iterations)
            better = f_ref >= f_peak[idx]
            t_peak[idx] = np.where(better, t_ref, t_peak[idx])
            f_peak[idx] = np.where(better, f_ref, f_peak[idx])
        if best_f is None:
            best_t, best_f, broken = t_peak, f_peak, ~finite
        else:
            take = f_peak > best_f
            best_t = np.where(take, t_peak, best_t)
            best_f = np.where(take, f_peak, best_f)
            broken |= ~finite
    # a case with any non-finite node force has no peak: NaN, never a finite
    # maximum over the finite part of a broken history
    return np.where(broken, np.nan, best_t), np.where(broken, np.nan, best_f)
