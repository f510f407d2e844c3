"""The ``fit`` method: the unique pair fitted to every test's force history.

Beyond the paper: the functions the forward mode uses are fitted to the force
histories (and peaks) of all tests with the batch forward solver, regularised
(smoothness, and closeness to the mean), starting from the mean. Continuity mode
uses phi(T) alone: it is fitted as a positive spline. Prescribed-area mode uses a(T)
in full, fitted as a smooth monotone spline, and phi(T) only through each test's
filling time: phi keeps the mean's shape with a fitted level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import least_squares, lsq_linear

from parashock.blasthreads import one_blas_thread
from parashock.exceptions import FitError
from parashock.forward.batch import solve_pairs
from parashock.functions import InputFunctions
from parashock.progress import progress_bar

__all__ = [
    "ForceTargets",
    "force_misfit",
    "fit_pair",
    "FAILED_CASE_DEVIATION",
    "DEFAULT_SMOOTHNESS",
    "DEFAULT_CLOSENESS",
    "INFLOW_LEVEL_RAMP",
    "pair_parametrisation",
    "ForwardDifferenceProblem",
]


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


def pair_parametrisation(grid, intervals: int, fit_area: bool, mean_area, mean_inflow):
    """The ``fit`` method's parametrisation of one pair, starting from a mean pair.

    The same smooth positive functions of parameters as the unreefed ``fit``
    (:func:`fit_pair`): with ``fit_area`` (prescribed-area mode) a smooth monotone
    a(T) from a(0) = mean a(0) to 1 and phi the mean's shape with a fitted level;
    without (continuity mode) phi = exp(B-spline) with phi(0) = 1 and the mean a(T).

    Parameters
    ----------
    grid : numpy.ndarray
        The table's grid of T. [-]
    intervals : int
        Knot intervals of the cubic B-spline. [-]
    fit_area : bool
        Whether a(T) is fitted (prescribed-area mode).
    mean_area, mean_inflow : numpy.ndarray
        The mean pair on the grid, the start of the fit. [-]

    Returns
    -------
    object
        With ``functions(params) -> (area, inflow)`` on the grid, ``initial()`` (the
        parameters closest to the mean pair), ``roughness(params)`` (second
        differences), and the attributes ``grid``, ``fit_area``, ``mean_area``,
        ``mean_inflow`` and ``n_free``.
    """
    return _Parametrisation(grid, intervals, fit_area, mean_area, mean_inflow)


class ForwardDifferenceProblem:
    """A least-squares problem whose Jacobian is by forward differences, in one batch.

    A subclass gives ``step`` (the difference step in its parameters),
    ``model_residuals(params_list)`` (the model's residuals of many parameter
    vectors, rows, in one batch solve) and ``penalties(p)``, and sets
    ``last_point``, ``last_value`` and ``bar`` to ``None``; :meth:`fun` and
    :meth:`jac` are what ``scipy.optimize.least_squares`` calls. The Jacobian reuses
    the residuals of the point it starts from when the optimiser has just
    evaluated them there.
    """

    def minimise(self, p0, max_iterations, progress, desc, failure):
        """``least_squares`` (trf, x_scale "jac") from p0, with a progress bar.

        Returns ``(result, start)``: the optimiser's result and the residuals at p0.
        A failure of the optimiser, or a non-finite result, is a :class:`FitError`
        saying ``failure`` and why.
        """
        # least_squares takes the Jacobian once an iteration, at the accepted point:
        # the bar moves there and shows that point's cost
        bar = progress_bar(progress, total=max_iterations, desc=desc, unit="it")
        self.bar = bar
        try:
            start = self.fun(p0).copy()
            bar.set_postfix(cost=f"{0.5 * float(start @ start):.4g}")
            try:
                result = least_squares(
                    self.fun,
                    p0,
                    jac=self.jac,
                    method="trf",
                    max_nfev=max_iterations,
                    x_scale="jac",
                    xtol=1e-6,
                    ftol=1e-3,  # stop below 0.1 % of cost decrease per step
                )
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise FitError(f"{failure}: {exc}") from None
            # the optimiser stops when it has converged, mostly before the cap: the
            # bar ends at the iterations it took, not at "5/40"
            bar.total = bar.n
            bar.set_postfix(
                cost=f"{result.cost:.4g}",
                stop="converged" if result.status > 0 else "at max_iterations",
            )
        finally:
            bar.close()
            self.bar = None
        if not np.all(np.isfinite(result.x)):
            raise FitError(f"{failure}: {result.message}")
        return result, start

    @staticmethod
    def details(result, start, settings) -> dict:
        """The optimiser's account of a :meth:`minimise` run, for a result's details.

        Costs at the start and the end, evaluations, iterations, status, message,
        the parameters and the penalties' weights.
        """
        return {
            "cost_start": float(0.5 * np.sum(start**2)),
            "cost_end": float(result.cost),
            "evaluations": int(result.nfev),
            "iterations": int(result.njev),
            "status": int(result.status),
            "message": str(result.message),
            "parameters": result.x.tolist(),
            "smoothness": settings["smoothness"],
            "closeness": settings["closeness"],
        }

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
        if self.bar is not None:  # an iteration of the optimiser: one Jacobian
            self.bar.set_postfix(cost=f"{0.5 * float(base @ base):.4g}", refresh=False)
            self.bar.update(1)
        return np.array(columns).T


class _FitProblem(ForwardDifferenceProblem):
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
        batch = solve_pairs(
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


@one_blas_thread
def fit_pair(mean_area, mean_inflow, records, grid, options, settings):
    """The ``fit`` pair in ``options.mode``: least squares over all force histories."""
    targets = ForceTargets.from_records(records)
    fit_area = options.mode == "prescribed_area"
    param = _Parametrisation(grid, settings["intervals"], fit_area, mean_area, mean_inflow)
    problem = _FitProblem(param, targets, options, settings)
    p0 = param.initial()
    result, start = problem.minimise(
        p0,
        settings["max_iterations"],
        settings["progress"],
        "fit",
        "fit of the unique functions failed",
    )
    area, inflow = param.functions(result.x)
    start_area, start_inflow = param.functions(p0)
    details = {
        "start_area": start_area,
        "start_inflow": start_inflow,
        **problem.details(result, start, settings),
        "intervals": settings["intervals"],
    }
    return area, inflow, details
