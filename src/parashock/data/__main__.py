"""Regenerate the shipped unique functions from a dataset (default: the reference one).

    python -m parashock.data [DATASET] [--out DIR]

Runs ``parashock derive DATASET --method fit --mode MODE --intervals`` for each
forward mode and writes the tables into DIR (default: this package's data folder).
The interval data (the pair derived without each of the 30 groups of test
conditions) take one fit per group, about 2 and 6 minutes (prescribed_area, continuity)
on one core; ``--no-intervals`` leaves them out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from parashock.data import SHIPPED_FUNCTIONS, SHIPPED_METHOD


def main(argv=None) -> int:
    """Derive every shipped table; return the exit status."""
    from parashock.cli import main as cli

    parser = argparse.ArgumentParser(prog="python -m parashock.data", description=__doc__)
    parser.add_argument("dataset", nargs="?", default="datasets/usaf-synthetic")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument(
        "--mode",
        choices=tuple(SHIPPED_FUNCTIONS),
        default=None,
        help="regenerate only this mode's table",
    )
    parser.add_argument(
        "--no-intervals",
        action="store_true",
        help="the pair only, without the CV+ interval data",
    )
    args = parser.parse_args(argv)
    for mode, path in SHIPPED_FUNCTIONS.items():
        if args.mode is not None and mode != args.mode:
            continue
        target = path if args.out is None else args.out / path.name
        status = cli(
            [
                "derive",
                args.dataset,
                "--method",
                SHIPPED_METHOD,
                "--mode",
                mode,
                "--out",
                str(target),
                *([] if args.no_intervals else ["--intervals"]),
            ]
        )
        if status:
            return status
    return 0


if __name__ == "__main__":
    sys.exit(main())
