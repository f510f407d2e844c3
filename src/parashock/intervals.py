"""Prediction intervals with a measured coverage, and grouping of tests by conditions.

A design load is signed off with a margin, and the margin must come from how well
the method predicts tests it has not seen. Here:

- :func:`condition_groups` puts the tests of the same conditions (repeats A, B,
  C...) in one group: same D0, weight, snatch velocity and altitude within
  :data:`GROUP_TOLERANCE`, or the same record header key ``group``. Leave-out
  validation leaves a whole group out, so that a repeat of the left-out test never
  sits in the training set.
- :func:`group_folds` derives the pair of functions once per group left out.
- :class:`Calibration` holds those fold pairs with each test's out-of-sample
  residual, ``R_i = |ln(F_i / F[-k(i)](x_i))|`` (``F[-k]`` the prediction of the
  pair derived without group k), and gives intervals by cross-validation+ [1]_
  over the groups, on the log of the force: for a new case x and level
  1 - alpha, with n residuals (:func:`cv_plus_bounds`), exponentiated::

      low  = the floor(alpha (n + 1))-th smallest of  ln F[-k(i)](x) - R_i
      high = the ceil((1 - alpha)(n + 1))-th smallest of  ln F[-k(i)](x) + R_i

  The same for t_f and the peak time. A function table carries its calibration
  (the fold pairs as extra columns, the residuals as a header line), so that
  ``predict`` gives the interval.

References
----------
.. [1] R. F. Barber, E. J. Candes, A. Ramdas and R. J. Tibshirani, "Predictive
   inference with the jackknife+", Annals of Statistics 49(1), 486-507, 2021.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from parashock.exceptions import FunctionTableError, InputError, OptionsError
from parashock.functions import InputFunctions

__all__ = [
    "GROUP_TOLERANCE",
    "MIN_GROUPS",
    "QUANTITIES",
    "Calibration",
    "condition_groups",
    "cv_plus_bounds",
    "check_level",
    "group_folds",
    "calibrate",
    "fold_predictions",
    "left_out_bounds",
]

GROUP_TOLERANCE = 0.01
"""Two tests are of the same conditions when D0, weight, snatch velocity and
altitude (or air density) agree within this relative difference. [-]"""

MIN_GROUPS = 5
"""Fewest groups an interval is calibrated from: with fewer, the residuals say
little about a new design."""

QUANTITIES = ("max_force", "filling_time", "peak_time")
"""What an interval is given for."""

_PREFIX = "fold_"

RESIDUAL_LIMIT = 20.0
"""The largest ``|ln(measured / predicted)|`` a table's residuals may hold (a factor of
5e8): beyond, the table is damaged. [-]"""


def check_level(level: float) -> float:
    """The interval's level, a number in (0, 1)."""
    if not (isinstance(level, int | float) and 0 < level < 1):
        raise OptionsError(f"level: expected a number in (0, 1), found {level!r}")
    return float(level)


def _close(a: float, b: float) -> bool:
    scale = max(abs(a), abs(b))
    return scale == 0 or abs(a - b) <= GROUP_TOLERANCE * scale


def condition_groups(tests: Sequence) -> np.ndarray:
    """The group of each test, numbered 0, 1, ... in order of first appearance.

    Tests with a header key ``group`` are grouped by it; the others by their
    conditions (D0, weight, snatch velocity and altitude, or air density, each
    within :data:`GROUP_TOLERANCE`).
    """
    keys: list[tuple] = []
    out = np.empty(len(tests), dtype=int)
    for i, test in enumerate(tests):
        given = (test.header.get("group") or "").strip()
        c = test.conditions
        place = c.altitude if c.altitude is not None else c.air_density
        values = (c.nominal_diameter, c.suspended_weight, c.snatch_velocity, place)
        for k, key in enumerate(keys):
            if given or key[0]:
                if key[0] == given:
                    out[i] = k
                    break
            elif all(_close(a, b) for a, b in zip(key[1], values, strict=True)):
                out[i] = k
                break
        else:
            keys.append((given, values))
            out[i] = len(keys) - 1
    return out


def cv_plus_bounds(centres: np.ndarray, residuals: np.ndarray, level: float):
    """Cross-validation+ bounds of every case, on the log scale.

    Parameters
    ----------
    centres : numpy.ndarray
        ln of each calibration test's fold prediction for each case, shape
        (n, m): row i is the pair derived without test i's group.
    residuals : numpy.ndarray
        ``R_i = |ln(measured_i / out-of-sample prediction_i)|``, shape (n,); NaN rows
        (no measurement) are left out.
    level : float
        1 - alpha.

    Returns
    -------
    tuple of numpy.ndarray
        ``(low, high)``, shape (m,); -inf/+inf where n is too small for the level.
    """
    alpha = 1.0 - check_level(level)
    centres = np.atleast_2d(np.asarray(centres, dtype=float))
    residuals = np.asarray(residuals, dtype=float)
    keep = np.isfinite(residuals)
    centres, residuals = centres[keep], residuals[keep]
    n = residuals.size
    # the ranks of exact products (0.1 * 20 = 2) must not fall to round-off: 1e-9
    lo_rank = math.floor(alpha * (n + 1) + 1e-9)
    hi_rank = math.ceil((1 - alpha) * (n + 1) - 1e-9)
    m = centres.shape[1]
    low = np.full(m, -np.inf)
    high = np.full(m, np.inf)
    if lo_rank >= 1:
        low = np.sort(centres - residuals[:, None], axis=0)[lo_rank - 1]
    if hi_rank <= n:
        high = np.sort(centres + residuals[:, None], axis=0)[hi_rank - 1]
    return low, high


def group_folds(
    extractions,
    method: str,
    groups: np.ndarray,
    *,
    mode: str,
    options=None,
    progress: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    **derive_options,
) -> list[InputFunctions]:
    """The pair derived without each group in turn (``method`` in ``mode``).

    The folds run in process, or on a Dask cluster (``workers`` local processes,
    or ``scheduler``; :mod:`parashock.cluster`); the pairs are the same either way.
    """
    from functools import partial

    from parashock.cluster import dask_client, run_all

    count = int(groups.max()) + 1
    task = partial(_fold, extractions, method, groups, mode, options, derive_options)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=count, desc=f"folds ({method}, {mode})", unit="fold", leave=False)
    try:
        with dask_client(workers, scheduler) as client:
            return run_all(task, range(count), client, bar)
    finally:
        if bar is not None:
            bar.close()


def _fold(extractions, method, groups, mode, options, derive_options, k) -> InputFunctions:
    """The pair derived without group ``k``."""
    from parashock.averaging import derive

    others = [e for e, g in zip(extractions, groups, strict=True) if g != k]
    return derive(others, method, mode=mode, options=options, **derive_options).functions


def _predict(pairs, conditions, mode, options) -> dict[str, np.ndarray]:
    """Each pair's prediction of each case, shape (pairs, cases), per quantity.

    One batch of every (pair, case) combination: the batch solver's cost per step
    hardly grows with the number of cases.
    """
    from parashock.averaging import _solve_pairs
    from parashock.options import ModelOptions

    options = (options or ModelOptions()).replace(mode=mode)
    conditions = list(conditions)
    batch = _solve_pairs(pairs, conditions, options, histories=False)
    shape = (len(pairs), len(conditions))
    return {
        q: np.asarray(getattr(batch, q), dtype=float).reshape(shape) for q in QUANTITIES
    }


def _measured(tests) -> dict[str, np.ndarray]:
    def value(x):
        return np.nan if x is None else float(x)

    return {
        "max_force": np.array([value(t.max_force) for t in tests]),
        "filling_time": np.array([value(t.conditions.filling_time) for t in tests]),
        "peak_time": np.array([value(t.peak_time) for t in tests]),
    }


@dataclass
class Calibration:
    """Out-of-sample residuals and fold pairs: what a CV+ interval needs.

    Attributes
    ----------
    mode : str
        Forward mode of the predictions.
    method : str
        Averaging method of the pairs.
    by : {"condition", "record"}
        What a fold leaves out.
    folds : list of InputFunctions
        The pair derived without each group.
    fold_of : numpy.ndarray
        Each calibration test's group (index into ``folds``).
    residuals : dict of str to numpy.ndarray
        Per quantity, ``|ln(measured / out-of-sample prediction)|`` of each test (NaN
        where not measured).
    test_ids : list of str
    """

    mode: str
    method: str
    by: str
    folds: list
    fold_of: np.ndarray
    residuals: dict
    test_ids: list

    @property
    def groups(self) -> int:
        """Number of groups (folds)."""
        return len(self.folds)

    def intervals(self, conditions, level: float = 0.9, options=None) -> dict:
        """CV+ intervals of each case, per quantity: ``{q: (low, high)}`` (SI).

        NaN where the calibration holds too few tests for the level (or a fold's
        prediction failed).
        """
        check_level(level)
        predictions = _predict(self.folds, list(conditions), self.mode, options)
        out = {}
        for q in QUANTITIES:
            with np.errstate(divide="ignore", invalid="ignore"):
                centres = np.log(predictions[q][self.fold_of])
            low, high = cv_plus_bounds(centres, self.residuals[q], level)
            # too few tests for the level: no interval (NaN), never [0, inf]
            with np.errstate(over="ignore", invalid="ignore"):
                low = np.where(np.isfinite(low), np.exp(low), np.nan)
                high = np.where(np.isfinite(high), np.exp(high), np.nan)
            out[q] = (low, high)
        return out

    # ------------------------------------------------------------ in a table

    def attach(self, functions: InputFunctions) -> InputFunctions:
        """The table with this calibration in it (extra columns and a header line)."""
        grid = functions.T
        extra = functions.extra.copy() if len(functions.extra.columns) else pd.DataFrame()
        for k, pair in enumerate(self.folds):
            extra[f"{_PREFIX}{k:02d}_area_ratio"] = pair.area(grid)
            extra[f"{_PREFIX}{k:02d}_inflow_ratio"] = pair.inflow(grid)
        record = {
            "scheme": "cv+",
            "mode": self.mode,
            "method": self.method,
            "by": self.by,
            "groups": self.groups,
            "tests": self.test_ids,
            "fold_of": [int(k) for k in self.fold_of],
            "residuals": {
                q: [None if not np.isfinite(r) else float(r) for r in self.residuals[q]]
                for q in QUANTITIES
            },
        }
        metadata = dict(functions.metadata)
        metadata["intervals"] = json.dumps(record, separators=(",", ":"))
        return InputFunctions(
            functions.T,
            functions.area_ratio,
            functions.inflow_ratio,
            extra=extra.reset_index(drop=True),
            metadata=metadata,
        )

    @classmethod
    def from_table(cls, functions: InputFunctions, source=None) -> Calibration | None:
        """The calibration a table carries, or ``None``."""
        text = functions.metadata.get("intervals")
        if not text:
            return None
        try:
            record = json.loads(text)
            groups = int(record["groups"])
            folds = []
            for k in range(groups):
                area = functions.extra[f"{_PREFIX}{k:02d}_area_ratio"].to_numpy()
                inflow = functions.extra[f"{_PREFIX}{k:02d}_inflow_ratio"].to_numpy()
                folds.append(InputFunctions(functions.T, area, inflow))
            residuals = {
                q: np.array([np.nan if r is None else r for r in record["residuals"][q]])
                for q in QUANTITIES
            }
            fold_of = np.asarray(record["fold_of"], dtype=int)
            tests = list(record["tests"])
            if fold_of.ndim != 1 or fold_of.size != len(tests):
                raise ValueError(f"{fold_of.size} folds of {len(tests)} tests")
            if fold_of.size and not (0 <= fold_of.min() and fold_of.max() < groups):
                raise ValueError(f"a fold number outside 0 to {groups - 1}")
            for q, values in residuals.items():
                if values.shape != (len(tests),):
                    raise ValueError(
                        f"{values.size} residuals of {q} for {len(tests)} tests"
                    )
                given = values[np.isfinite(values)]
                if given.size == 0:
                    raise ValueError(f"no residual of {q}")
                if np.any(np.abs(given) > RESIDUAL_LIMIT):
                    raise ValueError(
                        f"a residual of {q} beyond +-{RESIDUAL_LIMIT:g} (a prediction off "
                        f"by a factor of e^{RESIDUAL_LIMIT:g})"
                    )
            return cls(
                record["mode"], record["method"], record["by"], folds, fold_of,
                residuals, tests,
            )  # fmt: skip
        except (KeyError, ValueError, TypeError, IndexError, AttributeError) as exc:
            raise FunctionTableError(
                f"expected the 'intervals' header line and its fold columns, found them "
                f"incomplete ({exc})",
                source=source,
                field="intervals",
            ) from None


def calibrate(
    extractions,
    method: str,
    *,
    mode: str,
    by: str = "condition",
    tests=None,
    options=None,
    progress: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    **derive_options,
) -> Calibration:
    """Fold pairs and out-of-sample residuals of ``method`` over the groups.

    Parameters
    ----------
    extractions : sequence of ExtractionResult
        Every test's own functions.
    method : str
        Averaging method.
    mode : str
        Forward mode of the predictions (and of ``select``/``fit``).
    by : {"condition", "record"}, optional
        Leave out whole groups of conditions (default), or one record at a time.
    tests : sequence of TestRecord, optional
        The tests predicted (default: the extracted records).
    options : ModelOptions, optional
    progress : bool, optional
    workers, scheduler : optional
        Run the folds on Dask (see :func:`group_folds`).
    **derive_options
        Passed to :func:`~parashock.averaging.derive`.

    Returns
    -------
    Calibration

    Raises
    ------
    InputError
        Fewer than :data:`MIN_GROUPS` groups.
    """
    extractions = list(extractions)
    tests = [e.record for e in extractions] if tests is None else list(tests)
    groups = fold_groups(tests, by)
    pairs = group_folds(
        extractions,
        method,
        groups,
        mode=mode,
        options=options,
        progress=progress,
        workers=workers,
        scheduler=scheduler,
        **derive_options,
    )
    _, residuals = fold_predictions(pairs, tests, groups, mode, options)
    return Calibration(
        mode, method, by, pairs, groups, residuals, [t.test_id for t in tests]
    )


def fold_predictions(pairs, tests, groups, mode, options):
    """Every fold pair's prediction of every test, and each test's own residual.

    Returns
    -------
    tuple of dict
        ``(predictions, residuals)`` per quantity: predictions of shape
        (folds, tests), and ``|ln(measured / prediction of the test's own fold)|``
        of shape (tests,), NaN where not measured.
    """
    conditions = [t.conditions.replace(filling_time=None) for t in tests]
    predictions = _predict(pairs, conditions, mode, options)
    measured = _measured(tests)
    rows = np.arange(len(tests))
    residuals = {}
    for q in QUANTITIES:
        with np.errstate(divide="ignore", invalid="ignore"):
            residuals[q] = np.abs(np.log(measured[q] / predictions[q][groups, rows]))
        residuals[q][~np.isfinite(residuals[q])] = np.nan
    return predictions, residuals


def left_out_bounds(predicted, residuals, groups, level: float):
    """Each test's CV+ interval from the other groups' folds and residuals only.

    Parameters
    ----------
    predicted : numpy.ndarray
        Every fold's prediction of every test, (folds, tests).
    residuals : numpy.ndarray
        Each test's out-of-sample residual, (tests,).
    groups : numpy.ndarray
        Each test's fold.
    level : float

    Returns
    -------
    tuple of numpy.ndarray
        ``(low, high)`` per test (in the predictions' units).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        log_predicted = np.log(predicted)
    low = np.full(groups.size, np.nan)
    high = np.full(groups.size, np.nan)
    for i in range(groups.size):
        others = groups != groups[i]
        centres = log_predicted[groups[others], i][:, None]
        lo, hi = cv_plus_bounds(centres, residuals[others], level)
        low[i], high[i] = np.exp(lo[0]), np.exp(hi[0])
    return low, high


def fold_groups(tests, by: str, minimum: int = MIN_GROUPS) -> np.ndarray:
    """The fold of each test: its condition group, or itself (``by="record"``).

    Raises an input error with fewer than ``minimum`` folds.
    """
    if by not in ("condition", "record"):
        raise OptionsError(f"loo_by: expected 'condition' or 'record', found {by!r}")
    groups = condition_groups(tests) if by == "condition" else np.arange(len(tests))
    count = int(groups.max()) + 1 if len(groups) else 0
    if count < minimum:
        raise InputError(
            f"expected at least {minimum} groups of test conditions to calibrate "
            f"intervals from, found {count}"
        )
    return groups
