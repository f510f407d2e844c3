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
from numpy.polynomial.chebyshev import chebvander

from parashock.exceptions import ExtractionError, FitError, OptionsError
from parashock.options import DEGREE_CRITERIA

__all__ = ["ForceFit", "fit_force", "degree_cap", "DEGREE_LIMIT"]


SAMPLES_PER_COEFFICIENT = 8
"""The first degree cap leaves this many samples per coefficient. [-]"""

DEGREE_LIMIT = 60
"""Highest degree ever tried: the Chebyshev fit is well conditioned there, and a fill
needs no finer detail than 1/60 of t_f (the line oscillations of a two-body
opening, sampled at 500 Hz or more, have 5-20 cycles per fill). [-]"""


def degree_cap(n_samples: int) -> int:
    """The first degree cap for ``n_samples`` samples over the fill.

    One coefficient per :data:`SAMPLES_PER_COEFFICIENT` samples, from 10 to 30:
    a 0.2 s fill at 500 Hz (100 samples) is capped at 12, a 1 s fill at 1 kHz at 30.
    When the criterion's best degree is this cap the search widens (by half, up
    to :data:`DEGREE_LIMIT` and three samples per coefficient): the cap follows
    the record, not a constant.
    """
    return int(np.clip(n_samples // SAMPLES_PER_COEFFICIENT, 10, 30))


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
    cap : int
        Highest degree tried (the fixed degree for ``"fixed"``).
    at_cap : bool
        Whether the criterion chose the cap: the history may hold more detail than
        the degrees tried resolve (:attr:`cap_note` says so in words).
    """

    polynomial: Chebyshev
    degree: int
    residual_rms: float
    criterion: str
    n_samples: int
    domain: tuple[float, float]
    scores: dict[int, float] = field(default_factory=dict)
    cap: int = 0
    at_cap: bool = False

    @property
    def cap_note(self) -> str | None:
        """What a fit at the degree cap means, in one line; ``None`` below the cap."""
        if not self.at_cap:
            return None
        return (
            f"force fit: {self.criterion.upper()} chose the highest degree tried "
            f"({self.cap}, {self.n_samples} samples); the history holds detail a "
            "polynomial of that degree does not resolve"
        )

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


_BLOCK_ROWS = 1 << 15
"""Samples brought into the factorisation at a time: memory stays bounded (a few
MB) whatever the record's length."""


class _NestedFits:
    """Least-squares Chebyshev fits of every degree up to ``top`` from one QR.

    The samples' Chebyshev-Vandermonde matrix V (columns T_0..T_top of the mapped
    time) with the force appended, [V | F], is reduced to its triangular factor R
    block by block (each block stacked under the R so far and factored again: the
    tall-skinny QR), so no n x (top + 1) matrix is ever formed. The fit of degree d
    uses the leading d + 1 columns: it solves R[:d+1, :d+1] c = R[:d+1, -1], and
    since [V | F] = Q R with orthonormal Q, its residual sum of squares is
    ||R[:, :d+1] c - R[:, -1]||^2 exactly.
    """

    def __init__(self, T, F, top: int, domain):
        self.top = top
        self.domain = domain
        low, high = domain
        scale = 2.0 / (high - low) if high > low else 1.0
        r = np.zeros((0, top + 2))
        for begin in range(0, T.size, _BLOCK_ROWS):
            x = (T[begin : begin + _BLOCK_ROWS] - low) * scale - 1.0
            block = np.empty((x.size, top + 2))
            block[:, :-1] = chebvander(x, top)
            block[:, -1] = F[begin : begin + _BLOCK_ROWS]
            try:
                r = np.linalg.qr(np.vstack([r, block]), mode="r")
            except np.linalg.LinAlgError as exc:
                raise FitError(f"polynomial fit failed: {exc}") from None
        self.r = r

    def fit(self, degree: int) -> tuple[Chebyshev, float]:
        """The fit of ``degree`` and its residual sum of squares. [N], [N^2]"""
        k = degree + 1
        coef, *_ = np.linalg.lstsq(self.r[:k, :k], self.r[:k, -1], rcond=None)
        if not np.all(np.isfinite(coef)):
            raise FitError(f"polynomial fit of degree {degree} failed: no finite solution")
        rss = float(np.sum((self.r[:, :k] @ coef - self.r[:, -1]) ** 2))
        return Chebyshev(coef, domain=self.domain), rss


def _rms(poly: Chebyshev, T, F) -> float:
    """Root-mean-square residual, evaluated block by block. [N]"""
    total = 0.0
    for begin in range(0, T.size, _BLOCK_ROWS):
        part = slice(begin, begin + _BLOCK_ROWS)
        total += float(np.sum((poly(T[part]) - F[part]) ** 2))
    return float(np.sqrt(total / T.size))


def fit_force(
    T,
    force,
    degree: int | str = "bic",
    *,
    min_degree: int = 2,
    max_degree: int | str = "auto",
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
    min_degree : int, optional
        Lowest degree tried.
    max_degree : int or "auto", optional
        Highest degree tried; ``"auto"`` (default): :func:`degree_cap` of the
        sample count, widened while the criterion's best degree is the cap. Either
        way at most three samples per coefficient. A best degree at the final cap
        is reported (``at_cap``, and :attr:`ForceFit.cap_note`, which
        ``parashock extract`` prints), not warned of: a long, detailed record
        meets it on every command that extracts it, and says it once, where the
        fits are reported.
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
    if not keep.all():
        t, f = t[keep], f[keep]
    n = t.size
    if domain is None:
        domain = (float(t.min()), float(t.max())) if n else (0.0, 1.0)
    if isinstance(degree, int | np.integer):
        if n < degree + 2:
            raise ExtractionError(
                f"expected more than {degree + 1} force samples, found {n}"
            )
        poly, _ = _NestedFits(t, f, int(degree), domain).fit(int(degree))
        return ForceFit(
            poly, int(degree), _rms(poly, t, f), "fixed", n, domain, cap=int(degree)
        )
    if degree not in DEGREE_CRITERIA:
        raise OptionsError(
            f"degree: expected an integer or one of {DEGREE_CRITERIA}, found {degree!r}"
        )
    most = n // 3 - 1
    adaptive = max_degree == "auto"
    if adaptive:
        top, limit = min(degree_cap(n), most), min(DEGREE_LIMIT, most)
    elif isinstance(max_degree, int | np.integer):
        top = limit = min(int(max_degree), most)
    else:
        raise OptionsError(
            f"max_degree: expected an integer or 'auto', found {max_degree!r}"
        )
    if top < min_degree:
        raise ExtractionError(
            f"expected at least {3 * (min_degree + 1)} force samples to choose a degree, "
            f"found {n}"
        )
    while True:
        best, fits, scores = _choose_degree(t, f, degree, min_degree, top, folds, domain)
        at_cap = best == top
        if not at_cap or top >= limit:
            break
        top = min(limit, top + max(top // 2, 1))
    poly = fits[best][0]
    return ForceFit(
        poly, best, _rms(poly, t, f), degree, n, domain, scores, cap=top, at_cap=at_cap
    )


def _choose_degree(t, f, degree, min_degree, top, folds, domain):
    """Every degree's fit up to ``top`` and the criterion's choice among them."""
    n = t.size
    nested = _NestedFits(t, f, top, domain)
    fits = {deg: nested.fit(deg) for deg in range(min_degree, top + 1)}
    if degree == "cv":
        scores = _cross_validation_scores(t, f, top, min_degree, folds, domain)
    else:
        penalty = np.log(n) if degree == "bic" else 2.0
        scores = {
            deg: n * np.log(max(rss, np.finfo(float).tiny) / n) + penalty * (deg + 1)
            for deg, (_, rss) in fits.items()
        }
    return min(scores, key=scores.get), fits, scores


def _cross_validation_scores(t, f, top, min_degree, folds, domain) -> dict[int, float]:
    """Mean squared prediction error of every degree, interleaved folds in time."""
    order = np.argsort(t)
    errors = dict.fromkeys(range(min_degree, top + 1), 0.0)
    for k in range(folds):
        test = order[k::folds]
        train = np.setdiff1d(order, test)
        nested = _NestedFits(t[train], f[train], top, domain)
        for deg in errors:
            part, _ = nested.fit(deg)
            errors[deg] += float(np.sum((part(t[test]) - f[test]) ** 2))
    return {deg: e / t.size for deg, e in errors.items()}
