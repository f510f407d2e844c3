"""Benchmark: extraction of the realistic records, the paper's and the joint one.

Times, in one process on ``datasets/usaf-realistic`` (or ``--dataset``, e.g.
``usaf-synthetic``, the 43 records of the shipped tables): the paper's extraction of
every record, the same with its 200-resample bootstrap bands, the joint extraction
record by record (``extract``), and all records' joint fits in lockstep
(``extract_many``, what the command line runs). The lockstep ratio is against the
record-by-record loop of the same fits, whose results it equals (checked here). The
lockstep joint extraction is then timed again on the batch solver's numpy path
(``--engine numpy``, the reference of its compiled kernel): the kernel's speed-up,
and how far the extracted functions move between the engines. Last, the load's
equation of motion of every record's paper extraction: its fixed RK4 steps against
``solve_ivp`` (DOP853) at rtol 1e-11, the integration it replaced, and at 1e-13.

    python benchmarks/extraction.py [--records N] [--dataset NAME]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import parashock as ps
from parashock.data import find_dataset


def _timed(function):
    start = time.perf_counter()
    out = function()
    return out, time.perf_counter() - start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=None, help="the first N records")
    parser.add_argument("--dataset", default="usaf-realistic", help="a shipped dataset")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    from parashock.forward.batch import compile_kernel
    from parashock.forward.compiled import set_engine

    compile_kernel()  # compiled (or loaded from the cache) before the clock starts
    records = ps.read_dataset(find_dataset(args.dataset)).records[: args.records]
    n = len(records)
    _, paper = _timed(lambda: [ps.extract(r, method="paper") for r in records])
    _, banded = _timed(lambda: [ps.extract(r, method="paper", bands=True) for r in records])
    alone, one_by_one = _timed(lambda: [ps.extract(r, method="joint") for r in records])
    together, lockstep = _timed(lambda: ps.extract_many(records, method="joint"))
    same = all(
        np.array_equal(a.table["inflow_ratio"], b.table["inflow_ratio"])
        for a, b in zip(alone, together, strict=True)
    )
    print(f"records                       {n} (datasets/{args.dataset})")
    print(f"paper extraction              {paper:7.2f} s  ({paper / n:.3f} s a record)")
    print(
        f"paper, 200-resample bands     {banded:7.2f} s  ({banded / n:.3f} s a record, "
        f"bands {(banded - paper) / n:.3f} s)"
    )
    print(
        f"joint, record by record       {one_by_one:7.2f} s  "
        f"({one_by_one / n:.2f} s a record)"
    )
    print(
        f"joint, in lockstep            {lockstep:7.2f} s  ({lockstep / n:.2f} s a record)"
    )
    print(
        f"lockstep speed-up             {one_by_one / lockstep:7.1f}x "
        f"(results equal: {same})"
    )
    set_engine("numpy")
    try:
        reference, numpy_time = _timed(lambda: ps.extract_many(records, method="joint"))
    finally:
        set_engine("numba")
    moved = max(
        float(np.max(np.abs(a.table["inflow_ratio"] / b.table["inflow_ratio"] - 1)))
        for a, b in zip(together, reference, strict=True)
    )
    print(
        f"joint, in lockstep, numpy     {numpy_time:7.2f} s  (the compiled kernel "
        f"{numpy_time / lockstep:.1f}x faster; phi(T) within {moved:.1e})"
    )
    _load_equation(records)


def _load_equation(records) -> None:
    """The load equation's RK4 steps against solve_ivp on every record's inputs."""
    from parashock.extraction import steps
    from parashock.extraction.velocity import impulse_velocity, reference_load_velocity

    calls = []

    def spy(*args, **kwargs):
        calls.append((args, kwargs))
        return impulse_velocity(*args, **kwargs)

    steps.impulse_velocity = spy
    try:
        for record in records:
            ps.extract(record, method="paper")
    finally:
        steps.impulse_velocity = impulse_velocity
    rk4, fixed = _timed(lambda: [impulse_velocity(*a, **k) for a, k in calls])

    def reference(rtol):
        return [
            reference_load_velocity(
                T,
                fit,
                c,
                filling_time=k["filling_time"],
                area=k["area"],
                options=k["options"],
                rtol=rtol,
            )
            for (T, fit, c), k in calls
        ]

    for rtol in (1e-11, 1e-13):
        ref, ivp = _timed(lambda rtol=rtol: reference(rtol))
        moved = max(
            float(np.max(np.abs(a.velocity / b.velocity - 1)))
            for a, b in zip(rk4, ref, strict=True)
        )
        print(
            f"load equation, RK4 steps      {fixed:7.2f} s  against solve_ivp at rtol "
            f"{rtol:.0e} {ivp:.2f} s: {ivp / fixed:.0f}x faster, v within {moved:.1e}"
        )


if __name__ == "__main__":
    main()
