"""``parashock import``: raw test data (a log, a film table, a test sheet) as records.

The options and the four forms of the command: one test (``--force LOG``), every
opening of a whole-flight log (``--event all``), the openings' list
(``--list-events``) and a campaign (``--manifest TESTS.csv``); the last three are
in :mod:`parashock.cli._import_forms`.
"""

from __future__ import annotations

from pathlib import Path

from parashock.cli._common import UsageError, check_outputs, count, register
from parashock.cli._import_forms import (
    figure_path,
    import_all,
    import_manifest,
    list_events,
    log_figure,
    required_out,
)


def _configure(p):
    _add_files(p)
    log = p.add_argument_group("the log")
    _add_log_columns(log)
    _add_log_clock(log)
    _add_whole_flight(p)
    _add_film_and_keys(p)
    p.add_argument(
        "--skip-bad",
        action="store_true",
        help="with --manifest: go on past tests that cannot be imported",
    )


def _add_files(p):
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


def _add_log_columns(log):
    from parashock.ingest.choices import ACCELERATION_KINDS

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


def _add_log_clock(log):
    from parashock.ingest.choices import TIME_ZEROS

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


def _add_whole_flight(p):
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


def _add_film_and_keys(p):
    from parashock.io.fields import QUANTITY_FIELDS, TEXT_FIELDS

    film = p.add_argument_group("the film")
    film.add_argument("--frame-rate", metavar="Q", help="frames per second ('64 fps')")
    film.add_argument(
        "--frame-zero",
        type=float,
        default=0.0,
        metavar="N",
        help="the frame at which the log's clock reads 0 (0)",
    )
    film.add_argument(
        "--skip-bad-frames",
        action="store_true",
        help="drop the film's bad frames (a reading not > 0, readings across axes "
        "far apart) with one warning naming each, rather than refuse the film",
    )
    keys = p.add_argument_group("header keys (override the test sheet; must agree with it)")
    for key in ("test_id", *QUANTITY_FIELDS, *[k for k in TEXT_FIELDS if k != "test_id"]):
        keys.add_argument(f"--{key.replace('_', '-')}", dest=f"key_{key}", metavar="VALUE")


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
    "skip_bad_frames",
)


def _run(args) -> int:
    options = {k: getattr(args, k) for k in _IMPORT_OPTIONS}
    fields = {k[4:]: v for k, v in vars(args).items() if k.startswith("key_") and v}
    if args.manifest:
        return import_manifest(args, options, fields)
    if not args.force:
        raise UsageError("expected --force LOG (or --manifest TESTS.csv)")
    if args.plot:
        figure_path(args.plot)
    if args.list_events:
        return list_events(args, options, fields)
    out = required_out(args)
    inputs = [p for p in (args.force, args.film, args.conditions) if p]
    outputs = [out] + ([Path(args.plot)] if args.plot else [])
    check_outputs(outputs, inputs)
    if args.plot and Path(args.plot).resolve() == out.resolve():
        raise UsageError("--plot and --out name the same file")
    if args.event == "all":
        return import_all(args, options, fields, out)
    if out.suffix.lower() != ".csv":
        raise UsageError(f"'{out}': expected a record file RECORD.csv")
    return _import_one(args, options, fields, out)


def _import_one(args, options, fields, out: Path) -> int:
    """One test (one opening of the log) as the record ``out``, and its figure."""
    from parashock.exceptions import EventChoiceError
    from parashock.ingest.importer import import_test
    from parashock.io.atomic import commit_outputs
    from parashock.io.record_write import format_record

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
        writers[Path(args.plot)] = log_figure(result.log, [result.event], Path(args.plot))
    commit_outputs(writers)
    for notice in result.notices:
        print(notice)
    print(_import_line(result, out))
    print(_peaks_line(result))
    return 0


def _import_line(result, out: Path) -> str:
    """``imported test_id: N rows, t = 0 at ...``: what was imported."""
    r = result.record
    return (
        f"imported {r.test_id}: {count(len(r.table), 'row')}, t = 0 at "
        f"{result.log.reading(result.time_zero)} on the log's clock, "
        f"{result.pre_trigger_rows} pre-trigger rows dropped"
        + (
            f", tare {result.tare_offset:.4g} {r.units['force']}"
            if result.tare_offset is not None
            else ""
        )
        + (f"; {r.header['tare']}" if "tare" in r.header else "")
    )


def _peaks_line(result) -> str:
    """``  snatch F lbf at t s; opening-force peak ...; filling time ... (source)``."""
    from parashock.units import from_si

    unit = result.record.units.get("force", "N")
    parts = []
    for what, force, time in (
        ("snatch", result.snatch_force, result.snatch_time),
        ("opening-force peak", result.peak_force, result.peak_time),
    ):
        if force is not None:
            value = float(from_si(force, unit, "force"))
            parts.append(f"{what} {value:.5g} {unit} at {time:.3f} s")
    if result.filling_time is None:
        parts.append("no filling time (no film, none on the sheet)")
    else:
        parts.append(
            f"filling time {result.filling_time:.4g} s ({result.filling_time_source})"
        )
    return "  " + "; ".join(parts)


register(
    "import",
    "import raw test data (force or acceleration log, film table, test sheet) as a record",
    _configure,
    _run,
)
