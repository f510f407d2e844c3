"""Force-informed extraction: one test's continuity model fitted to force and film.

This goes beyond the paper.

The paper's extraction (:func:`parashock.extraction.pipeline.extract`) takes the
area from the film alone and the velocity from the force; the inflow function
follows from the slope of the film's area fit, which sparse noisy film gives
poorly. The force history carries information on the inflation too: the drag
C_Dp Sp q and the added-mass flux d(m v)/dt are the force. Here the test's inflow
function phi(T) is the unknown of a regularised least-squares problem:

- **model**: the ``continuity`` forward mode (docs: "The method") of the test, with
  its own conditions (its measured Sp_max), Dp(0) and C_Dp free, t_f its own (the
  time the canopy reaches Sp_max);
- **unknowns**: ln phi at :data:`JOINT_NODES` nodes of T (phi(0) = 1, the method's
  undecelerated inflow at snatch; monotone cubic interpolation between), ln a(0),
  and ln of a C_Dp factor; a later stage of a reefed record (``settings
  ["stage_start"] == "open"``, :mod:`parashock.extraction.staged`) starts from the
  open reefed canopy, so its phi(0) is an unknown too and a(0) may reach
  :data:`OPEN_START_AREA`;
- **data**: the measured force at up to :data:`FORCE_POINTS` times of the fill
  (scaled by the force fit's residual RMS, at least :data:`FORCE_FLOOR` of the peak,
  and weighted as :data:`FORCE_EFFECTIVE_SAMPLES` independent samples: load-cell
  noise is filtered and drifts, and the model is not the truth) and the film's
  ln Sp at every frame up to T = 1.25 (scaled by the area fit's noise estimate);
- **regulariser**: second differences of ln phi over the nodes, scaled by
  :data:`SMOOTHNESS`;
- **start**: the paper's extraction.

A Levenberg-Marquardt iteration solves it with the Jacobian by forward differences;
many tests are solved in lockstep, every test's candidate step and perturbed cases
in one call of the batch solver (:func:`joint_extract_many`), each test's
filling-time iteration started from its last accepted t_f: the 43 records of the
shipped dataset take 10 s, the 32 realistic ones 9 s, against 2.3 s for one alone
(``benchmarks/extraction.py``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
from scipy.interpolate import PchipInterpolator

from parashock.exceptions import ExtractionError
from parashock.extraction.areafit import AREA_AFTER_FILL
from parashock.extraction.steps import stage_geometry
from parashock.functions import InputFunctions
from parashock.options import COVARIANCE_CALIBRATION

__all__ = [
    "joint_extract",
    "joint_extract_many",
    "JOINT_NODES",
    "FORCE_POINTS",
    "FORCE_FLOOR",
    "FORCE_EFFECTIVE_SAMPLES",
    "SMOOTHNESS",
    "OPEN_START_AREA",
]

JOINT_NODES = 9
"""Nodes of ln phi over 0 <= T <= 1 (phi(0) = 1 is the first). [-]"""

FORCE_POINTS = 300
"""Force samples of the fill that the fit compares (evenly thinned). [-]"""

FORCE_FLOOR = 0.01
"""Least scale of a force residual, over the peak force: the model's own error
(single body, no line stretch) is of this order where the load cell is quieter. [-]"""

FORCE_EFFECTIVE_SAMPLES = 20.0
"""The force residuals weigh as this many independent samples in all. [-]"""

SMOOTHNESS = 0.1
"""Scale of the second differences of ln phi between nodes (a change of slope of
10 % of phi per node step costs as much as a one-sigma residual). [-]"""

OPEN_START_AREA = 0.95
"""Largest a(0) of a stage that starts from an open reefed canopy (a later stage of
a reefed record: a(0) = Sp_r / Sp_full of the stage, up to this). [-]"""

MODEL_GRID = np.round(np.linspace(0.0, 1.0, 51), 12)
"""T grid of the fitted model's functions (0.02 steps: the inflow function has
:data:`JOINT_NODES` nodes, and the batch solver's steps follow the grid). [-]"""

_STEP = 1e-4
"""Forward-difference step of the Jacobian, on the log parameters. [-]"""


def _log_phi(x):
    """The nodes' ln phi: phi(0) = 1 first, unless ``x`` holds ln phi(0) too."""
    if x.size == JOINT_NODES + 2:  # a stage that starts open: phi(0) free
        return x[:JOINT_NODES]
    return np.concatenate([[0.0], x[: JOINT_NODES - 1]])


def _functions(x, grid):
    """InputFunctions of the parameters ``x``: ln phi at nodes 1.., ln a(0), ln k.

    A later reefed stage (one that starts from an open canopy) has ln phi(0) as
    its first parameter as well (:func:`_log_phi`), and a(0) up to
    :data:`OPEN_START_AREA`; the first stage's a(0) is at most 0.5.
    """
    return _functions_many([x], grid)[0]


def _functions_many(xs, grid):
    """:func:`_functions` of many parameter vectors, their ln phi in one PCHIP.

    (The interpolant works column by column: each pair is the one it would be on
    its own; the one construction saves most of the time of many.)
    """
    nodes = np.linspace(0.0, 1.0, JOINT_NODES)
    log_phi = np.column_stack([_log_phi(x) for x in xs])
    phis = np.exp(PchipInterpolator(nodes, log_phi, axis=0)(grid))
    out = []
    for k, x in enumerate(xs):
        open_start = x.size == JOINT_NODES + 2
        a0 = float(np.exp(x[-2]))
        a0 = min(a0, OPEN_START_AREA if open_start else 0.5)
        area = a0 + (1 - a0) * grid**2  # continuity mode takes a(0) only
        out.append(InputFunctions(grid, area, phis[:, k]))
    return out


class _Problem:
    """One test's least-squares problem: its data, scales, start and bounds."""

    def __init__(self, paper):
        record = paper.record
        self.paper = paper
        self.c = record.conditions
        tf_rec = paper.settings["filling_time"]
        t_force, f_force = record.force_trace()
        keep = (t_force >= 0) & (t_force <= tf_rec) & np.isfinite(f_force)
        t_force, f_force = t_force[keep], f_force[keep]
        if t_force.size > FORCE_POINTS:
            pick = np.linspace(0, t_force.size - 1, FORCE_POINTS).round().astype(int)
            t_force, f_force = t_force[pick], f_force[pick]
        self.t_force, self.f_force = t_force, f_force
        peak = float(np.max(f_force))
        force_scale = max(paper.force_fit.residual_rms, FORCE_FLOOR * peak)
        self.force_weight = np.sqrt(FORCE_EFFECTIVE_SAMPLES / t_force.size) / force_scale
        t_film, sp_film = record.area_trace()
        film = (t_film >= 0) & (t_film <= (1.0 + AREA_AFTER_FILL) * tf_rec) & (sp_film > 0)
        self.t_film, self.ln_film = t_film[film], np.log(sp_film[film])
        self.film_scale = max(float(paper.area_fit.noise), 0.01)
        grid = paper.table["T"].to_numpy()
        phi0 = np.clip(paper.table["inflow_ratio"].to_numpy(), 0.02, None)
        nodes = np.linspace(0.0, 1.0, JOINT_NODES)
        # a later reefed stage starts open: its phi(0) is fitted, not 1
        open_start = paper.settings.get("stage_start") == "open"
        self.x0 = np.concatenate(
            [
                np.log(np.interp(nodes if open_start else nodes[1:], grid, phi0)),
                [np.log(max(float(paper.table["area_ratio"].iloc[0]), 1e-5))],
                [0.0],
            ]
        )
        self.lower = np.full(self.x0.size, -np.inf)
        self.upper = np.full(self.x0.size, np.inf)
        self.lower[-1], self.upper[-1] = np.log(0.8), np.log(1.25)  # C_Dp -20 %..+25 %
        self.upper[-2] = np.log(OPEN_START_AREA if open_start else 0.5)
        self.x0 = np.clip(self.x0, self.lower, self.upper)

    def conditions(self, x):
        """The forward case's conditions at the parameters ``x`` (its C_Dp scaled)."""
        c = self.c
        return c.replace(
            filling_time=None, drag_coefficient=c.drag_coefficient * np.exp(x[-1])
        )

    def residuals(self, h, x):
        """Scaled residuals of the history ``h`` of the parameters ``x``."""
        t = np.asarray(h["t"])
        order = np.argsort(t, kind="stable")
        t = t[order]
        force = np.asarray(h["force"])[order]
        sp = np.asarray(h["projected_area"])[order]
        r_force = (np.interp(self.t_force, t, force) - self.f_force) * self.force_weight
        r_film = (
            np.log(np.maximum(np.interp(self.t_film, t, sp), 1e-12)) - self.ln_film
        ) / self.film_scale
        return np.concatenate([r_force, r_film, np.diff(_log_phi(x), 2) / SMOOTHNESS])


MAX_ITERATIONS = 20
"""Most Levenberg-Marquardt iterations of a joint fit. [-]"""

_TOLERANCE = 1e-6
"""A fit stops when an accepted step lowers its cost by less than this, relatively."""


def _solve_all(problems, options):
    """Levenberg-Marquardt on every problem, in lockstep: one batch solve an iteration.

    Each iteration evaluates, for every unfinished test, its candidate step and the
    forward-difference perturbations about the candidate (``p + 1`` cases a test),
    all in one call of the batch solver, whose cost is nearly that of one case: so
    the Jacobian is ready when the step is accepted. Each test keeps its own
    damping (halved on success, quadrupled on failure) and stops on its own.

    Returns
    -------
    list of dict
        Per test: ``x``, ``cost``, ``jac``, ``iterations`` and ``runs`` (the history
        and t_f of the solution and of each perturbation), or ``error``.
    """
    from parashock.forward.batch import solve_batch

    p = problems[0].x0.size
    state = [
        {
            "x": pr.x0.copy(),
            "cost": np.inf,
            "jac": None,
            "lam": 1e-2,
            "done": False,
            "iterations": 0,
            "error": None,
            "r": None,
        }
        for pr in problems
    ]
    candidates = [pr.x0.copy() for pr in problems]
    steps = np.eye(p) * _STEP
    for _ in range(MAX_ITERATIONS + 1):
        active = [k for k, st in enumerate(state) if not st["done"]]
        if not active:
            break
        conditions, owners, guesses = [], [], []
        for k in active:
            # t_f of the last accepted point starts the filling-time iteration
            runs = state[k].get("runs")
            guess = np.nan if not runs or runs[0] is None else runs[0][1]
            for j in range(p + 1):
                x = candidates[k] if j == 0 else candidates[k] + steps[j - 1]
                conditions.append(problems[k].conditions(x))
                owners.append((k, j, x))
                guesses.append(guess)
        functions = _functions_many([x for _, _, x in owners], MODEL_GRID)
        batch = solve_batch(
            functions,
            conditions,
            options,
            errors="report",
            steps_per_interval=2,
            tol=1e-7,
            filling_time_guess=guesses,
        )
        # per test and case: (batch index, history and t_f, residuals), None if failed
        rows = {}
        for i, (k, j, x) in enumerate(owners):
            if i in batch.failures:
                rows.setdefault(k, {})[j] = (i, None, None)
                continue
            run = (batch.history_arrays(i), float(batch.filling_time[i]))
            rows.setdefault(k, {})[j] = (i, run, problems[k].residuals(run[0], x))
        for k in active:
            st, pr = state[k], problems[k]
            i0, _, r0 = rows[k][0]
            st["iterations"] += 1
            if r0 is None:
                if st["r"] is None:  # the start itself fails
                    st["error"] = batch.failures.get(i0, "the model failed")
                    st["done"] = True
                    continue
                cost = np.inf
            else:
                cost = 0.5 * float(r0 @ r0)
            if cost < st["cost"]:
                gain = (st["cost"] - cost) / cost if np.isfinite(st["cost"]) else np.inf
                jac = np.column_stack(
                    [
                        (rows[k][j][2] - r0) / _STEP
                        if rows[k][j][2] is not None
                        else np.zeros_like(r0)
                        for j in range(1, p + 1)
                    ]
                )
                # the runs of the accepted point: its solution and its perturbations
                runs = [rows[k][j][1] for j in range(p + 1)]
                st.update(x=candidates[k], cost=cost, jac=jac, r=r0, runs=runs)
                st["lam"] = max(st["lam"] / 2, 1e-9)
                if gain < _TOLERANCE:
                    st["done"] = True
                    continue
            else:
                st["lam"] *= 4
                if st["lam"] > 1e8:
                    st["done"] = True
                    continue
            if st["iterations"] > MAX_ITERATIONS:
                st["done"] = True
                continue
            jac, r = st["jac"], st["r"]
            h = jac.T @ jac
            damped = h + st["lam"] * np.diag(np.maximum(np.diag(h), 1e-12))
            step = np.linalg.solve(damped, -jac.T @ r)
            candidates[k] = np.clip(st["x"] + step, pr.lower, pr.upper)
    return state


def joint_extract_many(
    papers, *, options=None, level: float | None = None, errors: str = "raise"
):
    """Re-extract many tests by fitting each one's continuity model to force and film.

    Parameters
    ----------
    papers : sequence of ExtractionResult
        The paper's extraction of each test (the start, and its fits' noise).
    options : ModelOptions, optional
        The canopy model (default: each paper extraction's).
    level : float, optional
        Add bands of a(T), v/v_s and phi(T) at this level, from the fit's
        covariance s^2 (J^T J)^-1 (J the Jacobian of the scaled residuals, s^2 their
        mean square per degree of freedom, the force residuals counting as
        :data:`FORCE_EFFECTIVE_SAMPLES`) carried to the functions to first order:
        normal intervals (of ln phi for phi), widened by
        :data:`~parashock.options.COVARIANCE_CALIBRATION`.
    errors : {"raise", "report"}, optional
        A test whose model fails: raise, or put the :class:`ExtractionError` in
        its place in the list.

    Returns
    -------
    list of ExtractionResult
        Each test's functions from its fit, on its paper extraction's grid, in the
        model's own T (t/t_f with the t_f the fit's model reaches Sp_max at);
        ``settings["extraction"] = "joint"`` and the fit's t_f, C_Dp factor, cost
        and iterations in ``settings``. The fits are independent: a test's result
        does not depend on the others solved with it.

    Raises
    ------
    ExtractionError
        A test's model fails from its start (a load that stops before the canopy
        fills); the message names the test.
    """
    papers = list(papers)
    if not papers:
        return []
    by_options = {}
    for k, paper in enumerate(papers):
        opts = (options or paper.options).replace(mode="continuity")
        by_options.setdefault(opts, []).append(k)
    out = [None] * len(papers)
    for opts, members in by_options.items():
        problems = [_Problem(papers[k]) for k in members]
        for k, pr, st in zip(members, problems, _solve_all(problems, opts), strict=True):
            paper = papers[k]
            if st["error"] is not None:
                error = ExtractionError(
                    f"record '{paper.test_id}': joint extraction: the continuity model "
                    f"fails from the paper extraction's functions ({st['error']})"
                )
                if errors == "raise":
                    raise error
                out[k] = error
                continue
            x = st["x"]
            grid = paper.table["T"].to_numpy()
            history, tf = st["runs"][0]
            table = _table(history, _functions(x, grid), paper, pr.c, opts, tf)
            if level is not None:
                _add_bands(table, st, x, pr, opts, level)
            # the paper's fits stay (the start, and the noise the fit was scaled by)
            out[k] = replace(
                paper,
                table=table,
                settings={
                    **paper.settings,
                    "extraction": "joint",
                    "joint_filling_time": tf,
                    "joint_drag_factor": float(np.exp(x[-1])),
                    "joint_cost": float(st["cost"]),
                    "joint_iterations": int(st["iterations"]),
                },
            )
    return out


def joint_extract(paper, *, options=None, level: float | None = None):
    """One test's joint extraction (:func:`joint_extract_many` of one)."""
    return joint_extract_many([paper], options=options, level=level)[0]


def _add_bands(table, state, x, problem, options, level):
    """Normal bands from the fit's covariance, to first order (see joint_extract_many)."""
    from scipy.stats import norm

    jac = state["jac"]
    p = jac.shape[1]
    # the force residuals count as FORCE_EFFECTIVE_SAMPLES in the cost, whatever
    # their number: so in the degrees of freedom of its mean square
    m = FORCE_EFFECTIVE_SAMPLES + problem.t_film.size + JOINT_NODES - 2
    scale = 2 * float(state["cost"]) / max(m - p, 1.0)
    cov = scale * np.linalg.pinv(jac.T @ jac)
    grid = table["T"].to_numpy()
    xs = [x + _STEP * np.eye(x.size)[k] for k in range(x.size)]
    g_phi, g_a, g_v = [], [], []
    log_phi = np.log(table["inflow_ratio"].to_numpy())
    for k, xk in enumerate(xs):
        g_phi.append((np.log(_functions(xk, grid).inflow_ratio) - log_phi) / _STEP)
        run = state["runs"][k + 1]  # the perturbed runs of the accepted point
        if run is None:
            g_a.append(np.zeros(grid.size))
            g_v.append(np.zeros(grid.size))
            continue
        other = _table(
            run[0], _functions(xk, grid), problem.paper, problem.c, options, run[1]
        )
        g_a.append(
            (other["area_ratio"].to_numpy() - table["area_ratio"].to_numpy()) / _STEP
        )
        g_v.append(
            (other["velocity_ratio"].to_numpy() - table["velocity_ratio"].to_numpy())
            / _STEP
        )
    z = COVARIANCE_CALIBRATION * float(norm.ppf(0.5 + level / 2))
    for name, gradient, kind in (
        ("inflow_ratio", np.array(g_phi), "log"),
        ("area_ratio", np.array(g_a), "linear"),
        ("velocity_ratio", np.array(g_v), "linear"),
    ):
        sigma = np.sqrt(np.maximum(np.einsum("kg,kl,lg->g", gradient, cov, gradient), 0))
        value = table[name].to_numpy()
        if kind == "log":
            low, high = value * np.exp(-z * sigma), value * np.exp(z * sigma)
        else:
            low, high = value - z * sigma, value + z * sigma
        table[f"{name}_low"] = low
        table[f"{name}_high"] = high


def _table(h, functions, paper, c, options, tf):
    """The extraction table of the fitted model on the paper's grid (model T)."""
    grid = paper.table["T"].to_numpy()
    T = np.asarray(h["T"])
    order = np.argsort(T, kind="stable")
    T = T[order]

    def at(name):
        return np.interp(grid, T, np.asarray(h[name])[order])

    geometry = stage_geometry(c, options)
    a = np.clip(at("area_ratio"), 0.0, 1.0)
    dp = geometry.projected_diameter(a)
    d, s_in, volume, _ = geometry.evaluate(dp, check=False)
    s0 = geometry.nominal_area
    v = at("velocity")
    phi = functions.inflow_ratio
    # continuity (Eq. 11): d(V/V_max)/dT = phi v S_in t_f / V_max
    volume_rate = phi * v * s_in * tf / geometry.max_volume
    return pd.DataFrame(
        {
            "T": grid,
            "force": at("force"),
            "velocity_ratio": v / c.snatch_velocity,
            "projected_area_ratio": at("projected_area") / s0,
            "area_ratio": a,
            "inlet_diameter_ratio": d / c.nominal_diameter,
            "inlet_area_ratio": s_in / s0,
            "volume_ratio": volume / geometry.max_volume,
            "volume_rate": volume_rate,
            "inflow_ratio": phi,
            "blended": np.zeros(grid.size, dtype=bool),
        }
    )
