"""Smooth, monotone fit of the film's projected-area samples."""

import warnings

import numpy as np
import pytest

from parashock.exceptions import ExtractionError, FitWarning
from parashock.extraction.areafit import fit_area


def truth(T):
    return 0.5 + 40 * (1 - np.cos(np.pi * T / 2)) ** 1.5


def test_noise_free_samples_are_reproduced():
    T = np.linspace(0, 1, 60)
    fit = fit_area(T, truth(T))
    grid = np.linspace(0, 1, 401)
    np.testing.assert_allclose(fit(grid), truth(grid), atol=2e-3 * truth(1.0))
    assert fit.monotone


def test_noisy_monotone_samples_give_a_monotone_fit_within_the_noise():
    rng = np.random.default_rng(7)
    T = np.linspace(0, 1, 30)
    sp = truth(T) * (1 + rng.normal(0, 0.03, T.size))
    fit = fit_area(T, sp)
    grid = np.linspace(0, 1, 1001)
    assert np.all(fit.derivative(grid) >= -1e-9)
    # 3 % noise on 30 frames: the smooth fit is within about the noise everywhere
    assert np.max(np.abs(fit(grid) - truth(grid))) < 0.04 * truth(1.0)
    assert fit.residual_rms == pytest.approx(np.std(sp - truth(T)), rel=0.5)


def test_overshoot_is_not_forced_monotone():
    T = np.linspace(0, 1, 40)
    sp = 10 + 30 * np.sin(np.pi * T * 0.75) ** 2  # rises, overshoots, falls back
    with pytest.warns(FitWarning, match="not monotone"):
        fit = fit_area(T, sp)
    assert not fit.monotone
    forced = fit_area(T, sp, monotone=True)
    assert forced.monotone and np.all(forced.derivative(np.linspace(0, 1, 300)) >= -1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        free = fit_area(T, sp, monotone=False)
    assert not free.monotone


def test_too_few_samples():
    with pytest.raises(
        ExtractionError, match="at least 4 area samples up to T = 1, found 3"
    ):
        fit_area([0, 0.5, 1, 1.2, 1.3], [1, 2, 3, 3, 3], break_at=1.0)
