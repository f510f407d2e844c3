"""The ``parashock`` command line.

Exit status 0 on success, 2 for bad arguments or bad input with one line on stderr
naming the file and field; a user's mistake never prints a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from parashock.exceptions import ParashockError

__all__ = ["main", "build_parser"]

PROG = "parashock"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message}\n")


class UsageError(ParashockError):
    """A command-line argument that is missing or malformed."""


_COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable]] = {}


def register(name: str, help_text: str, configure, run) -> None:
    """Register a sub-command: ``configure(parser)`` adds its options, ``run(args)``."""
    _COMMANDS[name] = (help_text, configure, run)


def _add_units(parser):
    parser.add_argument(
        "--units",
        choices=("imperial", "si"),
        default="imperial",
        help="units of what is written (default imperial: ft, lbf, ft/s, s)",
    )


# ----------------------------------------------------------------------------- convert


def _configure_convert(p):
    p.add_argument(
        "dataset", nargs="+", help="record CSVs, test matrices, folders, .h5 files"
    )
    p.add_argument("--out", required=True, help="FILE.h5 or a folder of CSVs")


def _run_convert(args) -> int:
    from parashock.io import read_dataset, write_dataset

    dataset = read_dataset(args.dataset)
    written = write_dataset(dataset, Path(args.out))
    print(
        f"wrote {len(dataset.records)} records and {len(dataset.matrices)} test matrices "
        f"to {args.out} ({len(written)} file{'s' if len(written) != 1 else ''})"
    )
    return 0


register(
    "convert",
    "convert a dataset between a folder of CSVs and one HDF5 file",
    _configure_convert,
    _run_convert,
)


# ------------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered command."""
    from parashock import __version__

    parser = _Parser(
        prog=PROG,
        description="Parachute opening-shock analysis: input functions from test "
        "records, force histories of new designs.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_text, configure, _) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        configure(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    _, _, run = _COMMANDS[args.command]
    try:
        return run(args)
    except ParashockError as exc:
        message = " ".join(str(exc).split())
        print(f"{PROG} {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
