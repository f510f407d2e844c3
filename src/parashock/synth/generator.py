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
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from parashock.conditions import DEFAULT_DRAG_COEFFICIENT
from parashock.exceptions import OptionsError
from parashock.io.record_csv import (
    TestRecord,
    make_record,
)
from parashock.physics.dynamics import knacke_filling_time
from parashock.physics.geometry import ELLIPSOIDAL
from parashock.units import FOOT, POUND_FORCE, STANDARD_GRAVITY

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

FT, LBF = FOOT, POUND_FORCE
DEFAULT_SEED = 2026


SNATCH_DRAG_COEFFICIENT = 0.75
"""C_D0 of the full-open canopy on its nominal area that scales the snatch force at
T = 0 (snatch force = ``snatch_fraction`` q_s C_D0 S0): the nominal C_D0 of a solid
flat circular canopy, C_Dp Sp_max/S0 = 1.786 x 0.420 = 0.750 (docs: "The method",
"Published facts"; Knacke's manual gives 0.75-0.80). [-]"""


@dataclass(frozen=True)
class TruthModel:
    """The documented truth of the manufactured dataset (central values and spreads).

    Attributes
    ----------
    inflow_end : float
        phi_1 = phi(1), the net inflow ratio at full inflation. [-]
    inflow_exponent : float
        p, the shape of the fall of phi. [-]
    initial_area_ratio : float
        a(0) = Sp(0)/Sp_max of the stretched-out canopy at the snatch-force peak. [-]
    spread_inflow_end, spread_inflow_exponent, spread_inflow_level : float
        Relative standard deviations of phi_1, p and e_L (clipped at 2 sigma). [-]
    spread_drag : float
        Relative standard deviation of C_Dp (clipped at 2 sigma: +-5 percent). [-]
    spread_initial_area : float
        Standard deviation of ln a(0). [-]
    parachute_areal_mass : float
        Parachute mass per nominal area (cloth, lines, risers). [kg/m^2]
    snatch_fraction : tuple of float
        Range of the line force at T = 0, as a fraction of 0.5 rho v_s^2 C_D0 S0. [-]
    line_damping_ratio : float
        Damping of the lines as a fraction of critical (with the load). [-]
    line_safety_factor : float
        Rated strength of all lines over the single-body model's opening force, at
        least (the cord is 550 lbf, or 100 lbf below 10 ft, whichever is stronger). [-]
    """

    inflow_end: float = 0.15
    inflow_exponent: float = 1.0
    initial_area_ratio: float = 0.001
    spread_inflow_end: float = 0.10
    spread_inflow_exponent: float = 0.08
    spread_inflow_level: float = 0.05
    spread_drag: float = 0.025
    spread_initial_area: float = 0.25
    parachute_areal_mass: float = 0.09
    snatch_fraction: tuple[float, float] = (0.01, 0.04)
    line_damping_ratio: float = 0.15
    line_safety_factor: float = 2.0


TRUTH = TruthModel()


@dataclass(frozen=True)
class Plan:
    """One planned test.

    Attributes
    ----------
    test_id : str
    diameter_ft, weight_lbf, velocity_fps, altitude_ft : float
        D0 [ft], W [lbf], v_s [ft/s], altitude [ft].
    kind : {"wind_tunnel", "field"}
        Wind tunnel: guided horizontal load (``trajectory: fixed``), sea level.
        Field: aircraft deployment, horizontal at snatch, free trajectory.
    parachute : str
        Description for the header.
    notes : str
        What the test stands for (Table 1 condition, test 44, repeat...).
    """

    test_id: str
    diameter_ft: float
    weight_lbf: float
    velocity_fps: float
    altitude_ft: float
    kind: str
    parachute: str
    notes: str = ""


def _parachute(d0: float) -> str:
    names = {3: "3 ft model", 28: "C-9, 28 ft", 64: "G-12, 64 ft", 100: "G-11, 100 ft"}
    return f"{names.get(int(d0), f'{d0:g} ft')} solid flat circular"


def _plan(d0, w, v, alt, kind="field", notes="", letter="A") -> Plan:
    test_id = f"{int(d0):03d}ft-{w:g}lb-{int(v):03d}fps-{letter}"
    return Plan(
        test_id, float(d0), float(w), float(v), float(alt), kind, _parachute(d0), notes
    )


def _plans() -> list[Plan]:
    wt, t1, t44 = "wind_tunnel", "Table 1 condition", "USAF test 44 conditions"
    heavy = "heavy load (infinite-mass condition)"
    out = []
    for letter in "ABC":
        out.append(_plan(3, 0.5, 50, 0, wt, t1, letter))
    for letter in "ABC":
        out.append(_plan(3, 0.5, 70, 0, wt, t1, letter))
    for letter in "AB":
        out.append(_plan(3, 0.5, 85, 0, wt, t1, letter))
    out += [_plan(3, 1.0, 60, 0, wt), _plan(3, 1.0, 100, 0, wt), _plan(3, 2.0, 120, 0, wt)]
    for letter in "AB":
        out.append(_plan(28, 200, 225, 5000, notes=t1, letter=letter))
    for letter in "AB":
        out.append(_plan(28, 200, 306, 5000, notes=t1, letter=letter))
    for letter in "ABC":
        out.append(_plan(28, 439, 225, 6075, notes=t44, letter=letter))
    out += [
        _plan(28, 300, 150, 3000),
        _plan(28, 250, 360, 8000, notes="upper end of the velocity range"),
        _plan(28, 439, 180, 6075),
        _plan(35, 500, 250, 4000),
        _plan(24, 300, 300, 2000),
        _plan(16, 150, 200, 1500),
        _plan(12, 2000, 300, 3000, notes=heavy),
        _plan(12, 1500, 250, 1000, notes=heavy),
        _plan(8, 1000, 250, 2000, notes=heavy),
        _plan(5, 300, 200, 1000, notes=heavy),
        _plan(20, 1000, 330, 5000),
    ]
    for letter in "AB":
        out.append(_plan(64, 2200, 205, 1500, notes=t1, letter=letter))
    for letter in "AB":
        out.append(_plan(64, 2200, 240, 1500, notes=t1, letter=letter))
    out += [
        _plan(64, 1500, 180, 1000),
        _plan(64, 2200, 150, 1000),
        _plan(48, 1000, 200, 2500),
        _plan(80, 3500, 180, 2000),
    ]
    for letter in "AB":
        out.append(_plan(100, 4550, 184, 2000, notes=t1, letter=letter))
    for letter in "AB":
        out.append(_plan(100, 5410, 156, 2000, notes=t1, letter=letter))
    out += [_plan(100, 5400, 200, 3000), _plan(100, 3500, 170, 2000)]
    return out


def _matrix_plans() -> list[Plan]:
    wt = "wind_tunnel"
    rows = [
        (3, 0.5, 60, 0, wt),
        (3, 0.5, 80, 0, wt),
        (3, 1.0, 70, 0, wt),
        (28, 200, 250, 5000),
        (28, 200, 280, 5000),
        (28, 439, 200, 6075),
        (28, 439, 250, 6075),
        (28, 300, 200, 3000),
        (35, 400, 220, 4000),
        (64, 2200, 180, 1500),
        (64, 2200, 220, 1500),
        (64, 1800, 200, 1000),
        (100, 5000, 170, 2000),
        (100, 4550, 200, 2000),
        (100, 5410, 180, 2000),
        (12, 1800, 280, 3000),
        (24, 250, 280, 2000),
        (48, 1200, 220, 2500),
        (80, 3000, 190, 2000),
        (16, 120, 240, 1500),
    ]
    return [_plan(*row[:4], *(row[4:] or ("field",)), letter="M") for row in rows]


PLANS = _plans()
"""The records of ``datasets/usaf-synthetic`` (in file order)."""

MATRIX_PLANS = _matrix_plans()
"""The peak-only tests of ``datasets/usaf-synthetic/peak-only.csv``."""

REALISTIC_INDEX = 1000
"""Realistic record ``i`` draws from the streams of test ``REALISTIC_INDEX + i``:
its truth is independent of every shipped record's (out of sample for the tables
derived from those)."""


def _realistic_plans() -> list[Plan]:
    """Field drops of 28-100 ft canopies (long fills) and of 5-12 ft ones (short)."""
    chosen = [p for p in PLANS if p.kind == "field" and p.diameter_ft >= 5]
    return [
        replace(p, test_id=p.test_id[:-1] + "R" + p.test_id[-1], notes="realistic")
        for p in chosen
    ]


REALISTIC_PLANS = _realistic_plans()
"""The records of ``datasets/usaf-realistic``: the shipped field drops' conditions,
each with its own truth and the departures of :data:`REALISTIC`."""


@dataclass(frozen=True)
class Draw:
    """What one test draws: its truth variation and its measurement settings."""

    inflow_end: float
    inflow_exponent: float
    inflow_level: float
    drag_coefficient: float
    initial_area_ratio: float
    snatch_fraction: float
    force_rate: float
    film_rate: float
    film_phase: float
    force_noise: float
    area_noise: float
    filling_time_error: float
    seed: list = field(default_factory=list)
    full_open_area_ratio: float = ELLIPSOIDAL.full_area_ratio
    drift_noise: float = 0.0
    drift_cutoff: float = 0.0


def _clipped(rng, sigma):
    return float(np.clip(rng.normal(0.0, sigma), -2 * sigma, 2 * sigma))


def _rng(seed: int, index: int):
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def draw(
    plan: Plan, index: int, seed: int = DEFAULT_SEED, truth: TruthModel = TRUTH, clean=False
):
    """The draws of test ``index``: variation of the truth and measurement settings.

    With ``clean`` the test keeps the central truth (no variation of phi, C_Dp or
    a(0)), has no measurement error, and is sampled finely: film at 64 frames per
    second from t = 0, the load cell at 6000 samples per estimated filling time
    (2-20 kHz), so that the sampled peak of a sharply ending fill is the model's.

    Returns
    -------
    tuple
        ``(Draw, numpy.random.Generator)``; the generator continues the test's own
        stream, for the measurement noise.
    """
    rng = _rng(seed, index)
    wind_tunnel = plan.kind == "wind_tunnel"
    d = Draw(
        inflow_end=truth.inflow_end * (1 + _clipped(rng, truth.spread_inflow_end)),
        inflow_exponent=truth.inflow_exponent
        * (1 + _clipped(rng, truth.spread_inflow_exponent)),
        inflow_level=_clipped(rng, truth.spread_inflow_level),
        drag_coefficient=DEFAULT_DRAG_COEFFICIENT * (1 + _clipped(rng, truth.spread_drag)),
        initial_area_ratio=truth.initial_area_ratio
        * math.exp(_clipped(rng, truth.spread_initial_area)),
        snatch_fraction=float(rng.uniform(*truth.snatch_fraction)),
        force_rate=float(
            rng.choice([1000.0, 2000.0] if wind_tunnel else [500.0, 1000.0, 2000.0])
        ),
        film_rate=float(
            rng.choice([48.0, 64.0] if wind_tunnel else [24.0, 32.0, 48.0, 64.0])
        ),
        film_phase=float(rng.uniform(0.0, 0.5)),
        force_noise=float(rng.uniform(0.005, 0.015)),
        area_noise=float(rng.uniform(0.02, 0.04)),
        filling_time_error=_clipped(rng, 0.02),
        seed=[seed, index],
    )
    if clean:
        estimated_tf = knacke_filling_time(plan.diameter_ft, plan.velocity_fps)  # [s]
        d = replace(
            d,
            inflow_end=truth.inflow_end,
            inflow_exponent=truth.inflow_exponent,
            inflow_level=0.0,
            drag_coefficient=DEFAULT_DRAG_COEFFICIENT,
            initial_area_ratio=truth.initial_area_ratio,
            force_noise=0.0,
            area_noise=0.0,
            filling_time_error=0.0,
            # film at the top of the realistic range; the load cell fast enough to
            # resolve the sharp end of a fill: 6000 samples per estimated t_f (8 D0/v_s)
            force_rate=float(np.clip(round(6000 / estimated_tf, -3), 2000, 20000)),
            film_rate=64.0,
            film_phase=0.0,  # the film, like the load cell, starts at t = 0
        )
    return d, rng


@dataclass(frozen=True)
class Realism:
    """Departures of a realistic record from the toolkit's own model.

    The shipped dataset's records keep Sp_max = 0.420 S0 and the noise levels of
    :func:`draw`; a realistic record instead has its own full-open area, film noise
    of a fixed 3 %, a load cell with white and low-frequency noise, and a recorded
    filling time with a 3 % error. The extra draws come from the test's second
    stream, ``SeedSequence(seed, spawn_key=(index, 1))``, so the first stream (and
    the draws of :func:`draw`) stay those of the shipped record.

    Attributes
    ----------
    full_open_area_ratio : tuple of float
        Range of Sp_max/S0 (uniform). [-]
    area_noise : float
        Relative standard deviation of a film reading. [-]
    force_noise : float
        White load-cell noise, standard deviation over the peak force. [-]
    drift_noise : float
        Low-frequency load-cell noise (second-order low-pass of white noise at
        ``drift_cycles`` per t_f), RMS over the peak force. [-]
    drift_cycles : tuple of float
        Range of the low-frequency noise's cut-off, in cycles per filling time. [-]
    filling_time_error : float
        Relative standard deviation of the recorded t_f (clipped at 2 sigma). [-]
    film_rates : tuple of float
        Frame rates drawn from. [1/s]
    """

    full_open_area_ratio: tuple[float, float] = (0.36, 0.48)
    area_noise: float = 0.03
    force_noise: float = 0.015
    drift_noise: float = 0.01
    drift_cycles: tuple[float, float] = (1.0, 3.0)
    filling_time_error: float = 0.03
    film_rates: tuple[float, ...] = (24.0, 32.0, 48.0, 64.0)


REALISTIC = Realism()


def realistic_draw(d: Draw, index: int, seed: int = DEFAULT_SEED, realism=REALISTIC):
    """The draws of a realistic record: ``d`` with the departures of ``realism``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, 1)))
    return replace(
        d,
        full_open_area_ratio=float(rng.uniform(*realism.full_open_area_ratio)),
        area_noise=realism.area_noise,
        force_noise=realism.force_noise,
        drift_noise=realism.drift_noise,
        drift_cutoff=float(rng.uniform(*realism.drift_cycles)),
        filling_time_error=_clipped(rng, realism.filling_time_error),
        film_rate=float(rng.choice(realism.film_rates)),
    )


def truth_inflow(d: Draw):
    """The test's inflow function phi(T) (a callable of T)."""

    def phi(T):
        T = np.asarray(T, dtype=float)
        shape = (
            d.inflow_end + (1 - d.inflow_end) * np.clip(1 - T, 0, None) ** d.inflow_exponent
        )
        return shape * (1 + d.inflow_level * np.minimum(T, 1.0))

    return phi


def _conditions(plan: Plan, truth: TruthModel, drag_coefficient=None, full_open=None):
    from parashock.atmosphere import air_density
    from parashock.conditions import Conditions

    d0 = plan.diameter_ft * FT
    s0 = math.pi * d0**2 / 4
    return Conditions(
        nominal_diameter=d0,
        suspended_mass=plan.weight_lbf * LBF / STANDARD_GRAVITY,
        snatch_velocity=plan.velocity_fps * FT,
        air_density=float(air_density(plan.altitude_ft * FT)),
        parachute_mass=truth.parachute_areal_mass * s0,
        trajectory="fixed" if plan.kind == "wind_tunnel" else "free",
        altitude=plan.altitude_ft * FT,
        full_open_area_ratio=full_open,
        **({} if drag_coefficient is None else {"drag_coefficient": drag_coefficient}),
    )


def truth_run(
    plan: Plan,
    d: Draw,
    truth: TruthModel = TRUTH,
    *,
    lines: bool = True,
    rtol: float = 1e-8,
):
    """The truth of one test: two-body continuity-mode solution on the sample times.

    Parameters
    ----------
    plan : Plan
    d : Draw
    truth : TruthModel, optional
    lines : bool, optional
        Elastic lines (the dataset's truth); ``False`` solves the single-body model.
    rtol : float, optional
        Tolerance of the integration.

    Returns
    -------
    ForwardResult
        History at the load cell's sample times from 0 to 1.5 t_f.
    """
    from parashock.forward.reference import solve
    from parashock.forward.twobody import nylon_lines
    from parashock.functions import InputFunctions
    from parashock.options import ModelOptions
    from parashock.physics.geometry import CanopyGeometry

    default_full = d.full_open_area_ratio == ELLIPSOIDAL.full_area_ratio
    conditions = _conditions(
        plan, truth, d.drag_coefficient, None if default_full else d.full_open_area_ratio
    )
    grid = np.round(np.linspace(0, 1, 201), 12)
    # continuity mode uses only phi (and Dp(0), given explicitly below)
    functions = InputFunctions(grid, np.ones_like(grid), truth_inflow(d)(grid))
    geometry = CanopyGeometry(
        conditions.nominal_diameter, full_area_ratio=d.full_open_area_ratio
    )
    options = ModelOptions(
        mode="continuity",
        initial_diameter=float(
            geometry.max_projected_diameter * math.sqrt(d.initial_area_ratio)
        ),
    )
    rate = d.force_rate

    def sample_times(tf):
        return np.arange(0, int(math.floor(1.5 * tf * rate)) + 1) / rate

    single = solve(functions, conditions, options, t_eval=sample_times, rtol=rtol)
    if not lines:
        return single
    # the snatch force as a fraction of the full-open drag q_s C_D0 S0
    q_full = (
        0.5
        * conditions.air_density
        * conditions.snatch_velocity**2
        * SNATCH_DRAG_COEFFICIENT
    )
    # the lines are rated for twice the opening force (of the single-body model)
    elastic = nylon_lines(
        conditions.nominal_diameter,
        conditions.suspended_mass,
        damping_ratio=truth.line_damping_ratio,
        initial_force=d.snatch_fraction * q_full * conditions.nominal_area,
        design_force=single.max_force,
        safety_factor=truth.line_safety_factor,
    )
    return solve(
        functions, conditions, options, lines=elastic, t_eval=sample_times, rtol=rtol
    )


def _round_sig(values, digits):
    values = np.asarray(values, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        exponent = np.floor(np.log10(np.abs(values)))
    exponent = np.where(np.isfinite(exponent), exponent, 0)
    scale = 10.0 ** (digits - 1 - exponent)
    return np.round(values * scale) / scale


def _measured_filling_time(tf_true: float, error: float) -> float:
    tf = tf_true * (1 + error)
    return round(tf, 2) if tf >= 0.5 else round(tf, 3)


def measure(
    plan: Plan, d: Draw, run, rng, truth: TruthModel = TRUTH, clean: bool = False
) -> TestRecord:
    """Turn a truth run into a record: load cell, film, and a measured t_f.

    Force: the truth plus Gaussian noise (``force_noise`` of the peak), through a
    second-order Butterworth low-pass at a fifth of the sample rate (causal,
    started at rest on the first sample), 5 significant digits in lbf. Area: film
    frames every 1/``film_rate`` s from a random phase, on the nearest force
    sample, the truth times (1 + N(0, ``area_noise``)), 4 significant digits in
    ft^2. Filling time: the truth (first Sp = Sp_max) times (1 + error), rounded to
    0.01 s (0.001 s below 0.5 s). ``clean``: the truth itself, unfiltered, at full
    precision, with the exact filling time.
    """
    from scipy.signal import butter, lfilter, lfilter_zi

    h = run.history
    t = h["t"].to_numpy()
    force = h["force"].to_numpy()
    noisy = force + rng.normal(0.0, d.force_noise * run.max_force, t.size)
    if d.drift_noise > 0:
        # low-frequency noise: white noise through a second-order low-pass at
        # drift_cutoff cycles per t_f, scaled to its RMS
        wn = min(2 * d.drift_cutoff / run.filling_time / d.force_rate, 0.99)
        bd, ad = butter(2, wn)
        drift = lfilter(bd, ad, rng.normal(0.0, 1.0, t.size + 4 * int(1 / wn)))
        drift = drift[-t.size :]
        noisy = noisy + d.drift_noise * run.max_force * drift / np.std(drift)
    b, a = butter(2, 0.4)  # cut-off fc = fs/5, i.e. Wn = fc / (fs/2) = 0.4
    filtered, _ = lfilter(b, a, noisy, zi=lfilter_zi(b, a) * noisy[0])
    force_lbf = force / LBF if clean else _round_sig(filtered / LBF, 5)
    frames = np.arange(d.film_phase, t[-1] * d.film_rate + 1) / d.film_rate
    index = np.unique(np.round(frames * d.force_rate).astype(int))
    index = index[index < t.size]
    area = np.full(t.size, np.nan)
    true_area = h["projected_area"].to_numpy()[index]
    area[index] = true_area * (1 + rng.normal(0.0, d.area_noise, index.size))
    area_ft2 = area / FT**2 if clean else _round_sig(area / FT**2, 4)
    if clean:
        tf = run.filling_time
    else:
        tf = _measured_filling_time(run.filling_time, d.filling_time_error)
    chute_lbf = run.conditions.parachute_mass * STANDARD_GRAVITY / LBF
    header = {
        "test_id": plan.test_id,
        "parachute": plan.parachute,
        "nominal_diameter": f"{plan.diameter_ft:g} ft",
        "suspended_weight": f"{plan.weight_lbf:g} lbf",
        "parachute_weight": f"{chute_lbf:.1f} lbf"
        if plan.diameter_ft >= 5
        else f"{chute_lbf:.3f} lbf",
        "snatch_velocity": f"{plan.velocity_fps:g} ft/s",
        "altitude": f"{plan.altitude_ft:g} ft",
        "filling_time": f"{tf!r} s" if clean else f"{tf:g} s",
        "trajectory_angle": "90 deg",
    }
    if plan.kind == "wind_tunnel":
        header["trajectory"] = "fixed"
    header["source"] = (
        f"parashock synthetic generator, seed {d.seed[0]}, test {d.seed[1]} "
        "(manufactured record, see datasets/usaf-synthetic/README.md)"
    )
    if plan.notes:
        header["notes"] = plan.notes
    times = t if clean else np.round(t, 6)
    columns = {
        "time": ("s", times),
        "force": ("lbf", force_lbf),
        "projected_area": ("ft^2", area_ft2),
    }
    return make_record(header, columns, source=plan.test_id)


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
    peak = run.max_force * (1 + _clipped(rng, 0.02))
    tf = _measured_filling_time(run.filling_time, d.filling_time_error)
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
        "max_force [lbf]": f"{_round_sig(peak / LBF, 4):g}",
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
    from parashock.io.record_csv import format_record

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
