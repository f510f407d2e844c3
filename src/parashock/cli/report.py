"""``parashock report``: a campaign's validation as one self-contained HTML page."""

from __future__ import annotations

from parashock.cli._common import register
from parashock.cli._extraction import extract_all
from parashock.cli.validate import add_validation_arguments, validation_run


def _configure(p):
    add_validation_arguments(
        p,
        "the report: one self-contained HTML file (figures inline, no network)",
        figures=False,
    )


def _run(args) -> int:
    import argparse

    from parashock.exceptions import ExtractionError
    from parashock.reports import report
    from parashock.reports.build import recorded_warnings

    with recorded_warnings() as caught:
        run = validation_run(args, "html", bands=True, unreefed=True)
        extractions, skipped = run.extractions, run.skipped
        if extractions is None:  # the tables' validation: each record's own functions
            # a record that does not extract is still validated: a warning, not an error
            lenient = argparse.Namespace(**{**vars(args), "skip_bad": True})
            try:
                extractions, bad = extract_all(
                    lenient, run.dataset.records, run.options, True
                )
            except ExtractionError as exc:
                extractions, bad = [], [("", f"no record extracted: {exc}")]
            skipped += bad
    result = report(
        run.dataset,
        functions=run.functions,
        mode=args.mode,
        loo=args.loo,
        baselines=run.baselines,
        units=args.units,
        out=args.out,
        options=run.options,
        level=args.level,
        validation=run.report,
        extractions=extractions,
        sources=run.tables,
        skipped=skipped,
        notes=run.notes,
        caught=caught,
        command=_command(args),
    )
    print(run.report.table1(args.units))
    print(f"{len(result.warnings)} warnings and notes in the report")
    return 0


def _command(args) -> str:
    """The command line that made the report: the datasets and each option changed."""
    import shlex

    from parashock.cli.app import build_parser

    sub = build_parser(["report"]).commands["report"]
    words = ["parashock", "report", *args.dataset]
    for action in sub._actions:
        if not action.option_strings or action.dest in ("help", "dataset"):
            continue
        value = getattr(args, action.dest, None)
        if value == action.default:
            continue
        words.append(action.option_strings[-1])
        if action.nargs != 0:
            words.append(str(value))
    return " ".join(shlex.quote(w) for w in words)


register(
    "report",
    "a campaign report: Table 1, each test, the functions, the warnings (one HTML file)",
    _configure,
    _run,
)
