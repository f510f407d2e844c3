"""Benchmark: peak memory of ``parashock extract`` on a long, densely sampled record.

A shipped record is resampled to a load-cell rate that gives ``--rows`` samples
(2 million by default: 20 s at 100 kHz, the size of a raw acquisition log), its
film kept at the original frames. ``parashock extract`` runs on it in a child
process, and on the original record in another child as the baseline: the
interpreter and the libraries it imports take the same memory whatever the record,
so the figure that scales with the record is the difference of the two peaks.
Prints the file size, both peak resident set sizes, and their ratios to the file
size (target: the record's share below 5x the file size).

    python benchmarks/memory.py [--rows 2000000] [--record ID]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from parashock.data import find_dataset
from parashock.io.record_csv import read_record

MB = 1024.0**2


def write_long_record(record, rows: int, path: Path) -> None:
    """The record's force on ``rows`` evenly spaced times; film at its own frames."""
    t = record.table["time"].to_numpy()
    force = record.table["force"].to_numpy()
    keep = np.isfinite(force)
    times = np.linspace(t[0], t[-1], rows)
    dense = np.interp(times, t[keep], force[keep])
    area = np.full(rows, np.nan)
    film = np.isfinite(record.table["projected_area"].to_numpy())
    frames = np.searchsorted(times, t[film])
    area[np.clip(frames, 0, rows - 1)] = record.table["projected_area"].to_numpy()[film]
    lines = [
        "# parashock record v1",
        *(f"# {k}: {v}" for k, v in record.header.items()),
        f"time [s],force [{record.units['force']}],"
        f"projected_area [{record.units['projected_area']}]",
    ]
    with path.open("w") as out:
        out.write("\n".join(lines) + "\n")
        block = 200_000
        for start in range(0, rows, block):
            stop = min(start + block, rows)
            cells = np.char.add(
                np.char.add(
                    np.char.add(np.char.mod("%.9g", times[start:stop]), ","),
                    np.char.mod("%.6g", dense[start:stop]),
                ),
                ",",
            )
            area_cells = np.where(
                np.isfinite(area[start:stop]),
                np.char.mod("%.5g", np.nan_to_num(area[start:stop])),
                "",
            )
            out.write("\n".join(np.char.add(cells, area_cells)) + "\n")


def peak_rss(args: list[str]) -> float:
    """Peak resident set size of a child process running ``args``. [MiB]"""
    child = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(args)} failed: {child.stderr.read().decode()}")
    return usage.ru_maxrss * 1024 / MB


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=2_000_000)
    parser.add_argument("--record", default="028ft-200lb-225fps-A")
    args = parser.parse_args(argv)
    source = find_dataset("usaf-synthetic") / f"{args.record}.csv"
    record = read_record(source)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        long_path = tmp / "long" / source.name
        long_path.parent.mkdir()
        write_long_record(record, args.rows, long_path)
        size = long_path.stat().st_size / MB
        command = [sys.executable, "-m", "parashock", "extract"]
        base = peak_rss([*command, str(source), "--out", str(tmp / "small-out")])
        peak = peak_rss([*command, str(long_path), "--out", str(tmp / "long-out")])
    share = peak - base
    print(f"record: {args.record} resampled to {args.rows:,} rows, {size:.1f} MiB")
    small = source.stat().st_size / 1024
    print(f"peak RSS, original record ({small:.0f} KiB): {base:.0f} MiB")
    print(f"peak RSS, long record: {peak:.0f} MiB ({peak / size:.1f}x the file)")
    print(
        f"the long record's share: {share:.0f} MiB ({share / size:.2f}x the file; "
        "target < 5x)"
    )


if __name__ == "__main__":
    main()
