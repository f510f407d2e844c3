"""A reproducible generator of USAF-style test records whose truth is known.

The toolkit's reference dataset (``datasets/usaf-synthetic``) is manufactured: the
USAF Data Bank records the paper used are not available. Each record is made in
three steps, all documented here and in the dataset's README:

1. **Truth.** The ``continuity`` forward mode (docs: "The method"), driven by an inflow
   function of plausible shape for solid flat circular canopies,
   phi(T) = [phi_1 + (1 - phi_1)(1 - T)^p] (1 + e_L T), phi(0) = 1, falling as the
   canopy fills. Each test draws its own phi_1, p and e_L (shape and level, a few to
   ~10 percent), its own C_Dp (about +-5 percent) and its own stretched-out mouth
   area a(0), so that no single pair fits every test. The canopy's area history then
   follows from its own deceleration, and pointwise continuity holds.
2. **Higher fidelity than the toolkit's model.** The truth is the two-body model
   with elastic nylon suspension lines (:mod:`parashock.forward.twobody`), starting
   at the snatch-force peak, so the toolkit meets model error as on real data.
3. **Measurement.** Force sampled at 500-2000 Hz with sensor noise through a
   second-order low-pass filter; projected area from film at 24-64 frames per
   second with a few percent of noise; the filling time (the time the canopy first
   reaches Sp_max) measured with its own small error and rounded as test reports
   round it.

Every test draws from its own random stream, ``SeedSequence(seed,
spawn_key=(index,))``, so one record can be regenerated alone, byte for byte.

The parts live in their own modules, gathered here: the planned tests
(:mod:`~parashock.synth.plans`), the truth and each test's draws
(:mod:`~parashock.synth.truth`) and the measurement (:mod:`~parashock.synth.noise`);
this module makes the records and writes the dataset.
"""

from __future__ import annotations

import json
from dataclasses import asdict

import numpy as np

from parashock.exceptions import OptionsError
from parashock.physics.geometry import ELLIPSOIDAL
from parashock.synth.noise import measure, measured_filling_time, round_sig
from parashock.synth.plans import (
    MATRIX_PLANS,
    PLANS,
    REALISTIC_INDEX,
    REALISTIC_PLANS,
    Plan,
)
from parashock.synth.truth import (
    DEFAULT_SEED,
    FT,
    LBF,
    REALISTIC,
    TRUTH,
    Draw,
    Realism,
    TruthModel,
    clipped,
    draw,
    realistic_draw,
    truth_inflow,
    truth_run,
)

# ``X as X``: a name kept at this path, outside ``__all__``
from parashock.synth.truth import SNATCH_DRAG_COEFFICIENT as SNATCH_DRAG_COEFFICIENT
from parashock.units import STANDARD_GRAVITY

__all__ = [
    "TRUTH",
    "TruthModel",
    "Plan",
    "Draw",
    "PLANS",
    "MATRIX_PLANS",
    "DEFAULT_SEED",
    "draw",
    "truth_inflow",
    "truth_run",
    "measure",
    "generate_record",
    "generate_dataset",
    "Realism",
    "REALISTIC",
    "REALISTIC_PLANS",
    "realistic_draw",
    "calibration",
]


def _truth_summary(plan, d, run, tf_recorded):
    return {
        "test_id": plan.test_id,
        "draw": {k: v for k, v in asdict(d).items() if k != "seed"},
        "seed": d.seed,
        "filling_time": run.filling_time,
        "filling_time_recorded": tf_recorded,
        "max_force_lbf": run.max_force / LBF,
        "peak_time": run.peak_time,
        "velocity_at_fill_fps": run.velocity_at_fill / FT,
        "parachute_mass_kg": run.conditions.parachute_mass,
    }


def generate_record(
    plan: Plan,
    index: int,
    seed: int = DEFAULT_SEED,
    truth: TruthModel = TRUTH,
    clean: bool = False,
    realism: Realism | None = None,
):
    """One manufactured record and a summary of its truth.

    Parameters
    ----------
    plan : Plan
        The test.
    index : int
        Its index (keys its random stream).
    seed : int, optional
        The dataset's seed.
    truth : TruthModel, optional
        The truth's parameters.
    clean : bool, optional
        Central truth, single-body model (no elastic lines) and no measurement
        error: a record the toolkit's own model describes exactly.
    realism : Realism, optional
        Make a realistic record: the departures of :class:`Realism` (own full-open
        area, film and load-cell noise, t_f error).

    Returns
    -------
    tuple
        ``(TestRecord, dict)``.
    """
    d, rng = draw(plan, index, seed, truth, clean)
    if realism is not None:
        d = realistic_draw(d, index, seed, realism)
    run = truth_run(plan, d, truth, lines=not clean)
    record = measure(plan, d, run, rng, truth, clean)
    return record, _truth_summary(plan, d, run, record.conditions.filling_time)


def _matrix_row(plan, index, seed, truth):
    d, rng = draw(plan, index, seed, truth)
    run = truth_run(plan, d, truth)
    peak = run.max_force * (1 + clipped(rng, 0.02))
    tf = measured_filling_time(run.filling_time, d.filling_time_error)
    chute_lbf = run.conditions.parachute_mass * STANDARD_GRAVITY / LBF
    return {
        "test_id": plan.test_id,
        "nominal_diameter [ft]": f"{plan.diameter_ft:g}",
        "suspended_weight [lbf]": f"{plan.weight_lbf:g}",
        "snatch_velocity [ft/s]": f"{plan.velocity_fps:g}",
        "altitude [ft]": f"{plan.altitude_ft:g}",
        "trajectory": "fixed" if plan.kind == "wind_tunnel" else "free",
        "parachute_weight [lbf]": f"{chute_lbf:.3g}",
        "filling_time [s]": "" if index % 5 == 4 else f"{tf:g}",
        "max_force [lbf]": f"{round_sig(peak / LBF, 4):g}",
    }, _truth_summary(plan, d, run, tf)


def generate_dataset(
    out,
    *,
    seed: int = DEFAULT_SEED,
    only: list[str] | None = None,
    truth: TruthModel = TRUTH,
    progress: bool = False,
    realistic: bool = False,
) -> list:
    """Write the manufactured dataset: records, the peak-only matrix, truth.json.

    Parameters
    ----------
    out : str or pathlib.Path
        Destination folder (created; files in it are replaced whole).
    seed : int, optional
        The dataset's seed (default 2026, the shipped dataset).
    only : list of str, optional
        Test ids to generate (records only); default everything.
    truth : TruthModel, optional
        The truth's parameters.
    progress : bool, optional
        Show a progress bar.
    realistic : bool, optional
        Write the realistic dataset instead (:data:`REALISTIC_PLANS`, with the
        departures of :data:`REALISTIC`; no test matrix).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from pathlib import Path

    from parashock.io.atomic import write_files
    from parashock.io.record_write import format_record

    out = Path(out)
    plans, first = (REALISTIC_PLANS, REALISTIC_INDEX) if realistic else (PLANS, 0)
    if only is not None:
        unknown = sorted(set(only) - {p.test_id for p in plans})
        if unknown:
            raise OptionsError(f"unknown test ids: {', '.join(unknown)}")
    # (index, plan, is a matrix row); the index keys the test's own random stream
    items = [
        (first + i, p, False)
        for i, p in enumerate(plans)
        if only is None or p.test_id in only
    ]
    if only is None and not realistic:
        items += [(len(PLANS) + i, p, True) for i, p in enumerate(MATRIX_PLANS)]
    if progress:
        from tqdm.auto import tqdm

        items = tqdm(items, desc="synth", unit="test")
    files = {}
    summaries = []
    rows = []
    for index, plan, is_row in items:
        if is_row:
            row, summary = _matrix_row(plan, index, seed, truth)
            rows.append(row)
        else:
            record, summary = generate_record(
                plan, index, seed, truth, realism=REALISTIC if realistic else None
            )
            text = format_record(record)
            files[f"{plan.test_id}.csv"] = lambda p, text=text: p.write_text(
                text, encoding="utf-8"
            )
        summaries.append(summary)
    if rows:
        header = list(rows[0])
        lines = [",".join(header)] + [",".join(row[k] for k in header) for row in rows]
        text = "\n".join(lines) + "\n"
        files["peak-only.csv"] = lambda p, text=text: p.write_text(text, encoding="utf-8")
    if only is None:
        doc = {
            "generator": "parashock.synth.generator",
            "seed": seed,
            "truth": asdict(truth),
            "tests": summaries,
        }
        if realistic:
            doc["realism"] = asdict(REALISTIC)
        text_truth = json.dumps(doc, indent=1, sort_keys=True) + "\n"
        files["truth.json"] = lambda p, text=text_truth: p.write_text(
            text, encoding="utf-8"
        )
    return write_files(out, files)


def calibration(truth_doc: dict) -> dict:
    """The calibration figures of the dataset README, from its truth.json.

    Returns
    -------
    dict
        ``t_f`` of the test-44 records (truth and recorded, mean), the filling
        distance n = t_f v_s / D0 of the heavy-load records, and C_D0 = C_Dp
        Sp_max / S0 over all tests (mean, min, max).
    """
    by_id = {t["test_id"]: t for t in truth_doc["tests"]}
    plans = {p.test_id: p for p in PLANS + MATRIX_PLANS}
    t44 = [by_id[i] for i, p in plans.items() if "test 44" in p.notes and i in by_id]
    heavy = [(by_id[i], p) for i, p in plans.items() if "heavy" in p.notes and i in by_id]
    n = [t["filling_time"] * p.velocity_fps / p.diameter_ft for t, p in heavy]
    n_rec = [t["filling_time_recorded"] * p.velocity_fps / p.diameter_ft for t, p in heavy]
    cd0 = [
        t["draw"]["drag_coefficient"] * ELLIPSOIDAL.full_area_ratio
        for t in truth_doc["tests"]
    ]
    return {
        "test44_filling_time_truth": float(np.mean([t["filling_time"] for t in t44])),
        "test44_filling_time_recorded": float(
            np.mean([t["filling_time_recorded"] for t in t44])
        ),
        "test44_count": len(t44),
        "heavy_filling_distance_truth": float(np.mean(n)),
        "heavy_filling_distance_recorded": float(np.mean(n_rec)),
        "heavy_filling_distance_range": (float(min(n)), float(max(n))),
        "heavy_count": len(n),
        "drag_coefficient_nominal": (
            float(np.mean(cd0)),
            float(min(cd0)),
            float(max(cd0)),
        ),
    }
