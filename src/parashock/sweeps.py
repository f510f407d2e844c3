"""Design sweeps and Monte Carlo dispersions: many cases through the batch solver.

Loads analysts run dispersions: weight, velocity, altitude, trajectory angle and
canopy size drawn from distributions, thousands to millions of cases, to find the
design opening load and its probability. :func:`sweep` takes the cases from a test
matrix (a design table) or from a Monte Carlo specification (:func:`read_spec`),
solves them in chunks with the batch solver, in process or on a Dask cluster
(``workers`` local processes, or an existing scheduler by address), and writes one
row per case, chunk by chunk, so that memory stays flat with the case count.

The batch solver's result for a case does not depend on the other cases of its
batch (fixed steps per case, element-wise arithmetic), so the rows are
bit-identical whatever the chunk size, the number of workers or the scheduler.

A Monte Carlo specification (TOML)::

    cases = 100000
    seed = 1
    sampling = "lhs"            # "random", "lhs" or "sobol" (scipy.stats.qmc)

    [nominal]                   # the record header keys of the design
    nominal_diameter = "35 ft"
    suspended_weight = "600 lbf"
    snatch_velocity = "250 ft/s"
    altitude = "5000 ft"

    [vary.suspended_weight]     # one table per dispersed quantity
    distribution = "normal"
    mean = "600 lbf"            # default: the nominal value
    std = "30 lbf"

    [vary.snatch_velocity]
    distribution = "uniform"
    low = "220 ft/s"
    high = "280 ft/s"

Distributions: ``normal`` (``mean``, ``std``), ``uniform`` (``low``, ``high``),
``lognormal`` (``median``, ``sigma``: the standard deviation of ln x, a plain
number), ``triangular`` (``low``, ``mode``, ``high``) and ``list`` (``values``, and
optional ``weights``).
"""

from __future__ import annotations

import json
import math
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats
from scipy.stats import qmc

from parashock.atmosphere import air_density
from parashock.cluster import dask_client
from parashock.exceptions import FileFormatError, InputError, OptionsError, ValueRangeError
from parashock.io.fields import QUANTITY_FIELDS, conditions_from_fields
from parashock.units import STANDARD_GRAVITY, parse_number_and_unit, to_si

__all__ = [
    "DISTRIBUTIONS",
    "SAMPLINGS",
    "SWEEP_COLUMNS",
    "Distribution",
    "Spec",
    "read_spec",
    "sample",
    "sweep",
    "SweepSummary",
    "DEFAULT_CHUNK",
]

DISTRIBUTIONS = ("normal", "uniform", "lognormal", "triangular", "list")
SAMPLINGS = ("random", "lhs", "sobol")
DEFAULT_CHUNK = 4096
"""Cases per chunk: large enough that the batch solver's per-step overhead is
spread thin (its cost per case levels off above ~2,000), small enough for flat
memory."""

#: Output columns beside the inputs: the solution of every case.
SWEEP_COLUMNS = (
    "max_force",
    "peak_time",
    "filling_time",
    "opening_force_factor",
    "status",
)

#: Quantities a sweep may vary: header keys with the kind of quantity each is.
VARIABLE = {
    k: QUANTITY_FIELDS[k]
    for k in (
        "nominal_diameter",
        "suspended_weight",
        "suspended_mass",
        "snatch_velocity",
        "altitude",
        "air_density",
        "trajectory_angle",
        "parachute_weight",
        "parachute_mass",
        "suspension_line_length",
        "load_drag_area",
        "drag_coefficient",
    )
}


@dataclass
class Distribution:
    """One dispersed quantity: its distribution and parameters in SI."""

    key: str
    kind: str
    parameters: dict
    values: np.ndarray | None = None
    weights: np.ndarray | None = None

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The quantity at the probabilities ``u`` (inverse CDF). [SI]"""
        p = self.parameters
        if self.kind == "normal":
            return stats.norm.ppf(u, loc=p["mean"], scale=p["std"])
        if self.kind == "uniform":
            return p["low"] + u * (p["high"] - p["low"])
        if self.kind == "lognormal":
            return p["median"] * np.exp(p["sigma"] * stats.norm.ppf(u))
        if self.kind == "triangular":
            width = p["high"] - p["low"]
            c = (p["mode"] - p["low"]) / width
            return stats.triang.ppf(u, c, loc=p["low"], scale=width)
        cumulative = np.cumsum(self.weights) / np.sum(self.weights)
        index = np.searchsorted(cumulative, u, side="right")
        return self.values[np.minimum(index, self.values.size - 1)]


@dataclass
class Spec:
    """A Monte Carlo specification (see the module's description)."""

    nominal: dict[str, str]
    variables: list[Distribution]
    cases: int
    seed: int = 0
    sampling: str = "random"
    source: str | None = None


def _quantity(text, key: str, source, where: str) -> float:
    kind = VARIABLE[key]
    number, unit = parse_number_and_unit(str(text), kind, field=f"{where}", source=source)
    return float(to_si(number, unit, kind))


def _distribution(key: str, table, nominal: dict, source) -> Distribution:
    where = f"vary.{key}"
    if key not in VARIABLE:
        raise InputError(
            f"expected a quantity among {', '.join(VARIABLE)}, found '{key}'",
            source=source,
            field=where,
        )
    if not isinstance(table, dict):
        raise FileFormatError(
            f"expected a table [{where}] with a distribution, found {table!r}",
            source=source,
            field=where,
        )
    kind = table.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise InputError(
            f"expected a distribution among {', '.join(DISTRIBUTIONS)}, found {kind!r}",
            source=source,
            field=f"{where}.distribution",
        )
    needed = {
        "normal": ("mean", "std"),
        "uniform": ("low", "high"),
        "lognormal": ("median", "sigma"),
        "triangular": ("low", "mode", "high"),
        "list": ("values",),
    }[kind]
    table = dict(table)
    for name in ("mean", "median", "mode"):
        if name in needed and name not in table and key in nominal:
            table[name] = nominal[key]  # centred on the nominal design
    missing = [n for n in needed if n not in table]
    if missing:
        raise InputError(
            f"expected the {kind} distribution's {', '.join(missing)}, found none",
            source=source,
            field=where,
        )
    if kind == "list":
        values = np.array(
            [_quantity(v, key, source, f"{where}.values") for v in table["values"]]
        )
        weights = np.asarray(table.get("weights", np.ones(values.size)), dtype=float)
        if values.size == 0 or weights.shape != values.shape or np.any(weights < 0):
            raise ValueRangeError(
                "expected values with as many weights >= 0", source=source, field=where
            )
        return Distribution(key, kind, {}, values, weights)
    parameters = {}
    for name in needed:
        if name == "sigma":
            parameters[name] = float(table[name])
        else:
            parameters[name] = _quantity(table[name], key, source, f"{where}.{name}")
    _check_parameters(kind, parameters, source, where)
    return Distribution(key, kind, parameters)


def _check_parameters(kind, p, source, where) -> None:
    bad = None
    if kind == "normal" and not p["std"] > 0:
        bad = f"a standard deviation > 0 (a constant goes in [nominal]), found {p['std']:g}"
    elif kind == "lognormal" and not (p["sigma"] > 0 and p["median"] > 0):
        bad = "sigma > 0 (a constant goes in [nominal]) and a positive median"
    elif kind == "uniform" and not p["high"] > p["low"]:
        bad = "high > low"
    elif kind == "triangular" and not p["low"] <= p["mode"] <= p["high"] > p["low"]:
        bad = "low <= mode <= high, low < high"
    if bad:
        raise ValueRangeError(f"expected {bad}", source=source, field=where)


def read_spec(path) -> Spec:
    """Read a Monte Carlo specification (TOML; see the module's description)."""
    from parashock.io.csvtext import read_text

    path = Path(path)
    source = str(path)
    try:
        data = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"expected TOML, found: {exc}", source=source) from None
    known = {"cases", "seed", "sampling", "nominal", "vary"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(
            f"expected keys among {', '.join(sorted(known))}, found {', '.join(unknown)}",
            source=source,
            field=unknown[0],
        )
    nominal = {k: str(v) for k, v in data.get("nominal", {}).items()}
    cases = data.get("cases")
    if not isinstance(cases, int) or cases < 1:
        raise ValueRangeError(
            f"expected a whole number of cases >= 1, found {cases!r}",
            source=source,
            field="cases",
        )
    sampling = data.get("sampling", "random")
    if sampling not in SAMPLINGS:
        raise InputError(
            f"expected sampling among {', '.join(SAMPLINGS)}, found {sampling!r}",
            source=source,
            field="sampling",
        )
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or seed < 0:
        raise ValueRangeError(
            f"expected a seed >= 0, found {seed!r}", source=source, field="seed"
        )
    variables = [
        _distribution(k, v, nominal, source) for k, v in data.get("vary", {}).items()
    ]
    # the nominal design must be a valid case on its own
    conditions_from_fields({"test_id": "nominal", **nominal}, source=source)
    return Spec(nominal, variables, cases, seed, sampling, source)


def sample(spec: Spec) -> pd.DataFrame:
    """The dispersed quantities of every case (SI), one column per quantity.

    ``random`` draws independent uniforms (numpy's PCG64 from the seed); ``lhs``
    a Latin hypercube and ``sobol`` a scrambled Sobol' sequence (scipy.stats.qmc,
    seeded); each column goes through its distribution's inverse CDF.
    """
    d = len(spec.variables)
    if d == 0:
        return pd.DataFrame(index=range(spec.cases))
    if spec.sampling == "random":
        u = np.random.default_rng(spec.seed).random((spec.cases, d))
    elif spec.sampling == "lhs":
        u = qmc.LatinHypercube(d=d, seed=spec.seed).random(spec.cases)
    else:
        with warnings.catch_warnings():  # balance needs 2^m points; any n is valid
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d=d, scramble=True, seed=spec.seed).random(spec.cases)
    return pd.DataFrame({v.key: v.ppf(u[:, j]) for j, v in enumerate(spec.variables)})


def _cases(nominal, inputs: pd.DataFrame) -> list:
    """The nominal conditions with each row's dispersed quantities (SI).

    The fields the quantities set are computed for the whole block at once
    (weights to masses; altitudes to air densities through the standard
    atmosphere, which costs ~0.3 ms a call one case at a time).
    """
    changes = {}
    for key in inputs.columns:
        values = inputs[key].to_numpy(dtype=float)
        if key == "suspended_weight":
            changes["suspended_mass"] = values / STANDARD_GRAVITY
        elif key == "parachute_weight":
            changes["parachute_mass"] = values / STANDARD_GRAVITY
        elif key == "altitude":
            changes["altitude"] = values
            changes["air_density"] = np.asarray(air_density(values), dtype=float)
        else:
            changes[key] = values
    names = list(changes)
    columns = [changes[n].tolist() for n in names]
    return (
        [
            nominal.replace(**dict(zip(names, row, strict=True)))
            for row in zip(*columns, strict=True)
        ]
        if names
        else [nominal] * len(inputs)
    )


# ------------------------------------------------------------------ execution


@dataclass
class _Job:
    """What every chunk needs: the pair, the options, and how to build its cases."""

    functions: object
    options: object
    nominal: object = None
    conditions: Sequence | None = None
    inputs: pd.DataFrame | None = None
    intervals: tuple | None = None


def _solve_chunk(job: _Job, start: int, stop: int) -> pd.DataFrame:
    """Rows ``start:stop`` of the sweep (run in process or on a Dask worker)."""
    from parashock.forward.batch import solve_batch

    inputs = job.inputs.iloc[start:stop]
    if job.conditions is not None:
        cases = list(job.conditions[start:stop])
    else:
        cases = _cases(job.nominal, inputs)
    batch = solve_batch(job.functions, cases, job.options, histories=False, errors="report")
    out = inputs.reset_index(drop=True).copy()
    out.insert(0, "case", np.arange(start, stop))
    for q in SWEEP_COLUMNS[:-1]:
        out[q] = getattr(batch, q)
    out["status"] = [batch.status(i) for i in range(len(cases))]
    if job.intervals is not None:
        calibration, level = job.intervals
        low, high = calibration.intervals(cases, level, job.options)["max_force"]
        out["max_force_low"], out["max_force_high"] = low, high
    return out


@dataclass
class SweepSummary:
    """What a sweep found.

    Attributes
    ----------
    cases, failed : int
    extrapolated : int
        Cases solved but outside the model's range (their ``status`` says why).
    percentiles : dict of float to float
        F_max at the 50th, 90th, 99th and 99.9th percentiles of the solved cases. [N]
    worst : pandas.Series
        The row of the largest F_max.
    influence : dict of str to float
        Spearman rank correlation of F_max with each varied input.
    path : pathlib.Path or None
        Where the rows were written.
    """

    cases: int
    failed: int
    percentiles: dict
    worst: pd.Series | None
    influence: dict = field(default_factory=dict)
    path: Path | None = None
    sample: pd.DataFrame | None = None
    extrapolated: int = 0


PERCENTILES = (50.0, 90.0, 99.0, 99.9)
_SUMMARY_ROWS = 200_000
"""Rows kept for the worst case, the inputs' influence and the figure: every case
below that, a regular subsample above (the percentiles come from every case)."""


def _chunks(job: _Job, n: int, chunk: int, client, progress: bool):
    """The chunks' rows in case order, computed in process or on the cluster."""
    from tqdm.auto import tqdm

    bounds = [(s, min(s + chunk, n)) for s in range(0, n, chunk)]
    bar = tqdm(total=n, desc="sweep", unit="case", disable=None if progress else True)
    try:
        if client is None:
            for start, stop in bounds:
                rows = _solve_chunk(job, start, stop)
                bar.update(stop - start)
                yield rows
            return
        from distributed import wait

        remote = client.scatter(job, broadcast=True)
        window = 2 * max(1, len(client.scheduler_info()["workers"]))
        futures = []
        for start, stop in bounds:
            futures.append(client.submit(_solve_chunk, remote, start, stop, pure=False))
            while len(futures) >= window:  # bounded work in flight: flat memory
                rows = futures.pop(0).result()
                bar.update(len(rows))
                yield rows
        wait(futures)
        for future in futures:
            rows = future.result()
            bar.update(len(rows))
            yield rows
    finally:
        bar.close()


#: The kind of quantity of each column a sweep writes.
COLUMN_KINDS = {
    **VARIABLE,
    "max_force": "force",
    "max_force_low": "force",
    "max_force_high": "force",
    "peak_time": "time",
    "filling_time": "time",
    "opening_force_factor": "dimensionless",
}


def si_units(columns) -> dict[str, str]:
    """The SI unit of each column of a sweep's rows (``""`` for plain numbers)."""
    from parashock.units import unit_table

    table = unit_table("si")
    return {c: table[COLUMN_KINDS[c]] for c in columns if c in COLUMN_KINDS}


def labelled(frame: pd.DataFrame, units: str | None) -> pd.DataFrame:
    """The rows in ``units`` (``"imperial"``/``"si"``), each name with its unit."""
    if units is None:
        return frame
    from parashock.units import from_si, unit_table

    table = unit_table(units)
    out = {}
    for name in frame.columns:
        kind = COLUMN_KINDS.get(name)
        if kind is None or kind == "dimensionless":
            out[name] = frame[name]
        else:
            unit = table[kind]
            out[f"{name} [{unit}]"] = from_si(frame[name].to_numpy(dtype=float), unit, kind)
    return pd.DataFrame(out)


class _Writer:
    """Rows appended chunk by chunk to Parquet, CSV or HDF5."""

    def __init__(self, path: Path):
        self.path = path
        self.suffix = path.suffix.lower()
        self.parquet = None
        self.h5 = None
        self.rows = 0

    def write(self, frame: pd.DataFrame) -> None:
        if self.suffix == ".parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(frame, preserve_index=False)
            if self.parquet is None:
                units = json.dumps(si_units(frame.columns))
                schema = table.schema.with_metadata({"parashock_units": units})
                self.parquet = pq.ParquetWriter(self.path, schema)
            self.parquet.write_table(table.cast(self.parquet.schema))
        elif self.suffix == ".csv":
            frame.to_csv(
                self.path,
                mode="a",
                header=self.rows == 0,
                index=False,
                float_format="%.17g",
            )
        else:
            self._write_h5(frame)
        self.rows += len(frame)

    def _write_h5(self, frame: pd.DataFrame) -> None:
        import h5py

        if self.h5 is None:
            self.h5 = h5py.File(self.path, "w")
            group = self.h5.create_group("sweep")
            units = si_units(frame.columns)
            for name in frame.columns:
                numeric = pd.api.types.is_numeric_dtype(frame[name])
                kind = "f8" if numeric else h5py.string_dtype()
                if name == "case":
                    kind = "i8"
                data = group.create_dataset(name, shape=(0,), maxshape=(None,), dtype=kind)
                data.attrs["unit"] = units.get(name, "")
        group = self.h5["sweep"]
        for name in frame.columns:
            data = group[name]
            data.resize((self.rows + len(frame),))
            numeric = pd.api.types.is_numeric_dtype(frame[name])
            data[self.rows :] = frame[name].to_numpy(dtype=None if numeric else object)

    def close(self) -> None:
        if self.parquet is not None:
            self.parquet.close()
        if self.h5 is not None:
            self.h5.close()


OUTPUT_SUFFIXES = (".parquet", ".csv", ".h5")


def _check_writer(path: Path) -> None:
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        raise OptionsError(
            f"--out: expected RESULTS.parquet, .csv or .h5, found '{path.name}'"
        )
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise OptionsError(
                "--out .parquet needs pyarrow: pip install 'parashock[distributed]' "
                "(or write .csv or .h5)"
            ) from None


def sweep(
    functions,
    cases=None,
    *,
    spec: Spec | None = None,
    options=None,
    out=None,
    workers: int | None = None,
    scheduler: str | None = None,
    chunk: int = DEFAULT_CHUNK,
    level: float | None = None,
    progress: bool = False,
) -> tuple[pd.DataFrame | None, SweepSummary]:
    """Solve many cases in chunks, in process or on Dask; write or return the rows.

    Parameters
    ----------
    functions : InputFunctions
        The pair of input functions.
    cases : sequence of Conditions or TestMatrix, optional
        The design's cases (a test matrix's rows), or ``spec``.
    spec : Spec, optional
        A Monte Carlo specification (:func:`read_spec`).
    options : ModelOptions, optional
    out : str or pathlib.Path, optional
        Write the rows there (``.parquet``, ``.csv`` or ``.h5``), chunk by chunk,
        whole or not at all; without it the rows are returned. The columns are
        named as in the format (``max_force``, ``peak_time``...) and hold SI values
        (N, s, m, kg/m^3, rad); Parquet files carry the units in their schema
        metadata (``parashock_units``, JSON), HDF5 files as each dataset's
        ``unit`` attribute.
    workers : int, optional
        Local Dask worker processes (default 1: in process, no cluster).
    scheduler : str, optional
        Address of a running dask.distributed scheduler (``tcp://host:8786``).
    chunk : int, optional
        Cases per chunk.
    level : float, optional
        Also each case's CV+ interval of F_max at this level (the table must carry
        the residuals; it costs one solve per fold and case: 30 times the sweep).
    progress : bool, optional

    Returns
    -------
    tuple
        ``(rows or None, SweepSummary)``; rows in case order, SI units.
    """
    from parashock.options import ModelOptions

    options = options or ModelOptions()
    if not isinstance(chunk, int) or chunk < 1:
        raise OptionsError(f"chunk: expected a whole number >= 1, found {chunk!r}")
    if out is not None:
        _check_writer(Path(out))
    job = _job(functions, cases, spec, options, level)
    n = len(job.inputs)
    with dask_client(workers, scheduler) as client:
        return _run(job, n, chunk, client, progress, out)


def _run(job, n, chunk, client, progress, out):
    """Every chunk through the solver; the rows returned, or written chunk by chunk."""
    if out is None:
        table = pd.concat(list(_chunks(job, n, chunk, client, progress)), ignore_index=True)
        force = table["max_force"].to_numpy(dtype=float)
        failed = _count(table["status"])
        return table, _summary(table, force, failed, n, None)
    from parashock.io.atomic import commit_outputs

    keep = max(1, math.ceil(n / _SUMMARY_ROWS))
    kept, forces, failed = [], [], [0, 0]

    def write(tmp: Path) -> None:
        writer = _Writer(tmp)
        try:
            for rows in _chunks(job, n, chunk, client, progress):
                writer.write(rows)
                kept.append(rows[rows["case"] % keep == 0])
                forces.append(rows["max_force"].to_numpy(dtype=float))
                counts = _count(rows["status"])
                failed[0] += counts[0]
                failed[1] += counts[1]
        finally:
            writer.close()

    path = Path(out)
    commit_outputs({path: write})
    table = pd.concat(kept, ignore_index=True)
    return None, _summary(table, np.concatenate(forces), tuple(failed), n, path)


def _count(status: pd.Series) -> tuple[int, int]:
    """(failed, extrapolated) cases of a status column."""
    text = status.astype(str)
    return int(text.str.startswith("failed").sum()), int(
        text.str.startswith("extrapolated").sum()
    )


def _job(functions, cases, spec, options, level) -> _Job:
    intervals = None
    if level is not None:
        from parashock.intervals import Calibration, check_level

        calibration = Calibration.from_table(functions)
        if calibration is None:
            raise InputError(
                "expected a function table with interval residuals (derive --intervals), "
                "found none"
            )
        if calibration.mode != options.mode:
            raise InputError(
                f"expected interval residuals of the {options.mode} mode, found "
                f"{calibration.mode}"
            )
        intervals = (calibration, check_level(level))
    if spec is not None:
        nominal = conditions_from_fields({"test_id": "nominal", **spec.nominal})
        return _Job(
            functions, options, nominal=nominal, inputs=sample(spec), intervals=intervals
        )
    if cases is None:
        raise OptionsError("expected cases (a design) or a Monte Carlo spec")
    records = getattr(cases, "records", cases)
    conditions = [getattr(c, "conditions", c) for c in records]
    inputs = pd.DataFrame(
        {
            "test_id": [getattr(r, "test_id", str(i)) for i, r in enumerate(records)],
            "nominal_diameter": [c.nominal_diameter for c in conditions],
            "suspended_weight": [c.suspended_weight for c in conditions],
            "snatch_velocity": [c.snatch_velocity for c in conditions],
            "air_density": [c.air_density for c in conditions],
            "trajectory_angle": [c.trajectory_angle for c in conditions],
        }
    )
    return _Job(
        functions, options, conditions=conditions, inputs=inputs, intervals=intervals
    )


def _summary(table: pd.DataFrame, force, counts, cases: int, path) -> SweepSummary:
    """Percentiles of every case's F_max; the worst case and the inputs' influence.

    The last two come from ``table``: every case, or a regular subsample of a long
    sweep.
    """
    ok = np.isfinite(force)
    percentiles = (
        {p: float(np.percentile(force[ok], p)) for p in PERCENTILES} if ok.any() else {}
    )
    shown = table["max_force"].to_numpy(dtype=float)
    good = np.isfinite(shown)
    worst = table.iloc[int(np.nanargmax(shown))] if good.any() else None
    influence = {}
    for name in table.columns:
        if name in ("case", "test_id", *SWEEP_COLUMNS, "max_force_low", "max_force_high"):
            continue
        values = table[name].to_numpy(dtype=float)
        if good.sum() > 2 and np.ptp(values[good]) > 0:
            influence[name] = float(stats.spearmanr(values[good], shown[good]).statistic)
    failed, extrapolated = counts
    return SweepSummary(
        cases, failed, percentiles, worst, influence, path, table, extrapolated
    )
