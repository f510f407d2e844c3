"""``parashock sweep``: a design table or a Monte Carlo dispersion, on Dask."""

from __future__ import annotations

from parashock.cli._arguments import add_engine, add_level, add_model_options, add_units
from parashock.cli._common import (
    UsageError,
    check_kind,
    check_outputs,
    checked_level,
    count,
    functions_path,
    model_options,
    register,
)


def _configure(p):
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
    add_engine(p)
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
    add_level(p)
    add_units(p, "the printed summary (the file holds SI)")
    add_model_options(p)


def _run(args) -> int:
    from parashock.io.tables import read_functions
    from parashock.sweeps import read_spec, sweep

    if bool(args.design) == bool(args.monte_carlo):
        raise UsageError("expected DESIGN.csv or --monte-carlo SPEC.toml (one of them)")
    if args.workers < 1:
        raise UsageError(f"option --workers: expected 1 or more, found {args.workers}")
    if args.chunk < 1:
        raise UsageError(f"option --chunk: expected 1 or more, found {args.chunk}")
    table = functions_path(args)
    source = args.design or args.monte_carlo
    check_outputs([args.out, args.plot], [source, table])
    check_kind("--plot", args.plot, "figure")
    options = model_options(args)
    functions = read_functions(table)
    level = checked_level(args) if args.intervals else None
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
        progress="auto",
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
        f"wrote {count(summary.cases, 'case')} to {args.out} ({summary.failed} failed, "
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
    _configure,
    _run,
)
