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

BATCH_PEAK_ITERATIONS = 10
"""Golden-section reductions of the batch solver's peak search (its kernel's too),
which then ends on a parabolic step (:func:`maximize` with ``parabola``).

Ten shrink the two node intervals around the largest node by 0.618^10 ~ 8e-3, to 2e-5 in
T at the default 0.0025 steps (4e-5 at the fits' 0.005), where the force is a parabola
to within its round-off: the vertex is then as exact as round-off in the force lets a
smooth maximum be located, ~ sqrt(2 eps F / F''), some 1e-8 of t_f. Against 64
reductions without the step (which the reference solver, with steps up to 20 times
longer, keeps) the peak time moves by at most 1.0e-8 of t_f and F_max by 2e-15 over
3,000 cases of the paper's range in either mode; 8 reductions move it by 6e-8. [-]"""


def maximize(
    f: Callable[[np.ndarray], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int = 64,
    parabola: bool = False,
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
    parabola : bool, optional
        End on the vertex of the parabola through the best point and its two
        neighbours (successive parabolic interpolation's step, Brent 1973, ch. 5),
        where it lies between them, instead of the bracket's middle; the better of
        it and the best point is taken.

    Returns
    -------
    tuple of numpy.ndarray
        ``(x_max, f(x_max))``.
    """
    a = np.array(lo, dtype=float)
    b = np.array(hi, dtype=float)
    fa = np.full(a.shape, np.nan)  # the ends' values, once they are former points
    fb = np.full(a.shape, np.nan)
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc = f(c)
    fd = f(d)
    for _ in range(iterations):
        left = fc > fd  # the maximum lies in [a, d]: d becomes the new upper end
        fa, fb = np.where(left, fa, fc), np.where(left, fd, fb)
        a, b = np.where(left, a, c), np.where(left, d, b)
        x = np.where(left, b - _INV_PHI * (b - a), a + _INV_PHI * (b - a))
        fx = f(x)
        c, d, fc, fd = (
            np.where(left, x, d),
            np.where(left, c, x),
            np.where(left, fx, fd),
            np.where(left, fc, fx),
        )
    if not parabola:
        x = 0.5 * (a + b)
        return x, f(x)
    x, fx = parabola_step(a, c, d, b, fa, fc, fd, fb)
    fv = f(x)
    better = fv >= fx
    return np.where(better, x, np.where(fc > fd, c, d)), np.where(better, fv, fx)


def parabola_step(a, c, d, b, fa, fc, fd, fb):
    """The vertex of the parabola through the best inner point and its neighbours.

    ``a < c < d < b`` with their values; returns ``(x, f_best)``: the vertex where
    it lies strictly between the neighbours (else the middle of ``[a, b]``) and the
    best inner value. Works on arrays and on floats alike.
    """
    left = fc > fd
    x1 = np.where(left, a, c)
    x2 = np.where(left, c, d)
    x3 = np.where(left, d, b)
    f1 = np.where(left, fa, fc)
    f2 = np.where(left, fc, fd)
    f3 = np.where(left, fd, fb)
    p = (x2 - x1) ** 2 * (f2 - f3) - (x2 - x3) ** 2 * (f2 - f1)
    q = (x2 - x1) * (f2 - f3) - (x2 - x3) * (f2 - f1)
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = x2 - 0.5 * p / q
    inside = np.isfinite(vertex) & (vertex > x1) & (vertex < x3)
    return np.where(inside, vertex, 0.5 * (a + b)), f2


def segment_peaks(
    nodes: Sequence[np.ndarray],
    forces: Sequence[np.ndarray],
    force_at: Sequence[Callable[[np.ndarray, np.ndarray], np.ndarray]],
    iterations: int = 64,
    parabola: bool = False,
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
    parabola : bool, optional
        End the search on a parabolic step (:func:`maximize`; the batch solver's).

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

            t_ref, f_ref = maximize(f, lo, hi, iterations, parabola)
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
