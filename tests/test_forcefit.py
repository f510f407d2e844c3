"""Least-squares polynomial force fit with the degree chosen from the data."""

import warnings

import numpy as np
import pytest

from parashock.exceptions import ExtractionError
from parashock.extraction.forcefit import _BLOCK_ROWS, _NestedFits, fit_force

TRUE = np.polynomial.Polynomial([200.0, 1500.0, -4000.0, 9000.0, -5000.0, -1500.0])


def _noisy(n=2000, sigma=20.0, seed=3):
    rng = np.random.default_rng(seed)
    T = np.linspace(0, 1, n)
    return T, TRUE(T) + rng.normal(0, sigma, n), sigma


@pytest.mark.parametrize("rule", ["bic", "aic", "cv"])
def test_recovers_a_known_polynomial_within_the_noise(rule):
    T, F, sigma = _noisy()
    fit = fit_force(T, F, rule)
    assert 5 <= fit.degree <= 9
    # the residual RMS estimates the noise: sigma within 5 % (chi distribution, n = 2000)
    assert fit.residual_rms == pytest.approx(sigma, rel=0.05)
    # the fit's error at any point: standard error sigma sqrt(k/n), k coefficients;
    # allow 5 of them (a generous bound on the maximum over the whole range)
    grid = np.linspace(0, 1, 501)
    bound = 5 * sigma * np.sqrt((fit.degree + 1) / T.size) * 2
    assert np.max(np.abs(fit(grid) - TRUE(grid))) < bound


def test_bic_picks_the_true_degree_without_noise_penalty_games():
    T, F, _ = _noisy(sigma=5.0)
    fit = fit_force(T, F, "bic")
    assert fit.degree == 5
    # the first cap: one coefficient per 8 samples, at most 30; not widened
    assert fit.cap == 30 and not fit.at_cap
    assert set(fit.scores) == set(range(2, 31))


def test_a_criterion_at_the_cap_widens_the_search_and_then_says_so():
    T = np.linspace(0, 1, 3000)
    # noise-free, of finite smoothness: every degree fits better, BIC wants them all
    F = 1000 * np.abs(T - 0.4) ** 1.5
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said in the extraction's report, not warned
        fit = fit_force(T, F, "bic")
    assert fit.at_cap and fit.cap == fit.degree == 60
    assert fit.cap_note.startswith("force fit: BIC chose the highest degree tried (60")
    assert (
        fit_force(np.linspace(0, 1, 200), TRUE(np.linspace(0, 1, 200)), "bic").cap_note
        is None
    )


def test_fixed_degree_reproduces_a_polynomial_exactly():
    T = np.linspace(0, 1, 50)
    fit = fit_force(T, TRUE(T), 5)
    np.testing.assert_allclose(fit(T), TRUE(T), rtol=1e-11)
    np.testing.assert_allclose(fit.coefficients(), TRUE.coef, rtol=1e-8, atol=1e-6)
    # the exact antiderivative from 0
    np.testing.assert_allclose(fit.impulse(T), TRUE.integ(lbnd=0)(T), rtol=1e-10, atol=1e-9)
    assert fit.criterion == "fixed"


def test_too_few_samples():
    with pytest.raises(ExtractionError, match="samples"):
        fit_force([0, 0.5, 1.0], [1, 2, 3], "bic")
    with pytest.raises(ExtractionError, match="samples"):
        fit_force([0, 0.5, 1.0], [1, 2, 3], 4)


@pytest.mark.parametrize("n", [40, 2 * _BLOCK_ROWS + 17])
def test_blockwise_qr_matches_numpy_least_squares_for_every_degree(n):
    # the tall-skinny QR in blocks against numpy's SVD least squares on the whole
    # Vandermonde matrix (an independent solver); the Chebyshev-Vandermonde matrix of
    # evenly spread points is well conditioned (cond < 1e2 up to degree 12), so both
    # agree to ~1e-12 relative; 1e-9 leaves room for the conditioning
    rng = np.random.default_rng(5)
    T = np.sort(rng.uniform(0, 1, n))
    F = TRUE(T) + rng.normal(0, 20, n)
    nested = _NestedFits(T, F, 12, (0.0, 1.0))
    for degree in range(13):
        poly, rss = nested.fit(degree)
        reference = np.polynomial.Chebyshev.fit(T, F, degree, domain=(0.0, 1.0))
        scale = np.max(np.abs(reference.coef))
        np.testing.assert_allclose(poly.coef, reference.coef, rtol=0, atol=1e-9 * scale)
        direct = float(np.sum((reference(T) - F) ** 2))
        assert rss == pytest.approx(direct, rel=1e-9)
