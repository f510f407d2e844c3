"""Smooth fit of the projected-area samples from film (Section III, step 3).

Film gives the projected area Sp at a few dozen frames, with a few percent of
noise. The fit is a penalised cubic regression spline (P-spline: B-splines on
uniform knots, a second-difference penalty whose weight is chosen by generalised
cross-validation), constrained to be non-decreasing where the data allow it: the
B-spline coefficients are a non-negative cumulative sum, so the spline is monotone
by construction (``scipy.optimize.lsq_linear``). If the monotone fit is clearly worse
than the free one, the data are not monotone (an overshoot, say) and the free fit is
kept, with a :class:`~parashock.exceptions.FitWarning`.

By default the spline fits the logarithm of the area (``scale="log"``): film noise
is a few percent of the area, so in the logarithm it is the same at every frame; the
small stretched-out area at T = 0 is fitted as closely, relatively, as the full
canopy; the fit is positive by construction; and the near-exponential early growth
of a canopy is what the second-difference penalty leaves alone. ``scale="linear"``
fits the area itself.

The area function and its derivative come from the spline itself, so that
d(V/V_max)/dT is taken by the chain rule, never by differencing noisy samples.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import lsq_linear

from parashock.exceptions import ExtractionError, FitError, FitWarning, OptionsError

__all__ = ["AreaFit", "fit_area", "EXACT_SAMPLES_RMS", "GCV_PENALTY_WEIGHTS"]

EXACT_SAMPLES_RMS = 2e-3
"""Below this RMS residual (of ln Sp) the area samples are taken as exact, not film:
0.2 % of the area, well below the 1-5 % read error of film frames and well above the
round-off of samples written with 5 significant digits (1e-5). [-]"""

GCV_PENALTY_WEIGHTS = np.logspace(-10, 3, 40)
"""Penalty weights searched by generalised cross-validation, relative to
trace(B^T B) / trace(P^T P) of the design and penalty matrices: from interpolation
(1e-10) to the penalty's null space (1e3, a straight line in each piece); 40 steps,
about three per decade, resolve the flat minimum of the GCV score. [-]"""


@dataclass
class AreaFit:
    """A smooth fit of the projected area in dimensionless time.

    Attributes
    ----------
    spline : scipy.interpolate.BSpline
        The fitted spline: Sp(T) [m^2], or ln Sp(T) for ``scale="log"``.
    scale : {"log", "linear"}
        What the spline fits.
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
    break_at : float or None
        A T where the spline is only continuous (a kink is allowed): the end of the
        fill, T = 1. The derivative there is the left limit.
    """

    spline: BSpline
    scale: str
    monotone: bool
    smoothing: float
    residual_rms: float
    n_samples: int
    domain: tuple[float, float]
    break_at: float | None = None

    def __call__(self, T):
        """Sp(T). [m^2]"""
        values = self.spline(np.asarray(T, dtype=float))
        return np.exp(values) if self.scale == "log" else values

    def derivative(self, T):
        """dSp/dT (the left limit at ``break_at``). [m^2]"""
        t = np.asarray(T, dtype=float)
        if self.break_at is not None:
            t = np.where(t == self.break_at, np.nextafter(self.break_at, -np.inf), t)
        slope = self.spline.derivative()(t)
        return np.exp(self.spline(t)) * slope if self.scale == "log" else slope


def _basis(t_samples, lo, hi, intervals, break_at=None):
    """Cubic B-splines on uniform knots, with an optional continuous-only joint.

    Knots are uniform on [lo, hi], or on [lo, break_at] followed by one piece on
    [break_at, hi] joined only continuously (a triple knot at break_at).
    """
    if break_at is None:
        inner = np.linspace(lo, hi, intervals + 1)
        knots = np.concatenate([[lo] * 3, inner, [hi] * 3])
    else:
        inner = np.linspace(lo, break_at, intervals + 1)
        knots = np.concatenate([[lo] * 3, inner, [break_at] * 2, [hi] * 4])
    n_coef = len(knots) - 4
    design = BSpline.design_matrix(np.clip(t_samples, lo, hi), knots, 3).toarray()
    return knots, n_coef, design


def _penalty(n_coef, joint=None):
    """Second differences of the coefficients, none across a continuous-only joint."""
    rows = np.diff(np.eye(n_coef), n=2, axis=0)
    if joint is not None:
        rows = np.delete(rows, joint - 1, axis=0)  # the row of (c[j-1], c[j], c[j+1])
    return rows


def _free_spline(t, ys, lo, hi, intervals, smoothing, break_at=None):
    """Penalised least-squares spline; the penalty by GCV unless ``smoothing`` is given."""
    knots, n_coef, design = _basis(t, lo, hi, intervals, break_at)
    n = t.size
    # the coefficient that is the spline's value at the joint (its basis is 1 there)
    joint = None if break_at is None else intervals + 2
    penalty = _penalty(n_coef, joint)
    gram = design.T @ design
    pen = penalty.T @ penalty
    unit = np.trace(gram) / np.trace(pen)

    def solve(lam):
        lhs = gram + lam * unit * pen
        coef = np.linalg.solve(lhs, design.T @ ys)
        hat = np.trace(np.linalg.solve(lhs, gram))
        rss = float(np.sum((design @ coef - ys) ** 2))
        return n * rss / max(n - hat, 1e-9) ** 2, lam, coef, hat

    if smoothing == "gcv":
        score, lam, coef, hat = min(
            (solve(lam) for lam in GCV_PENALTY_WEIGHTS), key=lambda r: r[0]
        )
    else:
        score, lam, coef, hat = solve(float(smoothing))
    return {
        "knots": knots,
        "n_coef": n_coef,
        "design": design,
        "penalty": penalty,
        "unit": unit,
        "lam": lam,
        "coef": coef,
        "score": score,
    }


def fit_area(
    T,
    projected_area,
    *,
    monotone: bool | str = "auto",
    smoothing: float | str = "gcv",
    intervals: int | None = None,
    domain: tuple[float, float] | None = None,
    scale: str = "log",
    break_at: float | None = None,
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
        monotone fit unless its mean squared residual exceeds three times the noise
        variance estimated from the samples' second differences: then the data are
        not monotone (an overshoot) and the free fit is kept.
    smoothing : float or "gcv", optional
        Penalty weight, or chosen by generalised cross-validation (default).
    intervals : int, optional
        Knot intervals of the spline (default: half the samples up to ``break_at``,
        4 to 30; for exact samples, fitted so to better than
        :data:`EXACT_SAMPLES_RMS`, one fewer than all the samples, 4 to 40).
    domain : tuple of float, optional
        T range of the spline (default: the samples' range).
    scale : {"log", "linear"}, optional
        Fit ln Sp (default) or Sp. Samples at or below zero are raised to 1e-4 of
        the largest area for the logarithm.
    break_at : float, optional
        The end of the fill (T = 1), where the canopy stops growing. Film samples
        are fitted up to it only. Exact samples (fitted to better than
        :data:`EXACT_SAMPLES_RMS`) are fitted beyond it too, the spline breaking its
        slope there: the samples after the fill then set the level at its end
        without rounding off the corner.

    Returns
    -------
    AreaFit

    Raises
    ------
    FitError
        Fewer than 5 samples, or a failed least-squares problem.
    """
    t, y = _finite_samples(T, projected_area)
    if scale not in ("log", "linear"):
        raise OptionsError(f"scale: expected 'log' or 'linear', found {scale!r}")
    lo, hi = domain if domain is not None else (float(t.min()), float(t.max()))
    if break_at is not None and not lo < break_at < hi:
        break_at = None
    peak = float(np.max(np.abs(y))) or 1.0
    if scale == "log":
        ys = np.log(np.maximum(y, 1e-4 * peak) / peak)
    else:
        ys = y / peak
    fit, keep, hi, break_at = _free_fit(t, ys, lo, hi, break_at, intervals, smoothing)
    t, y, ys = t[keep], y[keep], ys[keep]
    coef, use_monotone = fit["coef"], False
    if monotone is True or monotone == "auto":
        coef, use_monotone = _monotone_fit(fit, t, ys, scale, force=monotone is True)
    if scale == "log":
        spline = BSpline(fit["knots"], coef + np.log(peak), 3, extrapolate=True)
    else:
        spline = BSpline(fit["knots"], coef * peak, 3, extrapolate=True)
    lam = float(fit["lam"])
    result = AreaFit(spline, scale, use_monotone, lam, 0.0, t.size, (lo, hi), break_at)
    result.residual_rms = float(np.sqrt(np.mean((result(t) - y) ** 2)))
    return result


def _finite_samples(T, projected_area):
    """The finite samples (at least 5), as float arrays."""
    t = np.asarray(T, dtype=float)
    y = np.asarray(projected_area, dtype=float)
    keep = np.isfinite(t) & np.isfinite(y)
    t, y = t[keep], y[keep]
    if t.size < 5:
        raise ExtractionError(f"expected at least 5 projected-area samples, found {t.size}")
    return t, y


def _free_fit(t, ys, lo, hi, break_at, intervals, smoothing):
    """The penalised spline without the monotone constraint, film or exact samples.

    Film samples are fitted up to the break only, with half as many knot intervals
    as samples. Samples fitted so to better than :data:`EXACT_SAMPLES_RMS` are exact
    (made by a model, with an exact t_f): then nearly one interval per sample (with
    noise, GCV would let that many knots interpolate it), and the spline breaks its
    slope at ``break_at``, the samples beyond setting the level there.

    Returns
    -------
    tuple
        ``(fit, keep, hi, break_at)``: the spline's arrays (see
        :func:`_free_spline`), the mask of the samples it fits, its upper end and
        its break (``None`` for film).
    """
    n = t.size
    upto = np.ones(n, dtype=bool) if break_at is None else t <= break_at
    end = hi if break_at is None else break_at
    count = intervals or int(np.clip(int(upto.sum()) // 2, 4, 30))
    fit = _free_spline(t[upto], ys[upto], lo, end, count, smoothing)
    residual = np.sqrt(np.mean((fit["design"] @ fit["coef"] - ys[upto]) ** 2))
    if residual < EXACT_SAMPLES_RMS:
        count = intervals or int(np.clip(n - 3, 4, 40))
        fit = _free_spline(t, ys, lo, hi, count, smoothing, break_at)
        return fit, np.ones(n, dtype=bool), hi, break_at
    return fit, upto, end, None


def _monotone_fit(fit, t, ys, scale, *, force):
    """Coefficients of the non-decreasing spline, if the data allow it.

    c = L delta with increments delta_j >= 0 (j >= 1); delta_0 = c_0, the value at
    T = lo, is free in log scale and >= 0 (Sp(lo) >= 0) in linear scale. The data
    allow monotony when its residual is what noise explains: the noise variance from
    second differences of successive samples (Rice's estimator, model-free, so an
    over-flexible free fit cannot make noise look like signal). Otherwise the free
    fit is kept, with a :class:`FitWarning`, unless ``force``.

    Returns
    -------
    tuple
        ``(coefficients, monotone)``.
    """
    design, penalty = fit["design"], fit["penalty"]
    n, n_coef = design.shape
    cumulative = np.tril(np.ones((n_coef, n_coef)))
    weight = np.sqrt(fit["lam"] * fit["unit"])
    a_mat = np.vstack([design @ cumulative, weight * penalty @ cumulative])
    b_vec = np.concatenate([ys, np.zeros(penalty.shape[0])])
    lower = np.zeros(n_coef)
    if scale == "log":
        lower[0] = -np.inf
    solution = lsq_linear(
        a_mat, b_vec, bounds=(lower, np.inf), lsmr_tol="auto", method="bvls"
    )
    if not solution.success:
        raise FitError(f"monotone area fit failed: {solution.message}")
    mono_coef = cumulative @ solution.x
    mono_rss = float(np.sum((design @ mono_coef - ys) ** 2))
    second = np.diff(ys[np.argsort(t)], 2)
    noise2 = float(np.sum(second**2) / (6 * max(second.size, 1)))
    if force or mono_rss <= n * (3 * noise2 + 1e-6):
        return mono_coef, True
    free_rms = float(np.sqrt(np.sum((design @ fit["coef"] - ys) ** 2) / n))
    what = "ln Sp" if scale == "log" else "Sp / Sp_peak"
    warnings.warn(
        f"area samples are not monotone (RMS of {what}: {np.sqrt(mono_rss / n):.3g} "
        f"monotone vs {free_rms:.3g} free): kept the free fit",
        FitWarning,
        stacklevel=3,
    )
    return fit["coef"], False
