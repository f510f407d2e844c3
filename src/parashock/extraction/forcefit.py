"""Least-squares polynomial fit of the measured riser force (Section III, step 1).

The force samples F(T), T = t / t_f, are fitted by a polynomial in the Chebyshev
basis of ``numpy.polynomial`` on a scaled domain (well conditioned up to high
degree). The degree is chosen from the data by an information criterion (BIC,
default, or AIC) or by k-fold cross-validation, within bounds; a fixed degree is an
option. The fit has an exact antiderivative, used by the impulse equation (Eq. 7).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import Chebyshev

from parashock.exceptions import ExtractionError, FitError, OptionsError

__all__ = ["ForceFit", "fit_force", "DEGREE_CRITERIA"]

DEGREE_CRITERIA = ("bic", "aic", "cv")


@dataclass
class ForceFit:
    """A polynomial fit of the force in dimensionless time.

    Attributes
    ----------
    polynomial : numpy.polynomial.Chebyshev
        F(T). [N]
    degree : int
        Degree of the polynomial.
    residual_rms : float
        Root-mean-square residual of the fit. [N]
    criterion : str
        How the degree was chosen (``"bic"``, ``"aic"``, ``"cv"`` or ``"fixed"``).
    scores : dict of int to float
        The criterion's value for every degree tried.
    n_samples : int
        Samples fitted.
    domain : tuple of float
        T range of the samples fitted.
    """

    polynomial: Chebyshev
    degree: int
    residual_rms: float
    criterion: str
    n_samples: int
    domain: tuple[float, float]
    scores: dict[int, float] = field(default_factory=dict)

    def __call__(self, T):
        """F(T). [N]"""
        return self.polynomial(np.asarray(T, dtype=float))

    def impulse(self, T):
        """Exact integral of the fit from 0 to T, integral_0^T F dT. [N]"""
        anti = self.polynomial.integ(lbnd=0.0)
        return anti(np.asarray(T, dtype=float))

    def coefficients(self) -> np.ndarray:
        """Coefficients of the fit in the ordinary power basis of T. [N]"""
        return self.polynomial.convert(
            kind=np.polynomial.Polynomial, domain=[-1, 1], window=[-1, 1]
        ).coef


def _fit(T, F, degree, domain):
    try:
        return Chebyshev.fit(T, F, degree, domain=domain)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise FitError(f"polynomial fit of degree {degree} failed: {exc}") from None


def fit_force(
    T,
    force,
    degree: int | str = "bic",
    *,
    min_degree: int = 2,
    max_degree: int = 20,
    folds: int = 5,
    domain: tuple[float, float] | None = None,
) -> ForceFit:
    """Fit the force by least squares with a polynomial in T (Section III).

    Parameters
    ----------
    T : array_like
        Dimensionless times of the samples. [-]
    force : array_like
        Measured riser force. [N]
    degree : int or {"bic", "aic", "cv"}, optional
        A fixed degree, or how to choose it from the data: Bayesian or Akaike
        information criterion, or ``folds``-fold cross-validation (interleaved
        folds, deterministic).
    min_degree, max_degree : int, optional
        Bounds of the degree search (``max_degree`` is also capped so that there
        are at least three samples per coefficient).
    folds : int, optional
        Folds of the cross-validation.
    domain : tuple of float, optional
        Domain mapped onto [-1, 1] (default: the samples' range).

    Returns
    -------
    ForceFit

    Raises
    ------
    FitError
        Too few samples, or the least-squares problem failed.
    """
    t = np.asarray(T, dtype=float)
    f = np.asarray(force, dtype=float)
    keep = np.isfinite(t) & np.isfinite(f)
    t, f = t[keep], f[keep]
    n = t.size
    if domain is None:
        domain = (float(t.min()), float(t.max())) if n else (0.0, 1.0)
    if isinstance(degree, int | np.integer):
        if n < degree + 2:
            raise ExtractionError(
                f"expected more than {degree + 1} force samples, found {n}"
            )
        poly = _fit(t, f, int(degree), domain)
        rms = float(np.sqrt(np.mean((poly(t) - f) ** 2)))
        return ForceFit(poly, int(degree), rms, "fixed", n, domain)
    if degree not in DEGREE_CRITERIA:
        raise OptionsError(
            f"degree: expected an integer or one of {DEGREE_CRITERIA}, found {degree!r}"
        )
    top = min(max_degree, n // 3 - 1)
    if top < min_degree:
        raise ExtractionError(
            f"expected at least {3 * (min_degree + 1)} force samples to choose a degree, "
            f"found {n}"
        )
    scores: dict[int, float] = {}
    fits: dict[int, Chebyshev] = {}
    for deg in range(min_degree, top + 1):
        poly = _fit(t, f, deg, domain)
        fits[deg] = poly
        if degree == "cv":
            order = np.argsort(t)
            errors = 0.0
            for k in range(folds):
                test = order[k::folds]
                train = np.setdiff1d(order, test)
                part = _fit(t[train], f[train], deg, domain)
                errors += float(np.sum((part(t[test]) - f[test]) ** 2))
            scores[deg] = errors / n
        else:
            rss = float(np.sum((poly(t) - f) ** 2))
            rss = max(rss, np.finfo(float).tiny)
            k = deg + 1
            penalty = np.log(n) if degree == "bic" else 2.0
            scores[deg] = n * np.log(rss / n) + penalty * k
    best = min(scores, key=scores.get)
    poly = fits[best]
    rms = float(np.sqrt(np.mean((poly(t) - f) ** 2)))
    return ForceFit(poly, best, rms, degree, n, domain, scores)
