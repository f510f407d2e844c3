"""Benchmark: batch forward solver against per-case loops of solve_ivp.

10,000 cases spread over the paper's range (D0 3-100 ft, W 0.5-5400 lbf, v_s 50-360
ft/s, canopy loadings 0.05-1 lbf/ft^2, altitudes 0-10,000 ft) are solved by the
batch solver. A random sample of them is solved case by case, in the same process:

- by the package's reference solver (solve_ivp, DOP853) at rtol 1e-12: the truth
  every accuracy below is measured against (at its default rtol of 1e-10 its F_max
  is off by up to 2e-7 in continuity mode, where a peak just before T = 1 is
  sensitive to t_f; at 1e-12 it agrees with the two methods below to 4e-8);
- by the fair baseline (``plainfloat.PlainCase``): solve_ivp with a plain-float
  right-hand side and Brent's root to the integration's own tolerance, checked at
  rtol 1e-12 to be the same model (F_max and t_f within 1e-7 of the truth: 3e-13
  in prescribed_area mode, 4e-8 in continuity mode, where a peak at T ~ 0.98 moves
  by 100 times the error of t_f; another model would differ by 1e-3); timed at
  rtol 1e-10, the reference solver's default (the tight ratio), and at the loosest
  rtol of 1e-3 ... 1e-12, with DOP853 or RK45 (to 1e-8) whichever is faster, whose F_max and
  t_f errors are no larger than the batch solver's (the matched-accuracy ratio: a
  loop only as accurate as the batch).

The batch solver runs on its compiled kernel (the default engine) and, on the same
cases in the same process, on the numpy path it is tested against (``--engine numpy``
of the command line): the speed-up line is the ratio of the two, and their largest
difference is printed. A fifth of the cases also runs on the numpy path with the
one-phase filling-time iteration (``search_steps=0``), the batch solver's path
before its kernel and its two-phase iteration: the ratio to it is the speed-up of
both. Both run on one core (``--threads``: the kernel's threads).

Prints cases per second of each (the best of ``--repeat`` runs), the ratios, and
the agreements.

    python benchmarks/forward.py [--cases 10000] [--sample 40] [--mode prescribed_area]
                                 [--threads 1] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from plainfloat import PlainCase

from parashock.conditions import Conditions
from parashock.data import shipped_functions_path
from parashock.forward.batch import solve_batch
from parashock.forward.reference import solve
from parashock.functions import InputFunctions
from parashock.io.tables import read_functions
from parashock.options import ModelOptions
from parashock.synth.ranges import paper_range_cases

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
    return paper_range_cases(n, seed)


def _loop(pair, sample_cases, options, rtol, method):
    """(seconds, F_max, t_f) of the plain-float loop over the sample."""
    start = time.perf_counter()
    out = [PlainCase(pair, c, options, rtol, method).solve() for c in sample_cases]
    elapsed = time.perf_counter() - start
    return elapsed, np.array([o[0] for o in out]), np.array([o[2] for o in out])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--sample", type=int, default=40)
    parser.add_argument(
        "--mode", default="prescribed_area", choices=("prescribed_area", "continuity")
    )
    parser.add_argument("--threads", type=int, default=1, help="the kernel's threads")
    parser.add_argument("--repeat", type=int, default=3, help="runs timed of each")
    args = parser.parse_args(argv)
    import numba

    from parashock.forward.batch import compile_kernel

    numba.set_num_threads(args.threads)
    compile_kernel()  # compiled (or loaded from the cache) before the clock starts
    pair = functions(args.mode)
    options = ModelOptions(mode=args.mode)
    all_cases = cases(args.cases)

    def best(cases_, repeat=args.repeat, **kwargs):
        """The result and the best time of ``repeat`` runs (the machine's other work
        only ever adds to a run's time)."""
        seconds = np.inf
        for _ in range(repeat):
            start = time.perf_counter()
            result = solve_batch(
                pair, cases_, options, histories=False, errors="report", **kwargs
            )
            seconds = min(seconds, time.perf_counter() - start)
        return result, seconds

    batch, batch_time = best(all_cases)
    batch_rate = args.cases / batch_time
    numpy_batch, numpy_time = best(all_cases, engine="numpy")
    numpy_rate = args.cases / numpy_time
    # the numpy path with the one-phase filling-time iteration (search_steps=0): the
    # batch solver's path before the compiled kernel and the search (its peak search
    # apart), on a fifth of the cases (it is the slow one)
    share = all_cases[: max(1, args.cases // 5)]
    one_phase, one_phase_time = best(share, engine="numpy", search_steps=0)
    one_phase_rate = len(share) / one_phase_time
    both = np.isfinite(one_phase.filling_time) & np.isfinite(
        batch.filling_time[: len(share)]
    )
    phases_differ = np.max(
        np.abs(one_phase.filling_time[both] / batch.filling_time[: len(share)][both] - 1)
    )
    passes = (
        batch.info["filling_time_evaluations"].mean(),
        batch.info["filling_time_search_evaluations"].mean(),
        one_phase.info["filling_time_evaluations"].mean(),
    )
    ok = np.isfinite(numpy_batch.max_force)
    engines_differ = max(
        np.max(np.abs(batch.max_force[ok] / numpy_batch.max_force[ok] - 1)),
        np.max(np.abs(batch.filling_time[ok] / numpy_batch.filling_time[ok] - 1)),
        np.max(
            np.abs(batch.peak_time[ok] - numpy_batch.peak_time[ok])
            / numpy_batch.filling_time[ok]
        ),
    )
    sample = np.random.default_rng(7).choice(args.cases, size=args.sample, replace=False)
    sample_cases = [all_cases[i] for i in sample]
    start = time.perf_counter()
    reference = [solve(pair, c, options, rtol=1e-12, atol=1e-14) for c in sample_cases]
    reference_rate = args.sample / (time.perf_counter() - start)
    f_ref = np.array([r.max_force for r in reference])
    tf_ref = np.array([r.filling_time for r in reference])

    def error(f, tf):
        return max(np.max(np.abs(f / f_ref - 1)), np.max(np.abs(tf / tf_ref - 1)))

    batch_error = error(batch.max_force[sample], batch.filling_time[sample])
    _, f_check, tf_check = _loop(pair, sample_cases, options, 1e-12, "DOP853")
    same_model = error(f_check, tf_check)
    if same_model > 1e-7:
        raise SystemExit(
            f"the plain-float baseline disagrees with the reference solver by "
            f"{same_model:.1e} at rtol 1e-12: it is not the same model"
        )
    tight_time, f_tight, tf_tight = _loop(pair, sample_cases, options, 1e-10, "DOP853")
    tight_error = error(f_tight, tf_tight)
    tight_rate = args.sample / tight_time
    matched = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
        found = []
        # RK45 (fifth order) below rtol 1e-8 takes many times DOP853's steps
        for method in ("RK45", "DOP853") if rtol >= 1e-8 else ("DOP853",):
            seconds, f, tf = _loop(pair, sample_cases, options, rtol, method)
            if error(f, tf) <= batch_error:
                found.append((args.sample / seconds, method, error(f, tf)))
        if found:
            matched = (rtol, *max(found))
            break

    def rel(key, scale=None):
        ours = getattr(batch, key)[sample]
        theirs = np.array([getattr(r, key) for r in reference])
        return np.max(np.abs(ours - theirs) / (theirs if scale is None else scale))

    print(f"mode                     {args.mode}")
    print(
        f"batch solver             {args.cases} cases in {batch_time:.2f} s: "
        f"{batch_rate:,.0f} cases/s ({len(batch.failures)} failed); F_max, t_f error "
        f"{batch_error:.1e} (compiled kernel, {args.threads} thread(s))"
    )
    print(
        f"numpy path               {numpy_rate:,.0f} cases/s; speed-up of the kernel "
        f"{batch_rate / numpy_rate:.1f}x; largest difference (F_max, t_f, peak time of "
        f"t_f) {engines_differ:.1e}, failures the same: "
        f"{batch.failures == numpy_batch.failures}"
    )
    print(
        f"numpy path, one phase    {one_phase_rate:,.0f} cases/s ({len(share)} cases, "
        f"search_steps=0); speed-up of the kernel {batch_rate / one_phase_rate:.1f}x; "
        f"t_f within {phases_differ:.1e} of the two-phase iteration's"
    )
    print(
        f"filling-time passes      {passes[0]:.2f} fine + {passes[1]:.2f} search at one "
        f"step an interval a case (one phase: {passes[2]:.2f} fine)"
    )
    print(
        f"reference solver loop    rtol 1e-12: {reference_rate:,.2f} cases/s (numpy "
        "right-hand side; the truth)"
    )
    print(f"plain-float loop         rtol 1e-12: within {same_model:.1e} of the truth")
    print(
        f"plain-float loop, tight  rtol 1e-10: {tight_rate:,.2f} cases/s, error "
        f"{tight_error:.1e}"
    )
    print(f"throughput ratio         {batch_rate / tight_rate:,.0f}x (tight)")
    if matched is None:
        print("matched-accuracy loop    no rtol of 1e-3 ... 1e-12 matches the batch")
    else:
        rtol, rate, method, err = matched
        print(
            f"plain-float loop, matched rtol {rtol:g} ({method}): {rate:,.2f} cases/s, "
            f"error {err:.1e} <= the batch's"
        )
        print(f"throughput ratio         {batch_rate / rate:,.0f}x (matched accuracy)")
    print(
        f"max rel. difference      F_max {rel('max_force'):.1e}, t_f "
        f"{rel('filling_time'):.1e}, peak time {rel('peak_time', tf_ref):.1e} (of t_f)"
    )


if __name__ == "__main__":
    main()
