"""The forms of ``parashock import`` besides one test, and what they share.

A campaign (``--manifest TESTS.csv``), every opening of a whole-flight log
(``--event all``), the openings' list (``--list-events``); the record folder's
checks and the whole-log figure.
"""

from __future__ import annotations

from pathlib import Path

from parashock.cli._common import (
    UsageError,
    check_kind,
    check_outputs,
    count,
    print_skipped,
)

__all__ = [
    "import_manifest",
    "list_events",
    "import_all",
    "required_out",
    "figure_path",
    "log_figure",
]


def import_manifest(args, options, fields) -> int:
    """``--manifest TESTS.csv``: a campaign into a folder or FILE.h5."""
    from parashock.ingest import import_campaign

    if args.force or args.film or args.conditions:
        raise UsageError("give --manifest, or --force/--film/--conditions, not both")
    for flag in ("event", "list_events", "plot", "window"):
        if getattr(args, flag):
            raise UsageError(
                f"--{flag.replace('_', '-')} goes with --force LOG (a manifest row "
                "names its own event)"
            )
    out = required_out(args)
    defaults = {
        k: v
        for k, v in options.items()
        if v not in (None, False)
        and not (k == "acceleration_kind" and v == "specific-force")
    }
    if fields:
        raise UsageError("header keys go in each test's sheet with --manifest")
    manifest = Path(args.manifest)
    records, failures = import_campaign(
        manifest, skip_bad=args.skip_bad, progress=True, **defaults
    )
    inputs = [manifest, *_manifest_inputs(manifest)]
    _write_campaign(records, out, inputs)
    print_skipped([(f"{manifest} line {line}", why) for line, why in failures])
    print(f"imported {count(len(records), 'record')}")
    return 0


def required_out(args) -> Path:
    """``--out``, which every form but ``--list-events`` needs."""
    if not args.out:
        raise UsageError("expected --out (a RECORD.csv, or a DIR)")
    return Path(args.out)


def figure_path(text) -> Path:
    """A figure's path, its format from its suffix (PNG, SVG or PDF)."""
    check_kind("--plot", text, "figure")
    return Path(text)


def log_figure(log, events, path: Path):
    """A writer of the whole-log figure, for commit_outputs."""
    form = path.suffix.lower().lstrip(".")

    def write(tmp: Path) -> None:
        from parashock.plots._common import plt
        from parashock.plots.log_plots import plot_log

        fig = plot_log(log, highlight=[e.number for e in events if e is not None])
        try:
            fig.savefig(tmp, format=form, dpi=120)
        finally:
            plt.close(fig)

    return write


def _scan_options(options) -> dict:
    drop = ("time_zero", "tare", "frame_rate", "frame_zero", "skip_bad_frames")
    return {k: v for k, v in options.items() if k not in drop}


def list_events(args, options, fields) -> int:
    """``--list-events``: the openings found in the log; only ``--plot`` is written."""
    from parashock.ingest.importer import scan_log

    if args.plot:
        check_outputs(
            [Path(args.plot)], [p for p in (args.force, args.film, args.conditions) if p]
        )
    log = scan_log(args.force, args.conditions, fields=fields, **_scan_options(options))
    if not log.events:
        from parashock.ingest.importer import no_opening_error

        raise no_opening_error(log)
    print(log.table_text())
    print(
        f"{count(len(log.events), 'opening')} in {args.force} (clock {log.clock.name}); "
        "nothing written" + (f" but {args.plot}" if args.plot else "")
    )
    if args.plot:
        from parashock.io.atomic import commit_outputs

        commit_outputs({Path(args.plot): log_figure(log, [], Path(args.plot))})
    return 0


def import_all(args, options, fields, out: Path) -> int:
    """``--event all``: one record per opening of the log into the folder ``out``."""
    from parashock.ingest.importer import import_events
    from parashock.io.atomic import commit_outputs
    from parashock.io.csvtext import safe_name

    if args.film:
        raise UsageError("a film table belongs to one event: give --event N with --film")
    if out.suffix.lower() in (".csv", ".h5", ".hdf5") or (
        out.exists() and not out.is_dir()
    ):
        raise UsageError(f"'{out}': expected an output folder with --event all")
    film_options = ("frame_rate", "frame_zero", "skip_bad_frames")
    settings = {k: v for k, v in options.items() if k not in film_options}
    results = import_events(args.force, args.conditions, fields=fields, **settings)
    records = [r.record for r in results]
    _check_record_folder(records, out)
    from parashock.io.atomic import check_not_input
    from parashock.io.record_write import format_record

    inputs = [Path(p) for p in (args.force, args.conditions) if p]
    names = {f"{safe_name(r.test_id)}.csv": r for r in records}
    check_not_input([out, *(out / n for n in names)], inputs)
    files = {}
    if args.plot:
        files[Path(args.plot)] = log_figure(
            results[0].log, [r.event for r in results], Path(args.plot)
        )
    texts = {name: format_record(r) for name, r in names.items()}
    folder = {
        name: (lambda path, text=text: path.write_text(text, encoding="utf-8"))
        for name, text in texts.items()
    }
    commit_outputs(files, {out: folder})  # the records and the figure, whole or none
    for result in results:
        for notice in result.notices:
            print(notice)
        print(
            f"{result.record.test_id}: t = 0 at {result.log.reading(result.time_zero)}, "
            f"{count(len(result.record.table), 'row')}"
        )
    print(f"imported {count(len(records), 'record')}")
    return 0


def _manifest_inputs(manifest: Path) -> list[Path]:
    from parashock.ingest import read_manifest

    return [
        row[k]
        for row in read_manifest(manifest)
        for k in ("force", "film", "conditions")
        if k in row
    ]


def _write_campaign(records, out: Path, inputs) -> None:
    """A campaign's records as a dataset (folder or FILE.h5), never over a record."""
    from parashock.io import Dataset, write_dataset

    if out.suffix.lower() not in (".h5", ".hdf5"):
        if out.exists() and not out.is_dir():
            raise UsageError(f"'{out}': expected an output folder or FILE.h5, found a file")
        _check_record_folder(records, out)
    else:
        _check_record_folder([], out)
    write_dataset(Dataset(records=list(records)), out, inputs=inputs)


def _check_record_folder(records, out: Path) -> None:
    """No record file of ``out`` is there already, and ``out``'s parent exists."""
    from parashock.io.csvtext import safe_name

    existing = [n for r in records if (n := out / f"{safe_name(r.test_id)}.csv").exists()]
    if existing:
        raise UsageError(
            f"'{existing[0]}': a record of that name is there already "
            "(nothing is written over)"
        )
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"'{out}': expected an existing folder '{parent}' for it")
