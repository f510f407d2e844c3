"""Smooth fit of the projected-area samples from film (Section III, step 3).

Film gives the projected area Sp at a few dozen frames, with a few percent of
noise. The fit is a penalised cubic regression spline (P-spline: B-splines on
uniform knots, a second-difference penalty whose weight is chosen by generalised
cross-validation), constrained to be non-decreasing where the data allow it: the
B-spline coefficients are a non-negative cumulative sum, so the spline is monotone
by construction (``scipy.optimize.lsq_linear``). If the monotone fit is clearly worse
than the free one, the data are not monotone (an overshoot, say) and the free fit is
kept, with a :class:`~parashock.exceptions.FitWarning`.

The area function and its derivative come from the spline itself, so that
d(V/V_max)/dT is taken by the chain rule, never by differencing noisy samples.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import lsq_linear

from parashock.exceptions import FitError, FitWarning

__all__ = ["AreaFit", "fit_area"]


@dataclass
class AreaFit:
    """A smooth fit of the projected area in dimensionless time.

    Attributes
    ----------
    spline : scipy.interpolate.BSpline
        Sp(T). [m^2]
    monotone : bool
        Whether the monotone constraint was applied.
    smoothing : float
        Penalty weight (relative to the basis' cross-product scale). [-]
    residual_rms : float
        RMS residual of the fit. [m^2]
    n_samples : int
        Samples fitted.
    domain : tuple of float
        T range of the spline.
    """

    spline: BSpline
    monotone: bool
    smoothing: float
    residual_rms: float
    n_samples: int
    domain: tuple[float, float]

    def __call__(self, T):
        """Sp(T). [m^2]"""
        return self.spline(np.asarray(T, dtype=float))

    def derivative(self, T):
        """dSp/dT. [m^2]"""
        return self.spline.derivative()(np.asarray(T, dtype=float))


def _basis(t_samples, lo, hi, intervals):
    inner = np.linspace(lo, hi, intervals + 1)
    knots = np.concatenate([[lo] * 3, inner, [hi] * 3])
    n_coef = len(knots) - 4
    design = BSpline.design_matrix(np.clip(t_samples, lo, hi), knots, 3).toarray()
    return knots, n_coef, design


def _penalty(n_coef):
    return np.diff(np.eye(n_coef), n=2, axis=0)


def fit_area(
    T,
    projected_area,
    *,
    monotone: bool | str = "auto",
    smoothing: float | str = "gcv",
    intervals: int | None = None,
    domain: tuple[float, float] | None = None,
) -> AreaFit:
    """Fit the measured projected area by a smooth (monotone) spline in T.

    Parameters
    ----------
    T : array_like
        Dimensionless times of the area samples. [-]
    projected_area : array_like
        Measured projected area Sp. [m^2]
    monotone : {"auto", True, False}, optional
        ``True``: non-decreasing spline; ``False``: free; ``"auto"`` (default): the
        monotone fit unless its RMS residual exceeds the free fit's by more than
        5 % plus 0.1 % of the largest area (the data are not monotone).
    smoothing : float or "gcv", optional
        Penalty weight, or chosen by generalised cross-validation (default).
    intervals : int, optional
        Knot intervals of the spline (default: half the samples, 4 to 30).
    domain : tuple of float, optional
        T range of the spline (default: the samples' range).

    Returns
    -------
    AreaFit

    Raises
    ------
    FitError
        Fewer than 5 samples, or a failed least-squares problem.
    """
    t = np.asarray(T, dtype=float)
    y = np.asarray(projected_area, dtype=float)
    keep = np.isfinite(t) & np.isfinite(y)
    t, y = t[keep], y[keep]
    n = t.size
    if n < 5:
        raise FitError(f"expected at least 5 projected-area samples, found {n}")
    lo, hi = domain if domain is not None else (float(t.min()), float(t.max()))
    intervals = intervals or int(np.clip(n // 2, 4, 30))
    knots, n_coef, design = _basis(t, lo, hi, intervals)
    scale = float(np.max(np.abs(y))) or 1.0
    ys = y / scale
    penalty = _penalty(n_coef)
    gram = design.T @ design
    pen = penalty.T @ penalty
    unit = np.trace(gram) / np.trace(pen)

    def free_fit(lam):
        lhs = gram + lam * unit * pen
        coef = np.linalg.solve(lhs, design.T @ ys)
        hat = np.trace(np.linalg.solve(lhs, gram))
        return coef, hat

    if smoothing == "gcv":
        best = None
        for lam in np.logspace(-10, 3, 40):
            coef, hat = free_fit(lam)
            rss = float(np.sum((design @ coef - ys) ** 2))
            dof = max(n - hat, 1e-9)
            score = n * rss / dof**2
            if best is None or score < best[0]:
                best = (score, lam, coef)
        _, lam, free_coef = best
    else:
        lam = float(smoothing)
        free_coef, _ = free_fit(lam)
    free_rms = float(np.sqrt(np.mean((design @ free_coef - ys) ** 2)))

    use_monotone = monotone is True or monotone == "auto"
    coef = free_coef
    if use_monotone:
        # c = L delta, delta_0 >= 0 (Sp(lo) >= 0) and increments delta_j >= 0
        cumulative = np.tril(np.ones((n_coef, n_coef)))
        a_mat = np.vstack([design @ cumulative, np.sqrt(lam * unit) * penalty @ cumulative])
        b_vec = np.concatenate([ys, np.zeros(penalty.shape[0])])
        solution = lsq_linear(
            a_mat, b_vec, bounds=(0.0, np.inf), lsmr_tol="auto", method="bvls"
        )
        if not solution.success:
            raise FitError(f"monotone area fit failed: {solution.message}")
        mono_coef = cumulative @ solution.x
        mono_rms = float(np.sqrt(np.mean((design @ mono_coef - ys) ** 2)))
        if monotone is True or mono_rms <= 1.05 * free_rms + 1e-3:
            coef = mono_coef
        else:
            use_monotone = False
            warnings.warn(
                f"area samples are not monotone (RMS {mono_rms * scale:.4g} monotone vs "
                f"{free_rms * scale:.4g} free): kept the free fit",
                FitWarning,
                stacklevel=2,
            )
    spline = BSpline(knots, coef * scale, 3, extrapolate=True)
    rms = float(np.sqrt(np.mean((spline(t) - y) ** 2)))
    return AreaFit(spline, bool(use_monotone), float(lam), rms, n, (lo, hi))
