"""The mean, median and select methods, and :func:`derive` that runs every method.

The methods are described in :mod:`parashock.averaging`; the fit method is
:mod:`parashock.averaging.fit`. Each returns a :class:`DerivedFunctions` with the
pair, the spread of the tests and the provenance.
"""

from __future__ import annotations

import datetime as _dt
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from parashock.averaging.fit import (
    DEFAULT_CLOSENESS,
    DEFAULT_SMOOTHNESS,
    FAILED_CASE_DEVIATION,
    fit_pair,
)
from parashock.conditions import condition_groups
from parashock.exceptions import DataWarning, OptionsError, ParashockError
from parashock.extraction import DEFAULT_GRID, ExtractionResult
from parashock.extraction.fullopen import with_full_open_areas
from parashock.forward.batch import solve_pairs
from parashock.functions import FunctionBand, InputFunctions
from parashock.options import (
    BAND_LEVEL,
    BAND_SEED,
    GROUP_BOOTSTRAP_RESAMPLES,
    ModelOptions,
)
from parashock.progress import show_progress

__all__ = [
    "METHODS",
    "FEW_TESTS",
    "LEAVE_OUT_GROUPS",
    "DerivedFunctions",
    "derive",
    "spread",
    "inverse_variance_mean",
    "BAND_METHODS",
    "WEIGHTS",
    "VARIANCE_FLOOR",
]

METHODS = ("mean", "median", "select", "fit")

FEW_TESTS = 3
""":func:`derive` warns (:class:`~parashock.exceptions.DataWarning`) when it derives
from fewer tests: one or two tests' pair is theirs, not a unique pair. [-]"""

LEAVE_OUT_GROUPS = 5
"""Fewest groups of test conditions a grouped leave-out calibrates prediction
intervals from (:data:`parashock.intervals.MIN_GROUPS`): with fewer, the residuals
say little about a new design. [-]"""


@dataclass
class DerivedFunctions:
    """A derived pair of input functions and how it was obtained.

    Attributes
    ----------
    functions : InputFunctions
        The pair, with the tests' spread as extra columns (``area_ratio_std``,
        ``inflow_ratio_std``, ``*_min``, ``*_max``) and the provenance as metadata.
    method : str
        ``mean``, ``median``, ``select`` or ``fit``.
    mode : str
        Forward mode used by ``select`` and ``fit``.
    tests : list of str
        The test ids the pair was derived from.
    details : dict
        Method-specific results (``select``: every candidate's RMS deviation;
        ``fit``: the optimiser's result and the misfit before and after).
    """

    functions: InputFunctions
    method: str
    mode: str
    tests: list[str]
    details: dict = field(default_factory=dict)


def _stack(extractions: Sequence[ExtractionResult], grid):
    pairs = [e.functions() for e in extractions]
    area = np.array([f.area(grid) for f in pairs])
    inflow = np.array([f.inflow(grid) for f in pairs])
    return area, inflow


def spread(extractions: Sequence[ExtractionResult], grid=None) -> pd.DataFrame:
    """The tests' spread on the grid: std, min and max of a(T) and phi(T)."""
    grid = DEFAULT_GRID if grid is None else np.asarray(grid, dtype=float)
    return _spread(*_stack(extractions, grid))


def _spread(area, inflow) -> pd.DataFrame:
    """Std, min and max over the tests (rows) of a(T) and phi(T) on a grid."""
    out = {}
    for name, values in (("area_ratio", area), ("inflow_ratio", inflow)):
        if len(values) > 1:
            out[f"{name}_std"] = values.std(axis=0, ddof=1)
        else:
            out[f"{name}_std"] = np.zeros(values.shape[1])
        out[f"{name}_min"] = values.min(axis=0)
        out[f"{name}_max"] = values.max(axis=0)
    out["tests"] = np.full(area.shape[1], float(len(area)))
    return pd.DataFrame(out)


def _pair(grid, area, inflow, extra, metadata, band=None) -> InputFunctions:
    area = np.array(area, dtype=float)
    area[-1] = 1.0
    return InputFunctions(grid, area, inflow, extra=extra, metadata=metadata, band=band)


# -------------------------------------------------------------------- derive


def derive(
    extractions: Sequence[ExtractionResult],
    method: str = "mean",
    *,
    mode: str = "prescribed_area",
    records=None,
    grid=None,
    options: ModelOptions | None = None,
    intervals: int = 7,
    smoothness: float = DEFAULT_SMOOTHNESS,
    closeness: float = DEFAULT_CLOSENESS,
    max_iterations: int = 40,
    steps_per_interval: int = 2,
    progress: bool | str = "auto",
    bands: bool = True,
    weights: str = "equal",
) -> DerivedFunctions:
    """Derive one pair of area and inflow functions from many tests (Section V).

    Parameters
    ----------
    extractions : sequence of ExtractionResult
        Every test's own functions.
    method : {"mean", "median", "select", "fit"}, optional
        How to derive the pair (see the module's description).
    mode : {"prescribed_area", "continuity"}, optional
        Forward mode of ``select`` and ``fit`` (their predictions take t_f from
        continuity).
    records : sequence of TestRecord, optional
        Tests to predict for ``select`` and ``fit`` (default: the extracted
        records).
    grid : array_like, optional
        Grid of T (default 0 to 1 by 0.01).
    options : ModelOptions, optional
        Model options of the forward solver.
    intervals : int, optional
        ``fit``: knot intervals of each fitted function.
    smoothness, closeness : float, optional
        ``fit``: weights of the roughness penalty and of the pull to the mean.
    max_iterations : int, optional
        ``fit``: most evaluations of the residuals (the optimiser's ``max_nfev``; an
        iteration takes one, and one Jacobian).
    steps_per_interval : int, optional
        ``fit``: batch-solver steps per table interval while fitting.
    progress : {"auto", True, False}, optional
        ``fit``: a bar over the optimiser's iterations with the cost (default
        ``"auto"``: when stderr is a terminal or in Jupyter;
        :func:`~parashock.progress.show_progress`). It changes no result.
    bands : bool, optional
        ``mean`` and ``median``: add the pair's 90 % band from a bootstrap over the
        groups of test conditions (:func:`_group_bootstrap`), as the columns
        ``area_ratio_low``, ``area_ratio_high``, ``inflow_ratio_low`` and
        ``inflow_ratio_high``. ``select`` and ``fit`` give none: each resample would
        be a full derivation (a fit takes ~25 s; 200 of them, 80 min).
    weights : {"equal", "inverse-variance"}, optional
        ``mean``: every test alike (default), or each test at each T by the
        inverse of its variance there (:func:`inverse_variance_mean`): the
        extractions must carry their bands (``extract(..., bands=True)``).

    Returns
    -------
    DerivedFunctions

    Warns
    -----
    DataWarning
        Fewer than :data:`FEW_TESTS` tests: the pair is derived, but unique
        functions need many tests, and a grouped leave-out (to check the pair and
        calibrate its intervals) at least :data:`LEAVE_OUT_GROUPS` groups of test
        conditions.

    References
    ----------
    .. [1] H. G. Heinrich and D. P. Saari, "Parachute opening shock calculations
       with experimentally established input functions", Journal of Aircraft
       15(2), 1978, Section V.
    """
    if method not in METHODS:
        raise OptionsError(
            f"method: expected one of {', '.join(METHODS)}, found {method!r}"
        )
    if weights not in WEIGHTS:
        raise OptionsError(
            f"weights: expected one of {', '.join(WEIGHTS)}, found {weights!r}"
        )
    if weights != "equal" and method != "mean":
        raise OptionsError(f"weights: '{weights}' is for the mean, found method {method!r}")
    progress = show_progress(progress)
    extractions = list(extractions)
    if not extractions:
        raise ParashockError(
            "expected at least one extracted test to derive functions from"
        )
    if len(extractions) < FEW_TESTS:
        count = len(extractions)
        warnings.warn(
            f"derived from {count} test{'s' if count > 1 else ''}: unique functions "
            "need many tests over the conditions they are to predict; a grouped "
            "leave-out, to check them and calibrate their prediction intervals, needs "
            f"at least {LEAVE_OUT_GROUPS} groups of test conditions",
            DataWarning,
            stacklevel=2,
        )
    grid = DEFAULT_GRID if grid is None else np.asarray(grid, dtype=float)
    options = options or ModelOptions()
    if records is None:
        records = [e.record for e in extractions]  # the full-open step taken already
    else:  # the caller's: each test's own Sp_max (from its film), as extraction's
        records = with_full_open_areas(records)
    tests = [e.test_id for e in extractions]
    area, inflow = _stack(extractions, grid)
    extra = _spread(area, inflow)
    band = None
    if method in BAND_METHODS and bands and len(extractions) > 1:
        band = _group_bootstrap(area, inflow, [e.record for e in extractions], method)
    settings = {
        "intervals": intervals,
        "smoothness": smoothness,
        "closeness": closeness,
        "max_iterations": max_iterations,
        "steps_per_interval": steps_per_interval,
        "progress": progress,
    }
    if weights == "inverse-variance":
        settings["variances"] = _band_variances(extractions, grid)
    pair_area, pair_inflow, details = _METHODS[method](
        tests, area, inflow, grid, records, options.replace(mode=mode), settings
    )
    from parashock._version import __version__

    metadata = {
        "method": method,
        "mode": mode,
        "tests": ", ".join(tests),
        "parashock_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "options": (
            f"cap={options.cap} apparent_mass={options.apparent_mass} "
            f"initial_phase={options.initial_phase} T_0={options.initial_phase_end:g}"
        ),
    }
    if method == "select":
        metadata["selected"] = details["selected"]
    if weights != "equal":
        metadata["weights"] = weights
    pair = _pair(grid, pair_area, pair_inflow, extra, metadata, band)
    return DerivedFunctions(pair, method, mode, tests, details)


BAND_METHODS = ("mean", "median")
"""Methods whose pair gets a bootstrap band (a resample costs a mean or a median)."""


def _group_bootstrap(area, inflow, records, method):
    """The pair's pointwise band from resampling whole groups of test conditions.

    Each of :data:`~parashock.options.GROUP_BOOTSTRAP_RESAMPLES` resamples draws as
    many condition groups as there are, with replacement (repeats of a test stay
    together, as in the grouped leave-out), and takes the mean or median of their
    tests; the band is the central :data:`~parashock.options.BAND_LEVEL` of the
    resampled pairs at each T.

    Returns
    -------
    FunctionBand
    """
    groups = condition_groups(records)
    count = int(groups.max()) + 1
    members = [np.flatnonzero(groups == k) for k in range(count)]
    statistic = np.mean if method == "mean" else np.median
    rng = np.random.default_rng(BAND_SEED)
    draws = rng.integers(0, count, size=(GROUP_BOOTSTRAP_RESAMPLES, count))
    rep_area = np.empty((GROUP_BOOTSTRAP_RESAMPLES, area.shape[1]))
    rep_inflow = np.empty_like(rep_area)
    for b, row in enumerate(draws):
        chosen = np.concatenate([members[k] for k in row])
        rep_area[b] = statistic(area[chosen], axis=0)
        rep_inflow[b] = statistic(inflow[chosen], axis=0)
    tail = 100 * (1 - BAND_LEVEL) / 2
    return FunctionBand(
        np.percentile(rep_area, tail, axis=0),
        np.percentile(rep_area, 100 - tail, axis=0),
        np.percentile(rep_inflow, tail, axis=0),
        np.percentile(rep_inflow, 100 - tail, axis=0),
        f"{BAND_LEVEL:.0%} bootstrap band over {count} condition groups "
        f"({GROUP_BOOTSTRAP_RESAMPLES} resamples, seed {BAND_SEED})",
    )


WEIGHTS = ("equal", "inverse-variance")
"""How ``mean`` weighs the tests."""

VARIANCE_FLOOR = 1e-6
"""Least variance of a test's value at a T (a band of +-0.0016 at 90 %): a
vanishing band (at T = 0, where phi = 1 by construction) weighs no more than this. [-]"""


def _band_variances(extractions, grid):
    """Each test's variance of a(T) and phi(T) on ``grid``, from its band."""
    from scipy.stats import norm

    area, inflow = [], []
    for e in extractions:
        if "inflow_ratio_low" not in e.table:
            raise OptionsError(
                f"weights: inverse-variance needs every extraction's bands, found none "
                f"for '{e.test_id}' (extract with bands=True)"
            )
        level = e.settings.get("band_level", 0.9)
        z = float(norm.ppf(0.5 + level / 2))
        T = e.table["T"].to_numpy()
        for name, out in (("area_ratio", area), ("inflow_ratio", inflow)):
            half = (e.table[f"{name}_high"] - e.table[f"{name}_low"]).to_numpy() / (2 * z)
            out.append(np.maximum(np.interp(grid, T, half) ** 2, VARIANCE_FLOOR))
    return np.array(area), np.array(inflow)


def inverse_variance_mean(values, variances):
    """Pointwise random-effects mean: weights 1 / (s_i^2 + tau^2).

    ``s_i^2`` is test i's variance at a T (from its band) and tau^2 the variance
    between tests beyond it, estimated at each T by DerSimonian and Laird's moment
    estimator (0 when the tests agree within their bands): the tests' own
    functions differ by more than their noise (each canopy is its own), and
    weights of 1/s_i^2 alone would let the quietest records stand for all.

    Parameters
    ----------
    values, variances : numpy.ndarray
        Shape ``(tests, grid)``.

    Returns
    -------
    numpy.ndarray
        The weighted mean on the grid.

    References
    ----------
    .. [1] R. DerSimonian and N. Laird, "Meta-analysis in clinical trials",
       Controlled Clinical Trials 7, 1986.
    """
    w = 1.0 / variances
    k = values.shape[0]
    fixed = np.sum(w * values, axis=0) / np.sum(w, axis=0)
    q = np.sum(w * (values - fixed) ** 2, axis=0)
    denominator = np.sum(w, axis=0) - np.sum(w**2, axis=0) / np.sum(w, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau2 = np.where(denominator > 0, np.maximum(0.0, (q - (k - 1)) / denominator), 0.0)
    w_star = 1.0 / (variances + tau2)
    return np.sum(w_star * values, axis=0) / np.sum(w_star, axis=0)


def _derive_mean(tests, area, inflow, grid, records, options, settings):
    """Pointwise mean of the tests' functions (or their inverse-variance mean)."""
    if "variances" in settings:
        var_area, var_inflow = settings["variances"]
        mean_area = inverse_variance_mean(area, var_area)
        mean_area[-1] = 1.0  # every test has a(1) = 1
        return mean_area, inverse_variance_mean(inflow, var_inflow), {}
    return area.mean(axis=0), inflow.mean(axis=0), {}


def _derive_median(tests, area, inflow, grid, records, options, settings):
    """Pointwise median of the tests' functions."""
    return np.median(area, axis=0), np.median(inflow, axis=0), {}


def _derive_select(tests, area, inflow, grid, records, options, settings):
    """The paper's way: the candidate pair with the least RMS F_max deviation."""
    candidates = [(t, area[i], inflow[i]) for i, t in enumerate(tests)]
    candidates.append(("mean", area.mean(axis=0), inflow.mean(axis=0)))
    rms = _score_candidates([(a, p) for _, a, p in candidates], grid, records, options)
    best = int(np.argmin(rms))
    details = {
        "selected": candidates[best][0],
        "candidates": {
            name: float(r) for (name, _, _), r in zip(candidates, rms, strict=True)
        },
    }
    return candidates[best][1], candidates[best][2], details


def _derive_fit(tests, area, inflow, grid, records, options, settings):
    """The pair fitted to all force histories (:func:`.fit.fit_pair`)."""
    return fit_pair(
        area.mean(axis=0), inflow.mean(axis=0), records, grid, options, settings
    )


_METHODS = {
    "mean": _derive_mean,
    "median": _derive_median,
    "select": _derive_select,
    "fit": _derive_fit,
}


def _score_candidates(candidates, grid, records, options) -> np.ndarray:
    """RMS F_max deviation of each candidate pair over the records (one batch)."""
    peaks = np.array([r.max_force for r in records])
    conditions = [r.conditions.replace(filling_time=None) for r in records]
    pairs = [_pair(grid, a, p, pd.DataFrame(), {}) for a, p in candidates]
    batch = solve_pairs(pairs, conditions, options, histories=False)
    deviation = batch.max_force.reshape(len(pairs), len(conditions)) / peaks - 1
    deviation = np.where(np.isfinite(deviation), deviation, FAILED_CASE_DEVIATION)
    return np.sqrt(np.mean(deviation**2, axis=1))
