"""Averaging many tests into near-unique area and inflow functions (paper Section V).

Every test's own pair a(T), phi(T) (from :func:`parashock.extraction.extract`) is put
on one grid of T, and one pair is derived from them:

- ``mean`` and ``median``: pointwise, with the spread of the tests (std, min, max);
- ``select``: the paper's way: among the tests' own pairs and the mean pair, the one
  whose forward predictions give the least RMS deviation of F_max over all tests;
- ``fit``: beyond the paper: the functions the forward mode uses fitted to the force
  histories (and peaks) of all tests with the batch forward solver, regularised
  (smoothness, and closeness to the mean), starting from the mean. Continuity mode
  uses phi(T) alone: it is fitted as a positive spline. Prescribed-area mode uses
  a(T) in full, fitted as a smooth monotone spline, and phi(T) only through each
  test's filling time: phi keeps the mean's shape with a fitted level.

Each method returns a :class:`DerivedFunctions` with the pair, the spread of the
tests and the provenance.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.interpolate import BSpline
from scipy.optimize import least_squares, lsq_linear

from parashock.exceptions import FitError, OptionsError, ParashockError
from parashock.extraction import DEFAULT_GRID, ExtractionResult
from parashock.forward.batch import solve_batch
from parashock.functions import InputFunctions
from parashock.options import ModelOptions

__all__ = [
    "METHODS",
    "DerivedFunctions",
    "derive",
    "spread",
    "force_misfit",
    "ForceTargets",
]

METHODS = ("mean", "median", "select", "fit")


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


def _solve_pairs(pairs, conditions, options, **kwargs):
    """Every pair against every case, in one batch (pair-major order)."""
    conditions = list(conditions)
    functions = [f for f in pairs for _ in conditions]
    return solve_batch(
        functions, conditions * len(pairs), options, errors="report", **kwargs
    )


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


def _pair(grid, area, inflow, extra, metadata) -> InputFunctions:
    area = np.array(area, dtype=float)
    area[-1] = 1.0
    return InputFunctions(grid, area, inflow, extra=extra, metadata=metadata)


# --------------------------------------------------------------- force targets


@dataclass
class ForceTargets:
    """Measured force histories of the tests, on fixed comparison times.

    Attributes
    ----------
    conditions : list of Conditions
        The tests' conditions, without their filling time (t_f is predicted).
    times : numpy.ndarray
        Comparison times per test, shape (n, m): 0 to 1.4 t_f (measured). [s]
    force : numpy.ndarray
        Measured force at those times (mean of the samples in each bin). [N]
    max_force : numpy.ndarray
        Measured F_max per test. [N]
    """

    test_ids: list[str]
    conditions: list
    times: np.ndarray
    force: np.ndarray
    max_force: np.ndarray

    @classmethod
    def from_records(cls, records, points: int = 60, span: float = 1.4) -> ForceTargets:
        """Bin each record's force onto ``points`` times from 0 to ``span`` t_f."""
        times, forces, peaks, conditions, ids = [], [], [], [], []
        for record in records:
            t, f = record.force_trace()
            tf = record.conditions.filling_time
            edges = np.linspace(0, min(span * tf, t[-1]), points + 1)
            which = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, points - 1)
            inside = t <= edges[-1]
            sums = np.bincount(which[inside], f[inside], minlength=points)
            counts = np.bincount(which[inside], minlength=points)
            centres = 0.5 * (edges[:-1] + edges[1:])
            with np.errstate(invalid="ignore"):
                binned = sums / counts
            binned = np.where(counts > 0, binned, np.interp(centres, t, f))
            times.append(centres)
            forces.append(binned)
            peaks.append(record.max_force)
            conditions.append(record.conditions.replace(filling_time=None))
            ids.append(record.test_id)
        return cls(ids, conditions, np.array(times), np.array(forces), np.array(peaks))


def force_misfit(batch, targets: ForceTargets, index=None) -> tuple[np.ndarray, np.ndarray]:
    """Normalised force-history and F_max residuals of batch predictions.

    Parameters
    ----------
    batch : BatchResult
        Predictions (with histories) of the cases ``index`` of the targets.
    targets : ForceTargets
    index : array_like of int, optional
        Target row of each batch case (default: one each, in order).

    Returns
    -------
    tuple of numpy.ndarray
        ``(history, peak)``: history residuals (F_pred - F_meas)/F_max,meas/sqrt(m),
        shape (n, m), and F_max residuals F_max,pred/F_max,meas - 1, shape (n,).
    """
    n = len(batch)
    index = np.arange(n) if index is None else np.asarray(index)
    times = targets.times[index]
    m = times.shape[1]
    predicted = np.full_like(times, np.nan)
    for i in range(n):
        t = batch.histories["t"][i]
        f = batch.histories["force"][i]
        ok = np.isfinite(t) & np.isfinite(f)
        if ok.any():  # failed cases stay NaN
            predicted[i] = np.interp(times[i], t[ok], f[ok])
    scale = targets.max_force[index][:, None]
    history = (predicted - targets.force[index]) / scale / np.sqrt(m)
    peak = batch.max_force / targets.max_force[index] - 1.0
    return history, peak


# ------------------------------------------------------------------ fit method


FAILED_CASE_DEVIATION = 1.0
"""The F_max deviation a failed prediction counts as in ``select`` and ``fit``: a
100 % miss (as if F_max were 0 or twice the measured), the worst a usable pair shows;
a pair that fails a test must not score better than one that misses it. [-]"""

DEFAULT_SMOOTHNESS = 0.3
"""``fit``: weight of the roughness penalty (second differences of the spline
parameters) beside the force residuals, which are normalised by each test's F_max;
a hand-chosen balance (not tuned by cross-validation) that keeps the fitted pair free
of wiggles between the knots. [-]"""

DEFAULT_CLOSENESS = 0.3
"""``fit``: weight of the pull of log(phi) (and log(a)) towards the tests' mean, per
grid point; it ties the fit to the measured functions where the force histories
say little about them. [-]"""

INFLOW_LEVEL_RAMP = 0.15
"""``fit`` in prescribed-area mode: T over which the fitted inflow level is ramped
in from phi(0) = 1 (the T_b of the extraction's blend), so that the pair keeps the
physical initial value phi(0) = 1 of every extraction. [-]"""


class _Parametrisation:
    """The functions a forward mode uses, as smooth positive functions of parameters.

    ``continuity`` mode uses phi(T) alone: phi = exp(B-spline(parameters)), with the
    first coefficient fixed at 0 so that phi(0) = 1 (the physical initial value
    every extraction is blended to). ``prescribed_area`` mode uses a(T) in full and
    phi(T) only through the filling time (the continuity integral):
    a(T) = a0 + (1 - a0) B(T)/B(1), B a cubic B-spline whose coefficients are a
    cumulative sum of 0 and exp(parameters), so that a is non-decreasing and starts
    at the tests' mean a0 = a(0); phi keeps the mean's shape with a fitted level,
    phi = phi_mean exp(c w(T)), w rising smoothly from 0 at T = 0 to 1 at
    :data:`INFLOW_LEVEL_RAMP`, which is what the integral determines (a free shape
    would trade phi early against phi late without physical meaning).
    """

    def __init__(self, grid, intervals: int, fit_area: bool, mean_area, mean_inflow):
        self.grid = grid
        inner = np.linspace(0, 1, intervals + 1)
        knots = np.concatenate([[0.0] * 3, inner, [1.0] * 3])
        self.n_coef = len(knots) - 4
        self.basis = BSpline.design_matrix(grid, knots, 3).toarray()
        self.fit_area = fit_area
        self.mean_area = mean_area
        self.initial_area = float(mean_area[0])
        self.mean_inflow = mean_inflow
        s = np.clip(grid / INFLOW_LEVEL_RAMP, 0.0, 1.0)
        self.level_weight = s * s * (3 - 2 * s)
        # free spline coefficients: all but the first (fixed by a(0) or phi(0) = 1)
        self.n_free = self.n_coef - 1

    def functions(self, params):
        """(a, phi) on the grid for the parameters (continuity: a is the mean's)."""
        if not self.fit_area:
            return self.mean_area, np.exp(self.basis[:, 1:] @ params)
        coef = np.concatenate([[0.0], np.cumsum(np.exp(params[: self.n_free]))])
        raw = self.basis @ coef
        a0 = self.initial_area
        area = a0 + (1.0 - a0) * raw / raw[-1]
        return area, self.mean_inflow * np.exp(params[self.n_free] * self.level_weight)

    def initial(self):
        """Parameters whose functions are closest to the mean pair in least squares."""
        area, inflow = self.mean_area, self.mean_inflow
        if not self.fit_area:
            log_phi = np.log(np.maximum(inflow, 1e-3))
            return np.linalg.lstsq(self.basis[:, 1:], log_phi, rcond=None)[0]
        # the monotone least-squares fit of B = (a - a0)/(1 - a0): non-negative
        # increments of the coefficients (bounded linear least squares), floored
        # for their logarithm
        a0 = self.initial_area
        target = (area - a0) / (1.0 - a0)
        cumulative = np.tril(np.ones((self.n_coef, self.n_coef)))[:, 1:]
        solution = lsq_linear(self.basis @ cumulative, target, bounds=(0.0, np.inf))
        increments = np.maximum(solution.x, 1e-6 * target.max())
        return np.concatenate([np.log(increments), [0.0]])

    def roughness(self, params):
        """Second differences of the spline parameters (smoothness penalty)."""
        return np.diff(params[: self.n_free], 2)


class _FitProblem:
    """The least-squares problem of the ``fit`` method: residuals and Jacobian.

    Residuals: the normalised force-history and F_max misfit of every test
    (:func:`force_misfit`), then the penalties (roughness, closeness to the mean).
    The Jacobian is by forward differences, all perturbed parameter vectors solved
    in one batch; it reuses the residuals of the point it starts from when the
    optimiser has just evaluated them there.
    """

    step = 1e-4
    """Forward-difference step in the (logarithmic) parameters. [-]"""

    def __init__(self, param, targets, options, settings):
        self.param = param
        self.targets = targets
        self.log_mean_inflow = np.log(np.maximum(param.mean_inflow, 1e-3))
        self.options = options
        self.smoothness = settings["smoothness"]
        self.closeness = settings["closeness"]
        self.steps_per_interval = settings["steps_per_interval"]
        self.last_point = None
        self.last_value = None
        self.bar = None

    def pairs_of(self, params_list) -> list[InputFunctions]:
        """The function pairs of several parameter vectors."""
        out = []
        for p in params_list:
            area, inflow = self.param.functions(p)
            out.append(InputFunctions(self.param.grid, np.maximum(area, 1e-6), inflow))
        return out

    def model_residuals(self, params_list) -> np.ndarray:
        """Force residuals of many parameter vectors (rows), in one batch."""
        pairs = self.pairs_of(params_list)
        targets = self.targets
        batch = _solve_pairs(
            pairs,
            targets.conditions,
            self.options,
            steps_per_interval=self.steps_per_interval,
        )
        index = np.tile(np.arange(len(targets.conditions)), len(pairs))
        history, peak = force_misfit(batch, targets, index)
        failed = ~np.isfinite(peak)
        # a failed case misses by F_max at every comparison time
        history[failed] = FAILED_CASE_DEVIATION / np.sqrt(history.shape[1])
        peak[failed] = FAILED_CASE_DEVIATION
        return np.concatenate(
            [history.reshape(len(pairs), -1), peak.reshape(len(pairs), -1)], axis=1
        )

    def penalties(self, p) -> np.ndarray:
        """Roughness of the parameters and closeness of log phi (and log a) to the mean."""
        param, size = self.param, np.sqrt(self.param.grid.size)
        area, inflow = param.functions(p)
        near = self.closeness * (np.log(inflow) - self.log_mean_inflow) / size
        parts = [self.smoothness * param.roughness(p), near]
        if param.fit_area:
            # relative closeness: the small early areas matter as much as the large
            parts.append(self.closeness * np.log(area / param.mean_area) / size)
        return np.concatenate(parts)

    def fun(self, p) -> np.ndarray:
        """All residuals at p (the last point's are kept: the optimiser asks twice)."""
        if self.last_point is not None and np.array_equal(self.last_point, p):
            return self.last_value
        self.last_point = p.copy()
        self.last_value = np.concatenate([self.model_residuals([p])[0], self.penalties(p)])
        return self.last_value

    def jac(self, p) -> np.ndarray:
        """Forward-difference Jacobian at p."""
        h = self.step
        steps = [p + h * np.eye(p.size)[k] for k in range(p.size)]
        if self.last_point is not None and np.array_equal(self.last_point, p):
            base, res = self.last_value, self.model_residuals(steps)
        else:
            res = self.model_residuals([p, *steps])
            base, res = np.concatenate([res[0], self.penalties(p)]), res[1:]
        columns = [
            (np.concatenate([res[k], self.penalties(steps[k])]) - base) / h
            for k in range(p.size)
        ]
        if self.bar is not None:
            self.bar.update(1)
        return np.array(columns).T


def _fit(mean_area, mean_inflow, records, grid, options, settings):
    """The ``fit`` pair in ``options.mode``: least squares over all force histories."""
    targets = ForceTargets.from_records(records)
    fit_area = options.mode == "prescribed_area"
    param = _Parametrisation(grid, settings["intervals"], fit_area, mean_area, mean_inflow)
    problem = _FitProblem(param, targets, options, settings)
    p0 = param.initial()
    max_iterations = settings["max_iterations"]
    if settings["progress"]:
        from tqdm.auto import tqdm

        problem.bar = tqdm(total=max_iterations, desc="fit", unit="it")
    start = problem.fun(p0)
    try:
        result = least_squares(
            problem.fun,
            p0,
            jac=problem.jac,
            method="trf",
            max_nfev=max_iterations,
            x_scale="jac",
            xtol=1e-6,
            ftol=1e-3,  # stop below 0.1 % of cost decrease per step
        )
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise FitError(f"fit of the unique functions failed: {exc}") from None
    finally:
        if problem.bar is not None:
            # the optimiser stops when it has converged, mostly before the cap: the
            # bar ends at the iterations it took, not at "5/40"
            problem.bar.total = problem.bar.n
            problem.bar.set_postfix_str(
                "converged" if problem.bar.n < max_iterations else ""
            )
            problem.bar.close()
    if not np.all(np.isfinite(result.x)):
        raise FitError(f"fit of the unique functions failed: {result.message}")
    area, inflow = param.functions(result.x)
    start_area, start_inflow = param.functions(p0)
    details = {
        "start_area": start_area,
        "start_inflow": start_inflow,
        "cost_start": float(0.5 * np.sum(start**2)),
        "cost_end": float(result.cost),
        "evaluations": int(result.nfev),
        "status": int(result.status),
        "message": str(result.message),
        "parameters": result.x.tolist(),
        "smoothness": settings["smoothness"],
        "closeness": settings["closeness"],
        "intervals": settings["intervals"],
    }
    return area, inflow, details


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
    progress: bool = False,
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
        ``fit``: most Jacobian evaluations.
    steps_per_interval : int, optional
        ``fit``: batch-solver steps per table interval while fitting.
    progress : bool, optional
        Progress bars.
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
    extractions = list(extractions)
    if not extractions:
        raise ParashockError(
            "expected at least one extracted test to derive functions from"
        )
    grid = DEFAULT_GRID if grid is None else np.asarray(grid, dtype=float)
    options = options or ModelOptions()
    records = list(records) if records is not None else [e.record for e in extractions]
    tests = [e.test_id for e in extractions]
    area, inflow = _stack(extractions, grid)
    extra = _spread(area, inflow)
    band = None
    if method in BAND_METHODS and bands and len(extractions) > 1:
        band = _group_bootstrap(area, inflow, [e.record for e in extractions], method)
        extra = pd.concat([extra, band[0]], axis=1)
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
    from parashock import __version__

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
    if band is not None:
        metadata["bands"] = band[1]
    pair = _pair(grid, pair_area, pair_inflow, extra, metadata)
    return DerivedFunctions(pair, method, mode, tests, details)


BAND_METHODS = ("mean", "median")
"""Methods whose pair gets a bootstrap band (a resample costs a mean or a median)."""

BAND_LEVEL = 0.9
BAND_RESAMPLES = 400
BAND_SEED = 2026


def _group_bootstrap(area, inflow, records, method):
    """The pair's pointwise band from resampling whole groups of test conditions.

    Each of :data:`BAND_RESAMPLES` resamples draws as many condition groups as
    there are, with replacement (repeats of a test stay together, as in the
    grouped leave-out), and takes the mean or median of their tests; the band is
    the central :data:`BAND_LEVEL` of the resampled pairs at each T.

    Returns
    -------
    tuple
        ``(columns, description)``.
    """
    from parashock.intervals import condition_groups

    groups = condition_groups(records)
    count = int(groups.max()) + 1
    members = [np.flatnonzero(groups == k) for k in range(count)]
    statistic = np.mean if method == "mean" else np.median
    rng = np.random.default_rng(BAND_SEED)
    draws = rng.integers(0, count, size=(BAND_RESAMPLES, count))
    rep_area = np.empty((BAND_RESAMPLES, area.shape[1]))
    rep_inflow = np.empty_like(rep_area)
    for b, row in enumerate(draws):
        chosen = np.concatenate([members[k] for k in row])
        rep_area[b] = statistic(area[chosen], axis=0)
        rep_inflow[b] = statistic(inflow[chosen], axis=0)
    tail = 100 * (1 - BAND_LEVEL) / 2
    columns = pd.DataFrame(
        {
            "area_ratio_low": np.percentile(rep_area, tail, axis=0),
            "area_ratio_high": np.percentile(rep_area, 100 - tail, axis=0),
            "inflow_ratio_low": np.percentile(rep_inflow, tail, axis=0),
            "inflow_ratio_high": np.percentile(rep_inflow, 100 - tail, axis=0),
        }
    )
    description = (
        f"{BAND_LEVEL:.0%} bootstrap band over {count} condition groups "
        f"({BAND_RESAMPLES} resamples, seed {BAND_SEED})"
    )
    return columns, description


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
    """The pair fitted to all force histories (see :class:`_FitProblem`)."""
    return _fit(area.mean(axis=0), inflow.mean(axis=0), records, grid, options, settings)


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
    batch = _solve_pairs(pairs, conditions, options, histories=False)
    deviation = batch.max_force.reshape(len(pairs), len(conditions)) / peaks - 1
    deviation = np.where(np.isfinite(deviation), deviation, FAILED_CASE_DEVIATION)
    return np.sqrt(np.mean(deviation**2, axis=1))
