"""Benchmark: sweep throughput in process and on 1 and 2 local Dask workers; memory.

A Monte Carlo dispersion of a 35 ft, 600 lbf, 250 ft/s design (weight, snatch
velocity, altitude and canopy size drawn; LHS) is swept in one process (no cluster,
the baseline), then on local Dask clusters of 1 and 2 worker processes, writing
Parquet chunk by chunk. Prints cases per second, cases per second per worker, the
speed-up from 1 to 2 workers, that the rows are identical, and the peak resident
memory of the process (and of each worker) for the in-process run.

    python benchmarks/sweep.py [--cases 100000] [--chunk 4096] [--mode prescribed_area]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import pandas as pd

from parashock.data import shipped_functions_path
from parashock.functions import read_functions
from parashock.options import ModelOptions
from parashock.sweeps import read_spec, sweep

SPEC = """
cases = {cases}
seed = 2026
sampling = "lhs"

[nominal]
nominal_diameter = "35 ft"
suspended_weight = "600 lbf"
snatch_velocity = "250 ft/s"
altitude = "5000 ft"

[vary.suspended_weight]
distribution = "normal"
std = "60 lbf"

[vary.snatch_velocity]
distribution = "uniform"
low = "200 ft/s"
high = "300 ft/s"

[vary.altitude]
distribution = "triangular"
low = "2000 ft"
mode = "5000 ft"
high = "9000 ft"

[vary.nominal_diameter]
distribution = "list"
values = ["32 ft", "35 ft", "38 ft"]
"""


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100_000)
    parser.add_argument("--chunk", type=int, default=4096)
    parser.add_argument("--mode", default="prescribed_area")
    args = parser.parse_args(argv)
    pair = read_functions(shipped_functions_path(args.mode))
    options = ModelOptions(mode=args.mode)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec_path = tmp / "spec.toml"
        spec_path.write_text(SPEC.format(cases=args.cases))
        spec = read_spec(spec_path)
        runs = {}
        for label, workers in (("in process", None), ("1 worker", 1), ("2 workers", 2)):
            out = tmp / f"{label.replace(' ', '-')}.parquet"
            start = time.perf_counter()
            if workers is None:
                sweep(pair, spec=spec, options=options, out=out, chunk=args.chunk)
                memory = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            else:
                _run_on_cluster(pair, spec, options, out, args.chunk, workers)
            runs[label] = (time.perf_counter() - start, out)
            if workers is None:
                print(f"peak RSS of the in-process sweep: {memory:.0f} MiB")
        base = pd.read_parquet(runs["in process"][1])
        for label, (seconds, out) in runs.items():
            rate = args.cases / seconds
            workers = 2 if label.startswith("2") else 1
            same = pd.read_parquet(out).equals(base)
            print(
                f"{label:11s} {args.cases:,} cases in {seconds:7.1f} s: "
                f"{rate:8,.0f} cases/s, {rate / workers:6,.0f} per worker, "
                f"rows identical: {same}"
            )
        one, two = runs["1 worker"][0], runs["2 workers"][0]
        print(f"speed-up from 1 to 2 workers: {one / two:.2f}x")
        per_case = runs["in process"][0] / args.cases
        print(f"10^6 cases in process at this rate: {per_case * 1e6 / 60:.1f} min")


def _run_on_cluster(pair, spec, options, out, chunk, workers) -> None:
    """A local cluster started (and timed) with the sweep; 1 worker keeps 1 core."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        sweep(
            pair,
            spec=spec,
            options=options,
            out=out,
            chunk=chunk,
            scheduler=client.scheduler.address,
        )
        usage = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        peak = max(usage.values()) / 1024
        print(f"peak RSS of a worker ({workers} workers): {peak:.0f} MiB")


if __name__ == "__main__":
    main()
