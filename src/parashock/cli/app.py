"""The parser of the ``parashock`` command line and its entry point, :func:`main`.

Exit status 0 on success, 2 for bad arguments or bad input with one line on stderr
naming the file and field; a user's mistake never prints a traceback. A failure
on valid input (a solver or a fit) is 1, an interruption (Ctrl-C) 130.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Collection
from pathlib import Path

from parashock.cli._common import COMMANDS, PROG, count
from parashock.exceptions import InputError, ParashockError
from parashock.interrupts import check, interrupted, remembering

__all__ = ["build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser(configured: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser with every registered command.

    Parameters
    ----------
    configured : collection of str, optional
        The commands whose options are added (the others are listed with their
        help): a run needs its command's only, and so does not load the modules
        that the other commands' options come from. Default: every command's.

    Returns
    -------
    argparse.ArgumentParser
        The parser; its ``commands`` maps each command's name to its subparser.
    """
    from parashock._version import __version__

    parser = _Parser(
        prog=PROG,
        description="Parachute opening-shock analysis: input functions from test "
        "records, force histories of new designs.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    parser.commands = {}
    for name, (help_text, configure, _) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        parser.commands[name] = p
        if configured is not None and name not in configured:
            continue
        configure(p)
        p.add_argument(
            "--strict",
            action="store_true",
            help="treat implausible values (outside the documented ranges) as errors",
        )
        p.add_argument(
            "--engine",
            choices=("numba", "numpy"),
            default=None,
            help="the batch solver's engine: the compiled kernel (numba, the default) "
            "or the numpy path it is tested against (numpy); also PARASHOCK_ENGINE",
        )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status.

    0 on success, 2 on bad input (one line naming the file and field), 1 when a
    solver or a fit fails on valid input, 130 on Ctrl-C (one line, at any moment:
    while the parser is built, the modules load, a Dask cluster starts or works).
    """
    try:
        with remembering():
            status = _main(argv)
            check()  # a Ctrl-C that a library's callback dropped: the run is over
            return status
    except KeyboardInterrupt:
        return _interrupted()
    except Exception:
        # a Ctrl-C that a library turned into another error (numba's compiled code,
        # interrupted while it loads from its cache, raises SystemError)
        if interrupted():
            return _interrupted()
        raise


def _interrupted() -> int:
    """The one line of an interrupted run, and its status."""
    import logging

    # the run ends here: nothing left of it (a cluster's tasks collected at exit)
    # may log after this line
    for name in ("asyncio", "distributed"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    print(f"{PROG}: interrupted", file=sys.stderr)
    return 130


def _main(argv: list[str] | None) -> int:
    # the commands only write figures to files: the headless backend, unless the
    # user chose one
    os.environ.setdefault("MPLBACKEND", "Agg")
    words = sys.argv[1:] if argv is None else argv
    # the command is the first word that is not an option (the program's own
    # options, --help and --version, take no value): only its options are added
    command = next((w for w in words if not w.startswith("-")), None)
    parser = build_parser([command] if command else [])
    args, unknown = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if unknown:  # named by the command they were given to
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    _, _, run = COMMANDS[args.command]
    from parashock.exceptions import PlausibilityWarning

    if args.engine is not None:  # this process's, and its Dask workers'
        from parashock.forward.compiled import set_engine

        set_engine(args.engine)

    try:
        return _run_with_warnings(run, args)
    except PlausibilityWarning as exc:  # --strict (or a caller's filter)
        message = " ".join(str(exc).split())
        print(f"{PROG} {args.command}: error: {message}", file=sys.stderr)
        return 2
    except ParashockError as exc:
        check()  # an interruption that became this error: main's one line
        # bad input: 2; valid input on which a solver or a fit failed: 1
        bad_input = isinstance(exc, InputError)
        message = " ".join(str(exc).split())
        word = "error" if bad_input else "failed"
        print(f"{PROG} {args.command}: {word}: {message}", file=sys.stderr)
        return 2 if bad_input else 1
    except BrokenPipeError:  # the reader of the output went away (| head): no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


def _run_with_warnings(run, args) -> int:
    """``run(args)`` with every warning shown as one line of the command's.

    With ``--strict``, a plausibility warning is raised as an error instead.
    """
    import warnings

    from parashock.exceptions import ParashockWarning, PlausibilityWarning
    from parashock.io.atomic import watch_outputs

    def one_line(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if not issubclass(category, ParashockWarning):  # another library's, one line
            text = f"{category.__name__} ({Path(filename).name}:{lineno}): {text}"
        print(f"{PROG} {args.command}: warning: {text}", file=sys.stderr)

    with warnings.catch_warnings(), watch_outputs(_reporter(args)):
        warnings.showwarning = one_line
        if args.strict:
            warnings.simplefilter("error", PlausibilityWarning)
        return run(args)


def _reporter(args):
    """Report every file a run writes, one line each.

    ``wrote FILE``, or ``wrote N files to FOLDER`` for a folder's, on stdout; on
    stderr when stdout is JSON.
    """

    def report(files, folders) -> None:
        stream = sys.stderr if getattr(args, "json", False) else sys.stdout
        for path in files:
            print(f"wrote {path}", file=stream)
        for folder, written in folders.items():
            print(f"wrote {count(len(written), 'file')} to {folder}", file=stream)

    return report
