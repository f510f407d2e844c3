"""The ``fit`` method per stage kind: the reefed and final pairs fitted to stage peaks.

Reefed records (issue 27) are fitted as unreefed ones are
(:mod:`parashock.averaging.fit`), with the staged batch solver in the residuals:
the ``reefed`` pair and the ``final`` pair, each in the unreefed fit's
parametrisation (:func:`~parashock.averaging.fit.pair_parametrisation`: in
prescribed-area mode a smooth monotone a(T) and phi the mean's shape with a fitted
level, in continuity mode phi(T) as a positive spline), start from the mean pairs
of their kind and are fitted together by least squares to every measured stage
peak of the reefed records:

- residuals: each stage peak's F_max,j,pred / F_max,j,meas - 1 (a failed case, or a
  stage it did not reach, counts as
  :data:`~parashock.averaging.fit.FAILED_CASE_DEVIATION`), then each pair's
  penalties (the unreefed fit's: roughness of its spline parameters, closeness of
  log phi, and log a, to the kind's mean pair);
- every prediction is :func:`~parashock.forward.staged_batch.solve_staged_batch`
  with each t_f,j from continuity, the ``reefed`` pair for every reefed stage and
  the ``final`` pair for the last (restarted at each stage's start area); the
  Jacobian is by forward differences, all perturbed parameter vectors of both
  pairs and every record in one batch call.

The staged batch keeps no force histories: the fit is to the stage peaks only (the
unreefed fit adds each test's force history). The fitted pairs are the in-sample
best of their parametrisation near the mean pairs; the first reefed stage's peak,
where the truth of the shipped reefed dataset has a snatch force the single-body
model lacks, pulls the ``reefed`` pair as far as the closeness penalty lets it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from parashock.averaging.fit import (
    FAILED_CASE_DEVIATION,
    ForwardDifferenceProblem,
    pair_parametrisation,
)
from parashock.exceptions import FitError
from parashock.forward.staged_batch import solve_staged_batch
from parashock.functions import STAGE_KINDS, InputFunctions

__all__ = ["StagePeakTargets", "stage_peak_misfit", "fit_stage_kinds"]


@dataclass
class StagePeakTargets:
    """The measured stage peaks of reefed records, what the staged fit compares.

    Attributes
    ----------
    test_ids : list of str
    conditions : list of Conditions
        Each record's conditions, without filling times (each t_f,j is predicted).
    peaks : list of numpy.ndarray
        Each record's measured peak of every stage, NaN where not measured. [N]
    """

    test_ids: list
    conditions: list
    peaks: list

    @property
    def rows(self) -> list[tuple[int, int]]:
        """``(record, stage)`` of every measured stage peak, in record order."""
        return [
            (i, j)
            for i, peaks in enumerate(self.peaks)
            for j in range(peaks.size)
            if np.isfinite(peaks[j])
        ]


def stage_peak_misfit(cases, targets: StagePeakTargets) -> np.ndarray:
    """F_max,j,pred / F_max,j,meas - 1 of every measured stage peak. [-]

    Parameters
    ----------
    cases : sequence of StagedCase
        The staged batch's predictions of the targets' records, in order.
    targets : StagePeakTargets

    Returns
    -------
    numpy.ndarray
        One deviation a row of :attr:`StagePeakTargets.rows`;
        :data:`~parashock.averaging.fit.FAILED_CASE_DEVIATION` where the case
        failed or lacks the stage.
    """
    out = []
    for i, j in targets.rows:
        case = cases[i]
        if case.failed or j >= len(case.stages):
            out.append(FAILED_CASE_DEVIATION)
            continue
        deviation = case.stages[j].max_force / targets.peaks[i][j] - 1.0
        out.append(deviation if np.isfinite(deviation) else FAILED_CASE_DEVIATION)
    return np.array(out, dtype=float)


class _StagedFitProblem(ForwardDifferenceProblem):
    """Residuals and forward-difference Jacobian of the staged fit (module notes)."""

    step = 1e-4
    """Forward-difference step in the (logarithmic) parameters. [-]"""

    def __init__(self, params: dict, targets, options, settings):
        self.params = params
        self.sizes = [params[kind].n_free + int(params[kind].fit_area) for kind in params]
        self.targets = targets
        self.options = options
        self.smoothness = settings["smoothness"]
        self.closeness = settings["closeness"]
        self.steps_per_interval = settings["steps_per_interval"]
        self.log_mean_inflow = {
            kind: np.log(np.maximum(param.mean_inflow, 1e-3))
            for kind, param in params.items()
        }
        self.last_point = None
        self.last_value = None
        self.bar = None

    def split(self, p) -> dict:
        """Each kind's parameters from the stacked vector."""
        bounds = np.cumsum([0, *self.sizes])
        return {kind: p[bounds[k] : bounds[k + 1]] for k, kind in enumerate(self.params)}

    def pairs_of(self, p) -> dict[str, InputFunctions]:
        """The kinds' pairs of a stacked parameter vector."""
        out = {}
        for kind, q in self.split(p).items():
            param = self.params[kind]
            area, inflow = param.functions(q)
            out[kind] = InputFunctions(param.grid, np.maximum(area, 1e-6), inflow)
        return out

    def model_residuals(self, params_list) -> np.ndarray:
        """Stage-peak residuals of many parameter vectors (rows), in one batch."""
        targets = self.targets
        entries, conditions = [], []
        for p in params_list:
            pairs = self.pairs_of(p)
            for c in targets.conditions:
                count = c.stage_count
                entries.append([pairs["reefed"]] * (count - 1) + [pairs["final"]])
                conditions.append(c)
        cases = solve_staged_batch(
            entries,
            conditions,
            self.options,
            errors="report",
            steps_per_interval=self.steps_per_interval,
        )
        n = len(targets.conditions)
        return np.array(
            [
                stage_peak_misfit(cases[k * n : (k + 1) * n], targets)
                for k in range(len(params_list))
            ]
        )

    def penalties(self, p) -> np.ndarray:
        """Each pair's roughness and closeness to its kind's mean (the unreefed fit's)."""
        parts = []
        for kind, q in self.split(p).items():
            param = self.params[kind]
            size = np.sqrt(param.grid.size)
            area, inflow = param.functions(q)
            parts.append(self.smoothness * param.roughness(q))
            near = np.log(inflow) - self.log_mean_inflow[kind]
            parts.append(self.closeness * near / size)
            if param.fit_area:
                parts.append(self.closeness * np.log(area / param.mean_area) / size)
        return np.concatenate(parts)


def fit_stage_kinds(means: dict, targets: StagePeakTargets, options, settings):
    """The ``reefed`` and ``final`` pairs fitted to the stage peaks (module notes).

    Parameters
    ----------
    means : dict of str to InputFunctions
        The mean pair of each stage kind (``reefed``, ``final``), on the table's
        grid: the start of the fit and the pull of its closeness penalty.
    targets : StagePeakTargets
        The reefed records' measured stage peaks.
    options : ModelOptions
        Model options of the predictions, in the fit's forward mode.
    settings : dict
        ``intervals``, ``smoothness``, ``closeness``, ``max_iterations``,
        ``steps_per_interval``, ``progress``: as the unreefed fit's
        (:func:`parashock.averaging.combine.derive`).

    Returns
    -------
    tuple
        ``(pairs, details)``: ``{kind: InputFunctions}`` on the grid, and the
        optimiser's result (``cost_start``, ``cost_end``, ``evaluations``,
        ``iterations``, ``status``, ``message``, ``peaks``, the RMS stage-peak
        deviation [-] at the start and the end: ``rms_start``, ``rms_end``).

    Raises
    ------
    FitError
        The optimiser failed, or there is no measured stage peak to fit.
    """
    if not targets.rows:
        raise FitError("fit per stage kind: expected measured stage peaks, found none")
    fit_area = options.mode == "prescribed_area"
    params = {
        kind: pair_parametrisation(
            means[kind].T,
            settings["intervals"],
            fit_area,
            means[kind].area_ratio,
            means[kind].inflow_ratio,
        )
        for kind in STAGE_KINDS
    }
    problem = _StagedFitProblem(params, targets, options, settings)
    p0 = np.concatenate([params[kind].initial() for kind in STAGE_KINDS])
    result, start = problem.minimise(
        p0,
        settings["max_iterations"],
        settings["progress"],
        "fit (stage kinds)",
        "fit of the stage kinds' pairs failed",
    )
    start_peaks = start[: len(targets.rows)]
    end_peaks = problem.fun(result.x)[: len(targets.rows)]
    details = {
        **problem.details(result, start, settings),
        "peaks": len(targets.rows),
        "rms_start": float(np.sqrt(np.mean(start_peaks**2))),
        "rms_end": float(np.sqrt(np.mean(end_peaks**2))),
        "intervals": settings["intervals"],
    }
    return problem.pairs_of(result.x), details
