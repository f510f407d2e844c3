"""The ``parashock`` command line.

Exit status 0 on success, 2 for bad arguments or bad input with one line on stderr
naming the file and field; a user's mistake never prints a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path

from parashock.exceptions import InputError, ParashockError

__all__ = ["main", "build_parser"]

PROG = "parashock"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message):  # noqa: D102 - argparse's hook
        self.exit(2, f"{self.prog}: error: {message}\n")


class UsageError(InputError):
    """A command-line argument that is missing or malformed."""


_COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None], Callable]] = {}


def register(name: str, help_text: str, configure, run) -> None:
    """Register a sub-command: ``configure(parser)`` adds its options, ``run(args)``."""
    _COMMANDS[name] = (help_text, configure, run)


def _add_units(parser, what="what is written"):
    parser.add_argument(
        "--units",
        choices=("imperial", "si"),
        default="imperial",
        help=f"units of {what} (default imperial: ft, lbf, ft/s, s)",
    )


# ------------------------------------------------------------------- shared options


def _add_model_options(parser, modes=True):
    from parashock.options import INITIAL_PHASE_RULES, MODES
    from parashock.physics.geometry import CAPS
    from parashock.physics.masses import APPARENT_MASS_MODELS

    group = parser.add_argument_group("model options")
    if modes:
        group.add_argument(
            "--mode",
            choices=MODES,
            default="prescribed_area",
            help="forward mode (default prescribed_area, the paper's)",
        )
    group.add_argument(
        "--cap",
        choices=tuple(CAPS),
        default="ellipsoidal",
        help="cap of the canopy model (default ellipsoidal)",
    )
    group.add_argument(
        "--apparent-mass",
        choices=APPARENT_MASS_MODELS,
        default="instantaneous",
        help="apparent-mass model (default Eq. 19)",
    )
    group.add_argument(
        "--initial-phase",
        choices=INITIAL_PHASE_RULES,
        default="fixed",
        help="T_0 rule: fixed T_0 or D0/(2 v_s t_f) (default fixed)",
    )
    group.add_argument(
        "--initial-phase-end",
        type=float,
        default=0.15,
        help="T_0 of the fixed rule (default 0.15)",
    )
    group.add_argument(
        "--end-time",
        type=float,
        default=1.5,
        help="T_end of the forward integration (default 1.5)",
    )


def _add_baseline_options(parser):
    from parashock.baselines import KNACKE_OPENING_FORCE_COEFFICIENT, PFLANZ_EXPONENT
    from parashock.physics.dynamics import KNACKE_FILLING_DISTANCE

    group = parser.add_argument_group("classic methods (Pflanz, Knacke's C_x)")
    group.add_argument(
        "--pflanz-exponent",
        type=float,
        default=PFLANZ_EXPONENT,
        metavar="N",
        help=f"n of the drag-area growth (C_D S)_0 (t/t_f)^n (default {PFLANZ_EXPONENT:g})",
    )
    group.add_argument(
        "--opening-force-coefficient",
        type=float,
        default=KNACKE_OPENING_FORCE_COEFFICIENT,
        metavar="CX",
        help="C_x, infinite-mass opening-force coefficient of Knacke's method "
        f"(default {KNACKE_OPENING_FORCE_COEFFICIENT:g})",
    )
    group.add_argument(
        "--filling-distance",
        type=float,
        default=KNACKE_FILLING_DISTANCE,
        metavar="N",
        help="n_fill of t_f = n_fill D0 / v_s for tests or designs without a measured "
        f"filling time (default Knacke's {KNACKE_FILLING_DISTANCE:g})",
    )


def _baseline_settings(args) -> dict:
    return {
        "exponent": args.pflanz_exponent,
        "opening_force_coefficient": args.opening_force_coefficient,
        "filling_distance": args.filling_distance,
        "cap": args.cap,
    }


def _model_options(args):
    from parashock.options import ModelOptions

    mode = getattr(args, "mode", "prescribed_area")
    try:
        return ModelOptions(
            mode="prescribed_area" if mode == "both" else mode,
            cap=args.cap,
            apparent_mass=args.apparent_mass,
            initial_phase=args.initial_phase,
            initial_phase_end=args.initial_phase_end,
            end_time=args.end_time,
        )
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _check_outputs(outputs, inputs, folders=(), names=()):
    """Check every output target before anything is computed.

    ``outputs`` are files (``--out`` tables, ``--plot`` figures) and ``folders`` are
    output folders (``--figures``, ``extract --out``); ``None`` entries are unused
    options; ``names`` are files to be written into an output folder. A file target
    must not be a folder and its folder must exist; a folder target must not be a
    file, its parent must exist, and it must not hold records (a dataset folder:
    outputs there would be read as inputs next time); no target may be an input.
    """
    from parashock.io.atomic import check_not_input
    from parashock.io.dataset import dataset_files

    paths = [Path(p) for p in inputs]
    files = [p for p in paths if p.exists()]
    files += dataset_files([p for p in paths if p.is_dir()])
    targets = [Path(o) for o in (*outputs, *folders, *names) if o]
    check_not_input(targets, files)
    for out in (Path(o) for o in outputs if o):
        if out.is_dir():
            raise UsageError(f"'{out}': expected an output file, found a folder")
        parent = out.parent if str(out.parent) else Path(".")
        if not parent.is_dir():
            raise UsageError(f"'{out}': expected an existing folder '{parent}' for it")
    for folder in (Path(o) for o in folders if o):
        if folder.exists() and not folder.is_dir():
            raise UsageError(f"'{folder}': expected an output folder, found a file")
        parent = folder.parent if str(folder.parent) else Path(".")
        if not parent.is_dir():
            raise UsageError(f"'{folder}': expected an existing folder '{parent}' for it")
        if folder.is_dir() and _holds_records(folder):
            raise UsageError(
                f"'{folder}': expected an output folder without records, found a "
                "dataset folder (its outputs would be read as records next time)"
            )


def _holds_records(folder: Path) -> bool:
    """Whether a folder holds test records or matrices (a dataset folder)."""
    from parashock.io.csvtext import RECORD_MAGIC

    for path in folder.glob("*.csv"):
        try:
            with path.open(encoding="utf-8", errors="replace") as fh:
                first = fh.readline().strip()
        except OSError:
            continue
        if first.startswith(RECORD_MAGIC) or "test_id" in first.lower().split(","):
            return True
    return any(folder.glob("*.h5"))


def _count(n: int, one: str, many: str | None = None) -> str:
    """``"1 record"``, ``"2 records"``."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def _print_skipped(skipped) -> None:
    """One line per file or record that was skipped (``--skip-bad``), with why."""
    for source, why in skipped:
        print(f"skipped {source}: {' '.join(why.split())}")


# ----------------------------------------------------------------------------- convert


def _configure_convert(p):
    p.add_argument(
        "dataset", nargs="+", help="record CSVs, test matrices, folders, .h5 files"
    )
    p.add_argument("--out", required=True, help="FILE.h5 or a folder of CSVs")


def _run_convert(args) -> int:
    from parashock.io import read_dataset, write_dataset

    dataset = read_dataset(args.dataset)
    if not dataset.records and not dataset.matrices:
        raise UsageError(
            f"expected records or test matrices in {', '.join(args.dataset)}, found none"
        )
    written = write_dataset(dataset, Path(args.out))
    records = _count(len(dataset.records), "record")
    matrices = _count(len(dataset.matrices), "test matrix", "test matrices")
    files = _count(len(written), "file")
    print(f"wrote {records} and {matrices} to {args.out} ({files})")
    return 0


register(
    "convert",
    "convert a dataset between a folder of CSVs and one HDF5 file",
    _configure_convert,
    _run_convert,
)


# ------------------------------------------------------------------------------ import


def _degree_cap_arg(text: str):
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer or 'auto', found '{text}'"
        ) from None


def _configure_import(p):
    from parashock.ingest import ACCELERATION_KINDS, TIME_ZEROS
    from parashock.io.fields import QUANTITY_FIELDS, TEXT_FIELDS

    files = p.add_argument_group("files")
    files.add_argument(
        "--force",
        metavar="LOG",
        help="force or acceleration log (delimited text, .xlsx or .tdms)",
    )
    files.add_argument(
        "--film",
        metavar="FILM",
        help="film table (time or frame; projected_area or projected_diameter readings)",
    )
    files.add_argument(
        "--conditions",
        metavar="TEST.toml",
        help='test sheet: the record header keys (nominal_diameter = "28 ft")',
    )
    files.add_argument(
        "--manifest",
        metavar="TESTS.csv",
        help="one row per test (log, film, conditions, options): import "
        "a campaign into --out DIR or FILE.h5",
    )
    files.add_argument(
        "--out",
        help="RECORD.csv (or DIR, FILE.h5 with --manifest; DIR with --event all)",
    )
    log = p.add_argument_group("the log")
    log.add_argument("--force-column", help="force column: name, number or GROUP/CHANNEL")
    log.add_argument("--force-unit", help="force unit when the header gives none")
    log.add_argument(
        "--force-scale",
        metavar="Q",
        help="force per reading of a column in counts or volts ('0.0125 lbf')",
    )
    log.add_argument(
        "--acceleration-column",
        metavar="NAME[,NAME...]",
        help="the load's acceleration instead of force: ax, -ax (sign "
        "flipped) or ax,ay,az (magnitude, a deceleration)",
    )
    log.add_argument(
        "--acceleration-unit", help="g, m/s^2 or ft/s^2 when the header gives none"
    )
    log.add_argument(
        "--acceleration-kind",
        choices=ACCELERATION_KINDS,
        default="specific-force",
        help="what the acceleration columns hold: what an accelerometer reads (default; "
        "1 g hanging still, 0 g in free fall: F = m_l |f|), or a measured dv/dt "
        "(F = m_l (g cos(theta) - a))",
    )
    log.add_argument(
        "--time-column",
        help="the clock's column (default: found by name; of several, the first "
        "strictly increasing one)",
    )
    log.add_argument(
        "--counter-column",
        help="a sample counter within the whole seconds of the time column "
        "(the rate from its range, or --sample-rate)",
    )
    log.add_argument(
        "--sample-rate",
        metavar="Q",
        help="samples per second ('10 kHz'): the clock of a log without a time column",
    )
    log.add_argument(
        "--log-start",
        metavar="TIME",
        help="clock or date-time that text times count from (default: the first sample)",
    )
    log.add_argument("--sheet", help="worksheet of an .xlsx log (default: the first)")
    log.add_argument(
        "--time-zero",
        choices=TIME_ZEROS,
        default="snatch",
        help="t = 0 of the record: the snatch-force peak (default), line "
        "stretch, or the log's own zero",
    )
    log.add_argument(
        "--line-stretch-level",
        type=float,
        default=0.1,
        help="line stretch: this fraction of the snatch peak's rise (0.1)",
    )
    log.add_argument(
        "--tare",
        action="store_true",
        help="remove the offset before line stretch: a load cell's mean reading, or "
        "an accelerometer's zero-g reading (only from a free fall)",
    )
    flight = p.add_argument_group("whole-flight logs")
    flight.add_argument(
        "--event",
        metavar="N|all",
        help="the opening to import, 1-based in log order; 'all': one record each "
        "into --out DIR (test_id-1, -2, ...)",
    )
    flight.add_argument(
        "--list-events",
        action="store_true",
        help="print the openings found in the log and write nothing",
    )
    flight.add_argument(
        "--window",
        nargs=2,
        metavar=("START", "END"),
        help="look for openings only in this part of the log (log-clock seconds "
        "or the log's clock readings)",
    )
    flight.add_argument(
        "--duration",
        metavar="Q",
        help="crop the record this long after the snatch ('4 s'; default: where "
        "the load has settled)",
    )
    flight.add_argument(
        "--plot",
        metavar="FIG.png",
        help="also draw the whole log with each opening, its time zero and its crop",
    )
    film = p.add_argument_group("the film")
    film.add_argument("--frame-rate", metavar="Q", help="frames per second ('64 fps')")
    film.add_argument(
        "--frame-zero",
        type=float,
        default=0.0,
        metavar="N",
        help="the frame at which the log's clock reads 0 (0)",
    )
    keys = p.add_argument_group("header keys (override the test sheet; must agree with it)")
    for key in ("test_id", *QUANTITY_FIELDS, *[k for k in TEXT_FIELDS if k != "test_id"]):
        keys.add_argument(f"--{key.replace('_', '-')}", dest=f"key_{key}", metavar="VALUE")
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="with --manifest: go on past tests that cannot be imported",
    )


_IMPORT_OPTIONS = (
    "force_column",
    "force_unit",
    "force_scale",
    "acceleration_column",
    "acceleration_unit",
    "acceleration_kind",
    "time_column",
    "counter_column",
    "window",
    "duration",
    "sample_rate",
    "log_start",
    "sheet",
    "time_zero",
    "line_stretch_level",
    "tare",
    "frame_rate",
    "frame_zero",
)


def _run_import(args) -> int:
    from parashock.ingest import import_campaign

    options = {k: getattr(args, k) for k in _IMPORT_OPTIONS}
    fields = {k[4:]: v for k, v in vars(args).items() if k.startswith("key_") and v}
    if args.manifest:
        if args.force or args.film or args.conditions:
            raise UsageError("give --manifest, or --force/--film/--conditions, not both")
        for flag in ("event", "list_events", "plot", "window"):
            if getattr(args, flag):
                raise UsageError(
                    f"--{flag.replace('_', '-')} goes with --force LOG (a manifest row "
                    "names its own event)"
                )
        out = _required_out(args)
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
        _print_skipped([(f"{manifest} line {line}", why) for line, why in failures])
        print(f"wrote {_count(len(records), 'record')} to {out}")
        return 0
    if not args.force:
        raise UsageError("expected --force LOG (or --manifest TESTS.csv)")
    if args.plot:
        _figure_path(args.plot)
    if args.list_events:
        return _list_events(args, options, fields)
    out = _required_out(args)
    inputs = [p for p in (args.force, args.film, args.conditions) if p]
    outputs = [out] + ([Path(args.plot)] if args.plot else [])
    _check_outputs(outputs, inputs)
    if args.plot and Path(args.plot).resolve() == out.resolve():
        raise UsageError("--plot and --out name the same file")
    if args.event == "all":
        return _import_all(args, options, fields, out)
    if out.suffix.lower() != ".csv":
        raise UsageError(f"'{out}': expected a record file RECORD.csv")
    from parashock.exceptions import EventChoiceError
    from parashock.ingest.importer import import_test
    from parashock.io.atomic import commit_outputs
    from parashock.io.record_csv import format_record

    try:
        result = import_test(
            args.force, args.film, args.conditions, fields=fields, details=True,
            event=args.event, **options,
        )  # fmt: skip
    except EventChoiceError as exc:
        print(exc.table)  # the table on stdout; the one line of the error on stderr
        raise
    text = format_record(result.record)
    writers = {out: lambda tmp: tmp.write_text(text, encoding="utf-8")}
    if args.plot:
        writers[Path(args.plot)] = _log_figure(result.log, [result.event], Path(args.plot))
    commit_outputs(writers)
    for notice in result.notices:
        print(notice)
    r = result.record
    print(
        f"wrote {out}: {r.test_id}, {_count(len(r.table), 'row')}, t = 0 at "
        f"{result.log.reading(result.time_zero)} on the log's clock, "
        f"{result.pre_trigger_rows} pre-trigger rows dropped"
        + (
            f", tare {result.tare_offset:.4g} {r.units['force']}"
            if result.tare_offset is not None
            else ""
        )
        + (f"; {r.header['tare']}" if "tare" in r.header else "")
    )
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _required_out(args) -> Path:
    if not args.out:
        raise UsageError("expected --out (a RECORD.csv, or a DIR)")
    return Path(args.out)


_FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def _figure_path(text) -> Path:
    """A figure's path, its format from its suffix (PNG, SVG or PDF)."""
    path = Path(text)
    if path.suffix.lower() not in _FIGURE_SUFFIXES:
        raise UsageError(
            f"option --plot: expected a figure FIG.png, .svg or .pdf, found '{text}'"
        )
    return path


def _log_figure(log, events, path: Path):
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
    drop = ("time_zero", "tare", "frame_rate", "frame_zero")
    return {k: v for k, v in options.items() if k not in drop}


def _list_events(args, options, fields) -> int:
    from parashock.ingest.importer import scan_log

    if args.plot:
        _check_outputs(
            [Path(args.plot)], [p for p in (args.force, args.film, args.conditions) if p]
        )
    log = scan_log(args.force, args.conditions, fields=fields, **_scan_options(options))
    if not log.events:
        from parashock.ingest.importer import no_opening_error

        raise no_opening_error(log)
    print(log.table_text())
    print(
        f"{_count(len(log.events), 'opening')} in {args.force} (clock {log.clock.name}); "
        "nothing written" + (f" but {args.plot}" if args.plot else "")
    )
    if args.plot:
        from parashock.io.atomic import commit_outputs

        commit_outputs({Path(args.plot): _log_figure(log, [], Path(args.plot))})
    return 0


def _import_all(args, options, fields, out: Path) -> int:
    from parashock.ingest.importer import import_events
    from parashock.io.atomic import commit_outputs
    from parashock.io.csvtext import safe_name

    if args.film:
        raise UsageError("a film table belongs to one event: give --event N with --film")
    if out.suffix.lower() in (".csv", ".h5", ".hdf5") or (
        out.exists() and not out.is_dir()
    ):
        raise UsageError(f"'{out}': expected an output folder with --event all")
    settings = {k: v for k, v in options.items() if k not in ("frame_rate", "frame_zero")}
    results = import_events(args.force, args.conditions, fields=fields, **settings)
    records = [r.record for r in results]
    _check_record_folder(records, out)
    from parashock.io.atomic import check_not_input
    from parashock.io.record_csv import format_record

    inputs = [Path(p) for p in (args.force, args.conditions) if p]
    names = {f"{safe_name(r.test_id)}.csv": r for r in records}
    check_not_input([out, *(out / n for n in names)], inputs)
    files = {}
    if args.plot:
        files[Path(args.plot)] = _log_figure(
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
            f"{_count(len(result.record.table), 'row')}"
        )
    print(f"wrote {_count(len(records), 'record')} to {out}")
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


register(
    "import",
    "import raw test data (force or acceleration log, film table, test sheet) as a record",
    _configure_import,
    _run_import,
)


# ----------------------------------------------------------------------------- extract


def _degree(text: str):
    from parashock.extraction.forcefit import DEGREE_CRITERIA

    if text in DEGREE_CRITERIA:
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer or one of {', '.join(DEGREE_CRITERIA)}, found '{text}'"
        ) from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a degree >= 1, found {value}")
    return value


def _add_extraction_options(p):
    group = p.add_argument_group("extraction options")
    group.add_argument(
        "--force-degree",
        type=_degree,
        default="bic",
        help="force fit degree, or bic, aic, cv (default bic)",
    )
    group.add_argument(
        "--max-degree",
        type=_degree_cap_arg,
        default="auto",
        help="largest degree tried, or auto (from the sample count, widened "
        "while the criterion sits at the cap; default)",
    )
    group.add_argument(
        "--velocity",
        choices=("load_equation", "paper_eq7"),
        default="load_equation",
        help="velocity from the impulse (default: "
        "the load's equation of motion; paper_eq7: Eq. 7 as printed)",
    )
    group.add_argument(
        "--blend-below",
        type=float,
        default=0.15,
        help="T_b of the T -> 0 treatment of phi (default 0.15; 0 disables)",
    )
    from parashock.extraction.joint import DEFAULT_EXTRACTION, EXTRACTION_METHODS

    group.add_argument(
        "--extraction",
        choices=EXTRACTION_METHODS,
        default=DEFAULT_EXTRACTION,
        help="paper: the paper's steps; joint: then each test's continuity model "
        f"fitted to its force and film together (default {DEFAULT_EXTRACTION})",
    )
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="go on past files and records that cannot be used, listing them",
    )


def _extract_chunk(item):
    """Some records' extractions, each its result or its input error (for a worker).

    The warnings raised come back with them, to be shown by the main process as
    its own (a Dask worker would print them in Python's raw format).
    """
    import warnings

    from parashock.extraction import extract_many

    records, settings = item
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcomes = extract_many(records, errors="report", **settings)
    return outcomes, [(w.category, str(w.message)) for w in caught]


def _extract_all(args, records, options, bands=False):
    """Extract every record; with --skip-bad, list those that fail instead.

    The records are extracted together (the joint fits in lockstep); with --workers
    or --scheduler, on Dask, in one chunk of records per worker (each record's
    result is the same whatever the chunks).
    """
    from parashock.cluster import dask_client, run_all
    from parashock.exceptions import ExtractionError

    settings = {
        "force_degree": args.force_degree,
        "max_degree": args.max_degree,
        "velocity": args.velocity,
        "blend_below": args.blend_below,
        "options": options,
        "method": args.extraction,
        "bands": bands,
        "band_level": getattr(args, "level", 0.9),
    }
    results, skipped, todo = [], [], []
    for record in records:
        if record.has_force and not record.has_area:
            # valid input (validate takes it), with nothing to extract: a notice
            skipped.append(
                (
                    record.source or record.test_id,
                    "force only: no projected area to extract from (validate uses it)",
                )
            )
            continue
        todo.append(record)
    from tqdm.auto import tqdm

    workers, scheduler = getattr(args, "workers", 1), getattr(args, "scheduler", None)
    pieces = max(1, min(len(todo), workers if not scheduler else 2 * workers))
    chunks = [todo[k::pieces] for k in range(pieces)]
    bar = tqdm(total=pieces, desc="extract", unit="chunk", disable=None, leave=False)
    try:
        with dask_client(workers, scheduler) as client:
            done = run_all(_extract_chunk, [(c, settings) for c in chunks], client, bar)
    finally:
        bar.close()
    import warnings

    by_record = {}
    for chunk, (outcome, caught) in zip(chunks, done, strict=True):
        by_record.update({id(r): o for r, o in zip(chunk, outcome, strict=True)})
        for category, message in caught:
            warnings.warn(message, category, stacklevel=2)
    outcomes = [by_record[id(r)] for r in todo]
    for record, outcome in zip(todo, outcomes, strict=True):
        if isinstance(outcome, Exception):
            if not args.skip_bad:
                raise outcome
            skipped.append((record.source or record.test_id, str(outcome)))
        else:
            results.append(outcome)
    if not results:
        raise ExtractionError("no record could be extracted (records need force and area)")
    return results, skipped


def _configure_extract(p):
    p.add_argument("dataset", nargs="+", help="record CSVs, folders, .h5 files")
    p.add_argument("--out", required=True, help="folder for <test_id>.csv and .png")
    p.add_argument("--no-plots", action="store_true", help="write the tables only")
    p.add_argument(
        "--no-bands",
        action="store_true",
        help="leave out the uncertainty bands (a bootstrap of each record's "
        "residuals; about 2 s a record)",
    )
    p.add_argument(
        "--level", type=float, default=0.9, help="level of the bands (default 0.9)"
    )
    _add_engine(p)
    _add_extraction_options(p)
    _add_units(p)
    _add_model_options(p, modes=False)


def _run_extract(args) -> int:
    from parashock.io import read_dataset
    from parashock.io.atomic import write_files
    from parashock.io.csvtext import safe_name
    from parashock.io.tables import format_extraction

    out = Path(args.out)
    _check_outputs([], args.dataset, folders=[out])
    options = _model_options(args)
    _checked_level(args)
    dataset = read_dataset(args.dataset, skip_bad=args.skip_bad)
    results, skipped = _extract_all(args, dataset.records, options, bands=not args.no_bands)
    skipped = list(dataset.skipped) + skipped
    peak_only = sum(len(m.records) for m in dataset.matrices)
    files = {}
    for result in results:
        stem = safe_name(result.test_id)
        text = format_extraction(result, args.units)
        files[f"{stem}.csv"] = lambda p, text=text: p.write_text(text, encoding="utf-8")
        if not args.no_plots:

            def figure(p, result=result):
                from parashock.plots.extraction_plots import plot_extraction

                plot_extraction(result, p, units=args.units)

            files[f"{stem}.png"] = figure
    # the tables' names, known now, must not be inputs either (out may not exist yet)
    _check_outputs([], [*args.dataset], folders=[out], names=[out / n for n in files])
    write_files(out, files)
    print(f"extracted {_count(len(results), 'record')} into {out}")
    if peak_only:
        print(
            f"left out {peak_only} test-matrix rows (peak values only, nothing to extract)"
        )
    _print_skipped(skipped)
    return 0


register(
    "extract",
    "extract each record's area and inflow functions (tables and figures)",
    _configure_extract,
    _run_extract,
)


# ------------------------------------------------------------------------------ derive


def _configure_derive(p):
    from parashock.averaging import METHODS

    p.add_argument("dataset", nargs="+", help="record CSVs, folders, .h5 files")
    p.add_argument(
        "--method",
        choices=METHODS,
        default="mean",
        help="mean, median, select (the paper's) or fit (default mean)",
    )
    p.add_argument("--out", required=True, help="function table to write (.csv or .h5)")
    p.add_argument(
        "--weights",
        choices=("equal", "inverse-variance"),
        default="equal",
        help="mean: every test alike (default), or by the inverse of each test's "
        "variance at each T from its bootstrap band, with the between-test "
        "variance (DerSimonian-Laird)",
    )
    p.add_argument("--figure", help="also draw the functions with the tests' spread (PNG)")
    p.add_argument(
        "--intervals",
        action="store_true",
        help="also store what predict needs for a prediction interval: the pair "
        "derived without each group of test conditions and every test's "
        "out-of-sample residual (CV+; one derivation per group)",
    )
    _add_loo_by(p)
    _add_engine(p)
    _add_extraction_options(p)
    _add_model_options(p)


def _add_loo_by(p):
    p.add_argument(
        "--loo-by",
        choices=("condition", "record"),
        default="condition",
        help="what a leave-out fold leaves out: every test of the same conditions "
        "(D0, W, v_s, altitude within 1 %%, or the header key group; default) or one "
        "record",
    )


def _add_engine(p):
    group = p.add_argument_group("execution on Dask")
    group.add_argument(
        "--workers",
        type=int,
        default=1,
        help="local Dask worker processes (default 1: in process, no cluster)",
    )
    group.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="submit to a running dask.distributed scheduler (tcp://host:8786)",
    )


def _add_level(p):
    p.add_argument(
        "--level",
        type=float,
        default=0.9,
        help="level of the prediction intervals, in (0, 1) (default 0.9)",
    )


def _checked_level(args) -> float:
    if not 0 < args.level < 1:
        raise UsageError(
            f"option --level: expected a number in (0, 1), found {args.level:g}"
        )
    return args.level


def _run_derive(args) -> int:
    from parashock.averaging import derive
    from parashock.functions import write_functions
    from parashock.io import read_dataset
    from parashock.io.atomic import commit_outputs

    _check_outputs([args.out, args.figure], args.dataset)
    options = _model_options(args)
    if args.weights != "equal" and args.method != "mean":
        raise UsageError(
            f"option --weights: {args.weights} weighs the mean, found --method "
            f"{args.method}"
        )
    dataset = read_dataset(args.dataset, skip_bad=args.skip_bad)
    weighted = args.weights != "equal"
    extractions, skipped = _extract_all(args, dataset.records, options, bands=weighted)
    weighting = {"weights": args.weights} if weighted else {}
    derived = derive(
        extractions,
        args.method,
        mode=options.mode,
        options=options,
        progress=True,
        **weighting,
    )
    functions = derived.functions
    if args.intervals:
        from parashock.intervals import calibrate

        calibration = calibrate(
            extractions,
            args.method,
            mode=options.mode,
            by=args.loo_by,
            options=options,
            progress=True,
            workers=args.workers,
            scheduler=args.scheduler,
            **weighting,
        )
        functions = calibration.attach(functions)
    outputs = {args.out: lambda p: write_functions(functions, p)}
    if args.figure:
        from parashock.plots.validation_plots import plot_unique_functions

        outputs[args.figure] = lambda p: plot_unique_functions(functions, extractions, p)
    commit_outputs(outputs)  # the table and its figure together, or neither
    line = f"derived {args.method} functions from {len(extractions)} tests into {args.out}"
    if args.method == "select":
        line += f" (selected: {derived.details['selected']})"
    if args.method == "fit":
        d = derived.details
        line += f" (misfit {d['cost_start']:.4g} -> {d['cost_end']:.4g})"
    print(line)
    if args.intervals:
        print(
            f"with CV+ interval data: {calibration.groups} folds by {args.loo_by}, "
            f"{options.mode} mode"
        )
    _print_skipped(list(dataset.skipped) + skipped)
    return 0


register(
    "derive",
    "derive near-unique area and inflow functions from many tests",
    _configure_derive,
    _run_derive,
)


# ---------------------------------------------------------------------------- validate


def _configure_validate(p):
    from parashock.averaging import METHODS
    from parashock.options import MODES

    p.add_argument("dataset", nargs="+", help="records, test matrices, folders, .h5 files")
    p.add_argument(
        "--functions", help="function table (default: the shipped unique functions)"
    )
    p.add_argument(
        "--mode",
        choices=(*MODES, "both"),
        default="prescribed_area",
        help="forward mode(s) of the predictions (default prescribed_area; "
        "both: side by side, prescribed_area in the report's required columns)",
    )
    p.add_argument("--out", required=True, help="report CSV, one row per test")
    p.add_argument(
        "--loo",
        choices=METHODS,
        metavar="METHOD",
        help="leave-out validation: predict each record with the METHOD functions "
        "derived without it (and its repeats, see --loo-by; instead of --functions)",
    )
    _add_loo_by(p)
    _add_level(p)
    _add_engine(p)
    p.add_argument(
        "--figures",
        metavar="DIR",
        help="also draw measured and calculated force histories, the deviations and "
        "the opening-force chart (C_k against R_m)",
    )
    p.add_argument(
        "--baselines",
        action="store_true",
        help="also estimate every test by the classic methods (Pflanz, Knacke's C_x)",
    )
    _add_baseline_options(p)
    _add_extraction_options(p)
    _add_units(p)
    _add_model_options(p, modes=False)


def _run_validate(args) -> int:
    import pandas as pd

    from parashock.functions import read_functions
    from parashock.io import read_dataset
    from parashock.io.atomic import commit_outputs
    from parashock.options import MODES
    from parashock.validation import leave_one_out, validate

    if args.loo and args.functions:
        raise UsageError("options --loo and --functions: give one, not both")
    modes = MODES if args.mode == "both" else (args.mode,)
    # one table for every mode, or each mode's own shipped table
    tables = {} if args.loo else {mode: _functions_path(args, mode) for mode in modes}
    _check_outputs([args.out], [*args.dataset, *tables.values()], folders=[args.figures])
    options = _model_options(args)
    baselines = _baseline_settings(args) if args.baselines else False
    dataset = read_dataset(args.dataset, skip_bad=args.skip_bad)
    skipped = list(dataset.skipped)
    if args.loo:
        extractions, bad = _extract_all(args, dataset.records, options)
        skipped += bad
        report = leave_one_out(
            extractions,
            args.loo,
            modes=modes,
            options=options,
            progress=True,
            baselines=baselines,
            by=args.loo_by,
            level=_checked_level(args),
            workers=args.workers,
            scheduler=args.scheduler,
        )
        functions = None
    else:
        functions = {mode: read_functions(path) for mode, path in tables.items()}
        tests = list(dataset)
        if not tests:
            raise UsageError("expected tests to validate against, found none")
        names = {
            f"{pair.metadata.get('method', 'functions')} functions of {tables[mode].name}"
            for mode, pair in functions.items()
        }
        report = validate(
            functions,
            tests,
            modes=modes,
            options=options,
            label=", ".join(sorted(names)),
            baselines=baselines,
        )
        _table_intervals(report, functions, tables, tests, options, _checked_level(args))
    frame = report.to_frame(args.units, primary=modes[0])
    frame["note"] = ""
    if skipped:
        rows = pd.DataFrame(
            {
                "test_id": [Path(src).stem for src, _ in skipped],
                "kind": "skipped",
                "note": [" ".join(why.split()) for _, why in skipped],
            }
        )
        frame = pd.concat([frame, rows], ignore_index=True)
    text = frame.to_csv(index=False, float_format="%.6g")
    figures = {}
    if args.figures:
        figures[Path(args.figures)] = _validation_figures(args, dataset, report, functions)
    # the report and its figures together, or neither
    commit_outputs({args.out: lambda p: p.write_text(text, encoding="utf-8")}, figures)
    for line in report.details.get("left_out", []):
        print(f"figure {' '.join(line.split())}")
    print(report.table1(args.units))
    _print_skipped(skipped)
    return 0


def _table_intervals(report, functions, tables, tests, options, level) -> None:
    """Intervals from the calibrations the tables carry, for the modes they are of."""
    from parashock.intervals import Calibration
    from parashock.validation import add_intervals

    calibrations = {}
    for mode, pair in functions.items():
        calibration = Calibration.from_table(pair, source=str(tables[mode]))
        if calibration is None:
            continue
        if calibration.mode != mode:
            print(
                f"no {mode} intervals: the residuals in {tables[mode]} are of the "
                f"{calibration.mode} mode"
            )
            continue
        calibrations[mode] = calibration
    if calibrations:
        add_intervals(report, calibrations, tests, options, level)


def _validation_figures(args, dataset, report, functions):
    """The figures of ``validate --figures``: ``{file name: writer}``.

    Force histories (measured and calculated) per record, the deviations, the
    functions and the opening-force chart. A mode whose prediction of a record
    failed is left out of its figure and listed in ``report.details["left_out"]``.
    """
    from parashock.io.csvtext import safe_name
    from parashock.plots.forward_plots import plot_force_comparison
    from parashock.plots.validation_plots import (
        plot_deviations,
        plot_opening_force_chart,
        plot_unique_functions,
    )

    files = {
        "deviations.png": lambda p: plot_deviations({report.label: report}, p),
        "opening-force-chart.png": lambda p: plot_opening_force_chart(
            list(dataset), report, p, **_baseline_settings(args)
        ),
    }
    if functions is not None:
        for mode, pair in functions.items():
            files[f"functions-{mode}.png"] = lambda p, pair=pair: plot_unique_functions(
                pair, path=p
            )
        # the histories come from the validation's own batch solutions
        batches = report.details["batches"]
        row = {test_id: i for i, test_id in enumerate(report.table["test_id"])}
        for record in dataset.records:

            def figure(p, i=row[record.test_id], record=record):
                runs = {}
                for mode, batch in batches.items():
                    if i in batch.failures:
                        left_out.append(f"{p.name}: {mode} left out ({batch.failures[i]})")
                    else:
                        runs[f"calculated ({mode})"] = batch.history(i)
                plot_force_comparison(record, runs, p, units=args.units)

            files[f"force-{safe_name(record.test_id)}.png"] = figure
    left_out = report.details.setdefault("left_out", [])
    return files


register(
    "validate",
    "check functions against every test with the forward solver (Table 1)",
    _configure_validate,
    _run_validate,
)


# ------------------------------------------------------------------------------- sweep


def _configure_sweep(p):
    p.add_argument(
        "design",
        nargs="?",
        metavar="DESIGN.csv",
        help="a test matrix: one case per row, any units per column",
    )
    p.add_argument(
        "--monte-carlo",
        metavar="SPEC.toml",
        help="nominal design, distributions, case count, seed, sampling",
    )
    p.add_argument(
        "--functions", help="function table (default: the shipped unique functions)"
    )
    _add_engine(p)
    p.add_argument("--chunk", type=int, default=4096, help="cases per chunk (4096)")
    p.add_argument(
        "--out",
        required=True,
        help="RESULTS.parquet, .csv or .h5 (SI values; --units sets the printed summary's)",
    )
    p.add_argument(
        "--plot",
        help="the F_max distribution and F_max against the most influential input (PNG)",
    )
    p.add_argument(
        "--intervals",
        action="store_true",
        help="also each case's CV+ interval of F_max at --level (the table must "
        "carry residuals; one solve per fold and case)",
    )
    _add_level(p)
    _add_units(p, "the printed summary (the file holds SI)")
    _add_model_options(p)


def _run_sweep(args) -> int:
    from parashock.functions import read_functions
    from parashock.sweeps import read_spec, sweep

    if bool(args.design) == bool(args.monte_carlo):
        raise UsageError("expected DESIGN.csv or --monte-carlo SPEC.toml (one of them)")
    if args.workers < 1:
        raise UsageError(f"option --workers: expected 1 or more, found {args.workers}")
    if args.chunk < 1:
        raise UsageError(f"option --chunk: expected 1 or more, found {args.chunk}")
    table = _functions_path(args)
    source = args.design or args.monte_carlo
    _check_outputs([args.out, args.plot], [source, table])
    options = _model_options(args)
    functions = read_functions(table)
    level = _checked_level(args) if args.intervals else None
    if args.monte_carlo:
        spec, cases = read_spec(args.monte_carlo), None
    else:
        from parashock.io import read_matrix

        spec, cases = None, read_matrix(args.design)
    _, summary = sweep(
        functions,
        cases,
        spec=spec,
        options=options,
        out=args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        chunk=args.chunk,
        level=level,
        progress=True,
    )
    if args.plot:
        from parashock.io.atomic import commit_outputs
        from parashock.plots.sweep_plots import plot_sweep

        commit_outputs({args.plot: lambda p: plot_sweep(summary, p, units=args.units)})
    _print_sweep(summary, args)
    return 0


def _print_sweep(summary, args) -> None:
    from parashock.sweeps import labelled
    from parashock.units import from_si, unit_table

    unit = unit_table(args.units)["force"]
    print(
        f"wrote {_count(summary.cases, 'case')} to {args.out} ({summary.failed} failed, "
        f"{summary.extrapolated} extrapolated: outside the model's range, marked in "
        "their status)"
    )
    if summary.percentiles:
        text = ", ".join(
            f"P{p:g} {from_si(v, unit, 'force'):.5g}"
            for p, v in summary.percentiles.items()
        )
        print(f"F_max [{unit}]: {text}")
    if summary.worst is not None:
        worst = labelled(summary.worst.to_frame().T, args.units).iloc[0]
        cells = ", ".join(
            f"{k} {v:.5g}" if isinstance(v, float) else f"{k} {v}"
            for k, v in worst.items()
            if k != "status"
        )
        print(f"worst case: {cells}")
    if summary.influence:
        ranked = sorted(summary.influence.items(), key=lambda kv: -abs(kv[1]))
        print(
            "rank correlation with F_max: " + ", ".join(f"{k} {v:+.2f}" for k, v in ranked)
        )


register(
    "sweep",
    "a design table or a Monte Carlo dispersion through the batch solver, on Dask",
    _configure_sweep,
    _run_sweep,
)


# ----------------------------------------------------------------------------- predict

_PREDICT_FIELDS = {
    "nominal_diameter": "nominal diameter D0, e.g. '28 ft' (required)",
    "suspended_weight": "suspended weight W, e.g. '439 lbf' (or --suspended-mass)",
    "suspended_mass": "suspended mass, e.g. '199 kg'",
    "snatch_velocity": "snatch velocity, e.g. '225 ft/s' (required)",
    "altitude": "altitude, e.g. '6075 ft' (or --air-density)",
    "air_density": "air density, e.g. '0.00198 slug/ft^3'",
    "filling_time": "impose the filling time, e.g. '0.93 s' (prescribed_area mode)",
    "suspension_line_length": "suspension line length (default D0)",
    "parachute_weight": "parachute weight (default 0)",
    "parachute_mass": "parachute mass (default 0)",
    "trajectory_angle": "trajectory angle from the vertical (default 90 deg)",
    "load_drag_area": "load drag area (default 0)",
    "drag_coefficient": "C_Dp on the projected area (default 1.786)",
    "full_open_area": "full-open projected area Sp_max: a ratio of S0 ('0.44') or an "
    "area ('258 ft^2') (default 0.420 S0)",
    "trajectory": "free (field drop, default) or fixed (guided, wind tunnel)",
}


def _configure_predict(p):
    group = p.add_argument_group("conditions (quantities with their units)")
    for key, help_text in _PREDICT_FIELDS.items():
        group.add_argument(
            "--" + key.replace("_", "-"), dest=key, metavar="Q", help=help_text
        )
    p.add_argument(
        "--functions", help="function table (default: the shipped unique functions)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="write the force-time history (CSV)")
    p.add_argument("--plot", help="write a figure of force, velocity and area (PNG)")
    p.add_argument(
        "--lines",
        action="store_true",
        help="two-body model: load and canopy joined by typical nylon suspension "
        "lines, which smooth the force steps at T_0 and t_f (needs "
        "--parachute-weight; t_f from continuity)",
    )
    _add_level(p)
    _add_baseline_options(p)
    _add_units(p)
    _add_model_options(p)


def _conditions_from_args(args):
    from parashock.exceptions import InputError
    from parashock.io.fields import conditions_from_fields

    fields = {k: getattr(args, k) for k in _PREDICT_FIELDS if getattr(args, k) is not None}
    try:
        return conditions_from_fields(fields, source="command line", require_test_id=False)
    except InputError as exc:
        option = "--" + (exc.field or "").replace("_", "-")
        raise UsageError(f"option {option}: {exc.message}") from None


def _functions_path(args, mode=None):
    from parashock.data import shipped_functions_path

    if args.functions:
        return Path(args.functions)
    mode = mode or getattr(args, "mode", "prescribed_area")
    path = shipped_functions_path(mode)
    if path is None:
        raise UsageError(
            "expected --functions TABLE: this installation ships no unique functions "
            f"for the {mode} mode"
        )
    return path


def _run_predict(args) -> int:
    import json

    from parashock.forward.reference import solve
    from parashock.functions import read_functions
    from parashock.io.atomic import commit_outputs
    from parashock.io.tables import format_history, unit_table
    from parashock.units import from_si

    conditions = _conditions_from_args(args)
    options = _model_options(args)
    table = _functions_path(args)
    _check_outputs([args.out, args.plot], [table])
    functions = read_functions(table)
    level = _checked_level(args)
    calibration = _calibration_for(functions, table, options.mode)
    imposed = "measured" if conditions.filling_time is not None else None
    if imposed and options.mode == "continuity":
        raise UsageError("option --filling-time: continuity mode computes t_f itself")
    if args.lines:
        result = _solve_with_lines(functions, conditions, options, imposed)
    else:
        result = solve(functions, conditions, options, filling_time=imposed)
    u = unit_table(args.units)
    from parashock.forward.results import extrapolation_note

    status = extrapolation_note(conditions, result.peak_time, result.filling_time) or "ok"

    def q(value, kind):
        return {"value": float(from_si(value, u[kind], kind)), "unit": u[kind]}

    summary = {
        "status": status,
        "max_force": q(result.max_force, "force"),
        "peak_time": q(result.peak_time, "time"),
        "filling_time": q(result.filling_time, "time"),
        "opening_force_factor": {"value": result.opening_force_factor, "unit": ""},
        "velocity_at_fill": q(result.velocity_at_fill, "velocity"),
        "mode": options.mode,
        "filling_time_source": "imposed" if imposed else "continuity",
        "model": "two-body (elastic lines)" if args.lines else "single-body",
        "functions": str(table),
        "baselines": _baseline_summary(conditions, args, q),
    }
    interval, why_not = _prediction_interval(
        calibration, conditions, options, level, imposed, args
    )
    if interval is not None:
        for key in ("max_force", "peak_time", "filling_time"):
            low, high = interval[key]
            kind = "force" if key == "max_force" else "time"
            summary[f"{key}_interval"] = {
                "low": float(from_si(low, u[kind], kind)),
                "high": float(from_si(high, u[kind], kind)),
                "level": level,
                "unit": u[kind],
            }
    else:
        summary["interval"] = why_not
    outputs = {}
    if args.out:
        history = format_history(result, args.units, {"functions": str(table)})
        outputs[args.out] = lambda p: p.write_text(history, encoding="utf-8")
    if args.plot:
        from parashock.plots.forward_plots import plot_history

        band = _history_band(functions, conditions, options, imposed, args.lines)
        outputs[args.plot] = lambda p: plot_history(result, p, units=args.units, band=band)
    commit_outputs(outputs)  # the history and its figure together, or neither
    if args.json:
        print(json.dumps(summary))
    else:
        for key in ("max_force", "peak_time", "filling_time", "velocity_at_fill"):
            item = summary[key]
            line = f"{key:22s} {item['value']:.6g} {item['unit']}"
            if f"{key}_interval" in summary:
                i = summary[f"{key}_interval"]
                bounds = f"{i['low']:.4g}-{i['high']:.4g} {i['unit']}"
                line += f" ({i['level'] * 100:g} % interval {bounds})"
            print(line)
        if interval is None:
            print(f"{'interval':22s} none: {why_not}")
        print(f"{'opening_force_factor':22s} {result.opening_force_factor:.4f}")
        print(f"{'mode':22s} {options.mode} (t_f {summary['filling_time_source']})")
        if status != "ok":
            print(f"{'status':22s} {status} (outside the model's range)")
        print("classic estimates:")
        for name, item in summary["baselines"].items():
            force, tf = item["max_force"], item["filling_time"]
            factors = f"X1 = {item['reduction_factor']:.4f}"
            if name == "knacke":
                factors += f", C_x = {item['opening_force_coefficient']:g}"
            print(
                f"  {name:20s} {force['value']:.6g} {force['unit']} ({factors}, "
                f"t_f = {tf['value']:.4g} {tf['unit']} from {item['filling_time_source']})"
            )
    return 0


def _calibration_for(functions, table, mode):
    """The table's CV+ calibration, checked to be of ``mode``; None without one."""
    from parashock.intervals import Calibration

    calibration = Calibration.from_table(functions, source=str(table))
    if calibration is not None and calibration.mode != mode:
        raise UsageError(
            f"'{table}': its interval residuals are of the {calibration.mode} mode, "
            f"not {mode} (give --mode {calibration.mode}, or a table derived with "
            f"--intervals --mode {mode})"
        )
    return calibration


def _prediction_interval(calibration, conditions, options, level, imposed, args):
    """``(intervals, None)``, or ``(None, why there is none)``."""
    if calibration is None:
        return None, (
            "the function table carries no out-of-sample residuals (derive it with "
            "--intervals)"
        )
    if imposed or args.lines:
        return None, (
            "the residuals are of the single-body model with t_f from continuity, "
            "not of this prediction"
        )
    import numpy as np

    bounds = calibration.intervals([conditions], level, options)
    out = {key: (float(lo[0]), float(hi[0])) for key, (lo, hi) in bounds.items()}
    if not all(np.isfinite(b).all() and 0 < b[0] <= b[1] for b in out.values()):
        return None, (
            f"the table's {len(calibration.test_ids)} calibration tests are too few for "
            f"a {level:g} interval (or a fold's prediction failed)"
        )
    return out, None


def _history_band(functions, conditions, options, imposed, lines):
    """Force histories at the edges of the pair's band, or None without a band.

    The four pairs of band edges (a_low or a_high with phi_low or phi_high) are
    solved; their envelope shows how far the band of the functions moves the
    history. It is not an interval of the force.
    """
    from parashock.forward.reference import solve
    from parashock.functions import InputFunctions

    extra = functions.extra
    names = ("area_ratio_low", "area_ratio_high", "inflow_ratio_low", "inflow_ratio_high")
    if lines or not all(n in extra for n in names):
        return None
    runs = []
    for a in ("area_ratio_low", "area_ratio_high"):
        for phi in ("inflow_ratio_low", "inflow_ratio_high"):
            pair = InputFunctions(functions.T, extra[a].to_numpy(), extra[phi].to_numpy())
            runs.append(solve(pair, conditions, options, filling_time=imposed).history)
    return runs


def _solve_with_lines(functions, conditions, options, imposed):
    """The two-body solution with nylon lines rated for the single-body F_max."""
    from parashock.forward.reference import solve
    from parashock.forward.twobody import nylon_lines

    if imposed:
        raise UsageError("option --lines: the two-body model takes t_f from continuity")
    if not conditions.parachute_mass > 0:
        raise UsageError(
            "option --lines: expected --parachute-weight (the canopy body of the "
            "two-body model), found none"
        )
    single = solve(functions, conditions, options)
    lines = nylon_lines(
        conditions.nominal_diameter,
        conditions.suspended_mass,
        line_length=conditions.line_length,
        design_force=single.max_force,
    )
    return solve(functions, conditions, options, lines=lines, method="Radau", rtol=1e-8)


def _baseline_summary(conditions, args, q) -> dict:
    """The classic methods' estimates of the design, for the printed summary."""
    from parashock.baselines import classic_estimates

    out = {}
    for name, est in classic_estimates(conditions, **_baseline_settings(args)).items():
        item = {
            "max_force": q(est.max_force[0], "force"),
            "reduction_factor": float(est.reduction_factor[0]),
            "ballistic_parameter": float(est.ballistic_parameter[0]),
            "exponent": est.exponent,
            "filling_time": q(est.filling_time[0], "time"),
            "filling_time_source": est.filling_time_source[0],
            "source": est.source,
        }
        if name == "knacke":
            item["opening_force_coefficient"] = est.opening_force_coefficient
        out[name] = item
    return out


register(
    "predict",
    "predict the force-time history of a parachute from unique functions",
    _configure_predict,
    _run_predict,
)


# ------------------------------------------------------------------------------- synth


def _configure_synth(p):
    p.add_argument("--out", required=True, help="folder to write the dataset into")
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="the dataset's seed (default 2026, the shipped dataset)",
    )
    p.add_argument(
        "--only",
        nargs="+",
        metavar="TEST_ID",
        help="regenerate only these records (no matrix, no truth.json)",
    )
    p.add_argument(
        "--realistic",
        action="store_true",
        help="the realistic records instead (own full-open area, 3 %% film noise, "
        "white and low-frequency load-cell noise, 3 %% t_f error)",
    )


def _run_synth(args) -> int:
    from parashock.synth.generator import DEFAULT_SEED, generate_dataset

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"option --out: expected a folder, found a file '{out}'")
    try:
        written = generate_dataset(
            out,
            seed=DEFAULT_SEED if args.seed is None else args.seed,
            only=args.only,
            progress=True,
            realistic=args.realistic,
        )
    except ValueError as exc:
        raise UsageError(f"option --only: {exc}") from None
    print(f"wrote {_count(len(written), 'file')} to {out}")
    return 0


register(
    "synth",
    "write the manufactured USAF-style reference dataset (records whose truth is known)",
    _configure_synth,
    _run_synth,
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
    parser.commands = {}
    for name, (help_text, configure, _) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        configure(p)
        p.add_argument(
            "--strict",
            action="store_true",
            help="treat implausible values (outside the documented ranges) as errors",
        )
        parser.commands[name] = p
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    # the commands only write figures to files: the headless backend, unless the
    # user chose one
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if unknown:  # named by the command they were given to
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    _, _, run = _COMMANDS[args.command]
    import warnings

    from parashock.exceptions import ParashockWarning, PlausibilityWarning

    def one_line(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if not issubclass(category, ParashockWarning):  # another library's, one line
            text = f"{category.__name__} ({Path(filename).name}:{lineno}): {text}"
        print(f"{PROG} {args.command}: warning: {text}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            if args.strict:
                warnings.simplefilter("error", PlausibilityWarning)
            return run(args)
    except PlausibilityWarning as exc:  # --strict (or a caller's filter)
        message = " ".join(str(exc).split())
        print(f"{PROG} {args.command}: error: {message}", file=sys.stderr)
        return 2
    except ParashockError as exc:
        # bad input: 2; valid input on which a solver or a fit failed: 1
        bad_input = isinstance(exc, InputError)
        message = " ".join(str(exc).split())
        word = "error" if bad_input else "failed"
        print(f"{PROG} {args.command}: {word}: {message}", file=sys.stderr)
        return 2 if bad_input else 1
    except KeyboardInterrupt:  # pragma: no cover
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of the output went away (| head): no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
