"""Benchmark: batch forward solver against a loop of the reference solver.

10,000 cases spread over the paper's range (D0 3-100 ft, W 0.5-5400 lbf, v_s 50-360
ft/s, canopy loadings 0.05-1 lbf/ft^2, altitudes 0-10,000 ft) are solved by the
batch solver; a random sample of them is solved case by case by the reference
solver (solve_ivp, DOP853) in the same process, twice: at rtol 1e-10 (the tight
reference the batch solver's accuracy is measured against) and at the loosest
rtol of 1e-3 ... 1e-9 whose F_max error against that tight reference is no larger
than the batch solver's (the fair baseline: a loop that is only as accurate as
the batch). Prints cases per second of each, both ratios, and the agreements.

    python benchmarks/forward.py [--cases 10000] [--sample 40] [--mode prescribed_area]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from parashock.atmosphere import air_density
from parashock.conditions import Conditions
from parashock.data import shipped_functions_path
from parashock.forward.batch import solve_batch
from parashock.forward.reference import solve
from parashock.functions import InputFunctions, read_functions
from parashock.options import ModelOptions

FT, LBF, G = 0.3048, 4.4482216152605, 9.80665


def functions(mode: str = "prescribed_area") -> InputFunctions:
    """The shipped unique functions of a mode (an analytic pair without them)."""
    path = shipped_functions_path(mode)
    if path is not None:
        return read_functions(path)
    T = np.round(np.linspace(0, 1, 101), 12)
    return InputFunctions(T, 0.012 + 0.988 * T**2.2, 0.15 + 0.85 * (1 - T) ** 1.6)


def cases(n: int, seed: int = 2026) -> list[Conditions]:
    """n cases spread over the paper's range."""
    rng = np.random.default_rng(seed)
    d0 = np.exp(rng.uniform(np.log(3), np.log(100), n))
    loading = np.exp(rng.uniform(np.log(0.05), np.log(1.0), n))
    weight = np.clip(loading * np.pi * d0**2 / 4, 0.5, 5400)
    velocity = rng.uniform(50, 360, n)
    altitude = rng.uniform(0, 10_000, n) * FT
    rho = air_density(altitude)
    return [
        Conditions(
            nominal_diameter=d * FT,
            suspended_mass=w * LBF / G,
            snatch_velocity=v * FT,
            air_density=r,
            altitude=h,
        )
        for d, w, v, r, h in zip(d0, weight, velocity, rho, altitude, strict=True)
    ]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--sample", type=int, default=40)
    parser.add_argument(
        "--mode", default="prescribed_area", choices=("prescribed_area", "continuity")
    )
    args = parser.parse_args(argv)
    pair = functions(args.mode)
    options = ModelOptions(mode=args.mode)
    all_cases = cases(args.cases)
    start = time.perf_counter()
    batch = solve_batch(pair, all_cases, options, histories=False, errors="report")
    batch_time = time.perf_counter() - start
    sample = np.random.default_rng(7).choice(args.cases, size=args.sample, replace=False)
    start = time.perf_counter()
    reference = [solve(pair, all_cases[i], options) for i in sample]
    reference_time = time.perf_counter() - start
    batch_rate = args.cases / batch_time
    reference_rate = args.sample / reference_time
    tight = np.array([r.max_force for r in reference])
    batch_error = np.max(np.abs(batch.max_force[sample] - tight) / tight)
    matched = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        start = time.perf_counter()
        loose = [
            solve(pair, all_cases[i], options, rtol=rtol, atol=rtol * 1e-2) for i in sample
        ]
        loose_time = time.perf_counter() - start
        error = np.max(np.abs(np.array([r.max_force for r in loose]) - tight) / tight)
        if error <= batch_error:
            matched = (rtol, args.sample / loose_time, error)
            break

    def rel(key, scale=None):
        ours = getattr(batch, key)[sample]
        theirs = np.array([getattr(r, key) for r in reference])
        return np.max(np.abs(ours - theirs) / (theirs if scale is None else scale))

    tf_ref = np.array([r.filling_time for r in reference])

    print(f"mode                     {args.mode}")
    print(
        f"batch solver             {args.cases} cases in {batch_time:.2f} s: "
        f"{batch_rate:,.0f} cases/s ({len(batch.failures)} failed)"
    )
    print(
        f"reference loop           {args.sample} cases in {reference_time:.2f} s: "
        f"{reference_rate:,.2f} cases/s"
    )
    print(f"throughput ratio         {batch_rate / reference_rate:,.0f}x (tight reference)")
    if matched is not None:
        rtol, rate, error = matched
        print(
            f"matched-accuracy loop    rtol {rtol:g}: {rate:,.2f} cases/s, F_max error "
            f"{error:.1e} <= the batch's {batch_error:.1e}"
        )
        print(f"throughput ratio         {batch_rate / rate:,.0f}x (matched accuracy)")
    print(
        f"max rel. difference      F_max {rel('max_force'):.1e}, t_f "
        f"{rel('filling_time'):.1e}, peak time {rel('peak_time', tf_ref):.1e} (of t_f)"
    )


if __name__ == "__main__":
    main()
