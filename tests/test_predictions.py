"""A design's prediction interval and band histories, from the library (not the CLI)."""

import math

import numpy as np
import pytest

from parashock.data import shipped_functions_path
from parashock.forward.batch import solve_batch
from parashock.forward.reference import solve
from parashock.functions import FunctionBand
from parashock.intervals import Calibration
from parashock.io.tables import read_functions
from parashock.options import ModelOptions
from parashock.prediction import band_histories, history_interval, prediction_interval


@pytest.fixture(scope="module")
def shipped_pair():
    return read_functions(shipped_functions_path("prescribed_area"))


def _cv_plus_by_hand(calibration, fold_force, level):
    """CV+ (Barber et al. 2021) of F_max from each fold's prediction, by its ranks."""
    residuals = calibration.residuals["max_force"]
    keep = np.isfinite(residuals)
    centres = np.log(fold_force[calibration.fold_of])[keep]
    r = residuals[keep]
    n, alpha = r.size, 1 - level
    low = np.sort(centres - r)[math.floor(alpha * (n + 1)) - 1]
    high = np.sort(centres + r)[math.ceil((1 - alpha) * (n + 1)) - 1]
    return math.exp(low), math.exp(high)


@pytest.mark.parametrize(
    "solver", ["batch", pytest.param("reference", marks=pytest.mark.slow)]
)
def test_the_interval_is_cv_plus_over_the_folds(shipped_pair, usaf44, solver):
    design = usaf44.replace(filling_time=None)
    calibration = Calibration.from_table(shipped_pair)
    options = ModelOptions(mode="prescribed_area")
    interval, why_not = prediction_interval(calibration, design, options, 0.8)
    assert why_not is None
    if solver == "batch":  # each fold solved alone (the library solves them together)
        fold_force = np.array(
            [solve_batch(f, [design], options).max_force[0] for f in calibration.folds]
        )
        tolerance = 1e-12
    else:  # the reference solver (DOP853 at rtol 1e-10) against the batch's RK4
        fold_force = np.array(
            [solve(f, design, options).max_force for f in calibration.folds]
        )
        tolerance = 1e-4
    low, high = _cv_plus_by_hand(calibration, fold_force, 0.8)
    assert interval["max_force"][0] == pytest.approx(low, rel=tolerance)
    assert interval["max_force"][1] == pytest.approx(high, rel=tolerance)
    central = solve_batch(shipped_pair, [design], options).max_force[0]
    assert interval["max_force"][0] < central < interval["max_force"][1]
    assert set(interval) == {"max_force", "filling_time", "peak_time"}


def test_no_interval_where_the_residuals_do_not_apply(shipped_pair, usaf44):
    design = usaf44.replace(filling_time=None)
    calibration = Calibration.from_table(shipped_pair)
    none, why = prediction_interval(None, design)
    assert none is None and "--intervals" in why
    none, why = prediction_interval(calibration, design, filling_time="measured")
    assert none is None and "t_f from continuity" in why
    none, why = prediction_interval(calibration, design, lines=True)
    assert none is None and "single-body" in why
    # 30 groups cannot give a 99 % interval: ranks beyond the residuals
    few = Calibration(
        calibration.mode,
        calibration.method,
        calibration.by,
        calibration.folds,
        calibration.fold_of[:5],
        {q: v[:5] for q, v in calibration.residuals.items()},
        calibration.test_ids[:5],
    )
    none, why = prediction_interval(few, design, level=0.9)
    assert none is None and "too few" in why


def test_band_histories_solve_the_four_edge_pairs(shipped_pair, usaf44):
    design = usaf44.replace(filling_time=None)
    assert band_histories(shipped_pair, design) is None  # the fit table has no band
    a, phi = shipped_pair.area_ratio, shipped_pair.inflow_ratio
    low_a = np.minimum(a, np.clip(a * 0.97, None, 1.0))
    low_a[-1] = 1.0
    band = FunctionBand(low_a, a, 0.95 * phi, 1.05 * phi, "test band")
    runs = band_histories(shipped_pair.replace(band=band), design)
    assert len(runs) == 4
    # in the documented order: (a_low, phi_low), (a_low, phi_high), (a_high, ...)
    for run, (area, inflow) in zip(
        runs,
        [(low_a, 0.95 * phi), (low_a, 1.05 * phi), (a, 0.95 * phi), (a, 1.05 * phi)],
        strict=True,
    ):
        own = solve(shipped_pair.replace(area_ratio=area, inflow_ratio=inflow), design)
        np.testing.assert_array_equal(
            run["force"].to_numpy(), own.history["force"].to_numpy()
        )
    # the central pair's with a(T) high is the band's (a_high, phi_high) edge at phi x 1
    central = solve(shipped_pair, design).max_force
    peaks = [run["force"].max() for run in runs]
    assert min(peaks) < central < max(peaks)


def test_the_history_interval_peaks_at_the_f_max_interval(shipped_pair, usaf44):
    design = usaf44.replace(filling_time=None)
    calibration = Calibration.from_table(shipped_pair)
    interval, _ = prediction_interval(calibration, design, None, 0.9)
    band = history_interval(calibration, design, None, 0.9)
    low, high = interval["max_force"]
    # pointwise CV+ over the fold histories: at the peak it is the F_max interval
    # (CV+ of each fold's F_max); the 400 times of the band miss the exact peak by
    # less than 0.1 %
    assert np.nanmax(band["high"]) == pytest.approx(high, rel=2e-3)
    assert np.nanmax(band["low"]) == pytest.approx(low, rel=2e-3)
    assert np.all(band["low"][1:] <= band["high"][1:])
    central = solve(shipped_pair, design)
    inside = np.interp(band["t"], central.history["t"], central.history["force"])
    between = (band["low"] <= inside * (1 + 1e-9)) & (inside <= band["high"] * (1 + 1e-9))
    assert between[band["t"] < central.filling_time].mean() > 0.95


def test_predict_plot_shades_the_interval_and_marks_the_classic_methods(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from parashock.cli import main

    figure = tmp_path / "p.svg"
    args = ["predict", "--nominal-diameter", "28 ft", "--suspended-weight", "439 lbf"]
    args += ["--snatch-velocity", "225 ft/s", "--altitude", "6075 ft"]
    assert main([*args, "--plot", str(figure)]) == 0
    text = figure.read_text()
    assert "90% prediction interval" in text
    assert "Pflanz: F_max 3518 lbf" in text and "Knacke: F_max 5980 lbf" in text
