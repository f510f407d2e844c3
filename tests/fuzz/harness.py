"""What every fuzz case is held to, and the time limit that keeps a hang from blocking.

:func:`run_case` runs one call with every warning recorded, third-party log records
caught and a time limit (``SIGALRM``, with a ``faulthandler`` backstop that ends the
process if the call hangs where no signal gets through); :func:`problems` lists what
broke the promise: an exception that is not a ``ParashockError``, a warning that is not
a ``ParashockWarning``, a log line of another library, a hang, and whatever the
result's own check finds (values that are not finite, or not positive where the
quantity must be).
"""

from __future__ import annotations

import contextlib
import faulthandler
import logging
import math
import os
import signal
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

import parashock
from parashock.exceptions import ParashockError, ParashockWarning

REPO = Path(__file__).resolve().parents[2]

#: The inputs the campaigns mutate, where the repository keeps them.
SYNTH = REPO / "datasets" / "usaf-synthetic"
REALISTIC = REPO / "datasets" / "usaf-realistic"
CAMPAIGN = REPO / "datasets" / "raw-campaign"
FLIGHT = REPO / "datasets" / "whole-flight"
DATA = REPO / "tests" / "data"
RAW = DATA / "raw"
TABLES = REPO / "src" / "parashock" / "data"

PACKAGE = str(Path(parashock.__file__).resolve().parent)

CASE_LIMIT = float(os.environ.get("PARASHOCK_FUZZ_LIMIT", "10"))
"""Seconds a fuzz case may take before it counts as a hang."""

CLI_LIMIT = 2 * CASE_LIMIT
"""Seconds a command may take (a prediction alone takes 2-5 s on a busy core)."""

REGRESSION_LIMIT = 20.0
"""Seconds a regression test may take."""

BACKSTOP = 3.0
"""The process is ended (faulthandler, with every thread's traceback) after this many
times the limit, plus 30 s, when the alarm cannot interrupt the call (a C loop)."""


class CaseTimeout(BaseException):  # noqa: N818 - not an error of the code under test
    """A fuzz case ran past its time limit (a BaseException: no ``except Exception``
    in the code under test swallows it)."""


@contextlib.contextmanager
def time_limit(seconds: float, what: str = "case"):
    """Raise :class:`CaseTimeout` in the main thread after ``seconds``."""
    use_alarm = (
        hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )

    def on_alarm(signum, frame):
        raise CaseTimeout(f"{what}: still running after the {seconds:g} s limit (a hang)")

    previous = None
    if use_alarm:
        previous = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, seconds)
    faulthandler.dump_traceback_later(BACKSTOP * seconds + 30, exit=True)
    try:
        yield
    finally:
        if use_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
        faulthandler.cancel_dump_traceback_later()


class _LogRecorder(logging.Handler):
    def __init__(self):
        super().__init__(level=logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        if not record.name.startswith("parashock"):
            self.records.append(record)


@dataclass
class Outcome:
    """What one call did."""

    value: object = None
    error: BaseException | None = None
    warnings: list = field(default_factory=list)
    logs: list = field(default_factory=list)
    seconds: float = 0.0
    checked: list[str] = field(default_factory=list)


def _checked(value, check) -> list[str]:
    if check is None:
        return []
    try:
        return list(check(value))
    except CaseTimeout:
        raise
    except Exception as exc:  # noqa: BLE001 - a result that cannot even be read
        return ["the result fails when read: " + describe_error(exc)]


def run_case(call, check=None, limit: float = CASE_LIMIT, what: str = "case") -> Outcome:
    """Run ``call()``, then ``check(result)`` (its list of problems), with warnings
    recorded, logs caught and a time limit over both (the check reads lazy
    properties of the result, which users read too)."""
    outcome = Outcome()
    recorder = _LogRecorder()
    root = logging.getLogger()
    root.addHandler(recorder)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                with time_limit(limit, what):
                    outcome.value = call()
                    outcome.checked = _checked(outcome.value, check)
            except KeyboardInterrupt:
                raise
            except BaseException as exc:  # noqa: BLE001 - sorted out by problems()
                outcome.error = exc
        outcome.warnings = list(caught)
    finally:
        root.removeHandler(recorder)
        outcome.seconds = time.perf_counter() - start
    outcome.logs = recorder.records
    return outcome


# --------------------------------------------------------------------- reporting


def _short(path: str) -> str:
    path = str(path)
    if path.startswith(PACKAGE):
        return "src/parashock" + path[len(PACKAGE) :]
    if path.startswith(str(REPO)):
        return os.path.relpath(path, REPO)
    if "site-packages/" in path:
        return path.split("site-packages/", 1)[1]
    return path


def origin(exc: BaseException) -> str:
    """Where an exception was raised: the innermost frame in parashock, and the
    innermost frame of all when that is elsewhere (a library's)."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return "?"
    ours = [f for f in frames if f.filename.startswith(PACKAGE)]
    last = frames[-1]
    text = f"{_short(last.filename)}:{last.lineno} in {last.name}"
    if ours and ours[-1] is not last:
        mine = ours[-1]
        text = f"{_short(mine.filename)}:{mine.lineno} in {mine.name} -> {text}"
    return text


def describe_error(exc: BaseException) -> str:
    message = " ".join(str(exc).split())
    if len(message) > 300:
        message = message[:300] + "..."
    return f"{type(exc).__module__}.{type(exc).__qualname__}: {message} at {origin(exc)}"


def problems(outcome: Outcome) -> list[str]:
    """Everything the outcome breaks of the promise (empty: it held)."""
    found = []
    error = outcome.error
    if isinstance(error, CaseTimeout):
        where = origin(error)
        found.append(f"hang: {error} (interrupted at {where})")
    elif error is not None and not isinstance(error, ParashockError):
        found.append("exception that is not a ParashockError: " + describe_error(error))
    for w in outcome.warnings:
        if not issubclass(w.category, ParashockWarning):
            text = " ".join(str(w.message).split())[:200]
            found.append(
                f"warning escaped: {w.category.__name__}: {text} at "
                f"{_short(w.filename)}:{w.lineno}"
            )
    for record in outcome.logs:
        found.append(
            f"log line of another library: [{record.name} {record.levelname}] "
            f"{record.getMessage()[:200]} at {_short(record.pathname)}:{record.lineno}"
        )
    return _counted(found + outcome.checked)


def _counted(found: list[str]) -> list[str]:
    """Each problem once, in order, with how often it came (``(x16)``)."""
    counts: dict[str, int] = {}
    for p in found:
        counts[p] = counts.get(p, 0) + 1
    return [p if n == 1 else f"{p} (x{n})" for p, n in counts.items()]


def report(case: str, details: str, found: list[str]) -> str:
    lines = [f"fuzz case {case} broke the promise ({details}):"]
    lines += [f"  - {p}" for p in found]
    return "\n".join(lines)


# ------------------------------------------------------------- result checks

# Conditions fields (SI) that must be positive, and those that must be >= 0
POSITIVE = (
    "nominal_diameter",
    "suspended_mass",
    "snatch_velocity",
    "air_density",
    "filling_time",
    "suspension_line_length",
    "drag_coefficient",
    "full_open_area_ratio",
)
NON_NEGATIVE = ("parachute_mass", "load_drag_area")


def _bad_floats(values, name: str, *, nan_ok: bool = False) -> list[str]:
    array = np.asarray(values)
    if array.dtype.kind not in "fiub":
        return []
    array = array.astype(float)
    bad = ~np.isfinite(array)
    if nan_ok:
        bad &= ~np.isnan(array)
    if not bad.any():
        return []
    k = int(np.flatnonzero(bad)[0])
    return [f"{name}: {int(bad.sum())} values not finite (first {array.flat[k]!r} at {k})"]


def check_conditions(c, where: str) -> list[str]:
    found = []
    for name in (*POSITIVE, *NON_NEGATIVE, "trajectory_angle", "altitude"):
        value = getattr(c, name, None)
        if value is None:
            continue
        if not isinstance(value, int | float | np.floating) or not math.isfinite(value):
            found.append(f"{where} conditions.{name} = {value!r}: not a finite number")
        elif name in POSITIVE and not value > 0:
            found.append(f"{where} conditions.{name} = {value!r}: not positive")
        elif name in NON_NEGATIVE and value < 0:
            found.append(f"{where} conditions.{name} = {value!r}: negative")
    for derived in ("suspended_weight", "line_length"):
        value = getattr(c, derived, None)
        if isinstance(value, float) and not math.isfinite(value):
            found.append(f"{where} conditions.{derived} = {value!r}: not finite")
    return found


def _frame_floats(frame: pd.DataFrame, where: str, nan_ok: bool = True) -> list[str]:
    found = []
    for name in frame.columns:
        column = frame[name]
        if pd.api.types.is_numeric_dtype(column) and not pd.api.types.is_bool_dtype(column):
            found += _bad_floats(
                column.to_numpy(), f"{where} column '{name}'", nan_ok=nan_ok
            )
    return found


def check_record(record, where: str = "record") -> list[str]:
    """Conditions finite (positive where they must be); the table's numbers and their
    SI values finite (NaN marks an empty cell); time finite and increasing."""
    found = check_conditions(record.conditions, where)
    if record.table is None:
        return found
    found += _frame_floats(record.table, f"{where} table")
    data = record.data
    found += _frame_floats(data, f"{where} SI data")
    if "time" in data:
        t = data["time"].to_numpy(dtype=float)
        found += _bad_floats(t, f"{where} time")
        if t.size > 1 and np.all(np.isfinite(t)) and not np.all(np.diff(t) > 0):
            found.append(f"{where} time is not strictly increasing")
    if "projected_area" in data:
        area = data["projected_area"].to_numpy(dtype=float)
        if np.any(area[np.isfinite(area)] < 0):
            found.append(f"{where} projected_area negative")
    return found


def check_matrix(matrix, where: str = "matrix") -> list[str]:
    found = []
    for key, _, unit in matrix.columns:
        if unit is not None:
            found += _bad_floats(
                matrix.table[key].to_numpy(), f"{where} column '{key}'", nan_ok=True
            )
    for i, record in enumerate(matrix.records):
        found += check_conditions(record.conditions, f"{where} row {i + 1}")
    return found


def check_dataset(dataset) -> list[str]:
    found = []
    for record in dataset.records:
        found += check_record(record, f"record '{record.test_id}'")
    for matrix in dataset.matrices:
        found += check_matrix(matrix, f"matrix '{matrix.name}'")
    return found


def check_functions(functions, where: str = "functions") -> list[str]:
    found = []
    for name in ("T", "area_ratio", "inflow_ratio"):
        found += _bad_floats(getattr(functions, name), f"{where} {name}")
    a = np.asarray(functions.area_ratio, dtype=float)
    if np.all(np.isfinite(a)):
        if np.any(a <= 0):
            found.append(f"{where} area_ratio not positive (min {a.min()!r})")
        if np.any(np.diff(a) < 0):
            k = int(np.flatnonzero(np.diff(a) < 0)[0])
            found.append(f"{where} area_ratio decreases at row {k + 2} (non-monotone)")
    if len(functions.extra.columns):
        found += [
            p for p in _frame_floats(functions.extra, f"{where} extra") if "not finite" in p
        ]
    return found


def check_raw_table(table, where: str = "log") -> list[str]:
    found = []
    for name, column in table.columns.items():
        if column.numeric:
            found += _bad_floats(column.values, f"{where} column '{name}'", nan_ok=True)
        if len(column.values) != len(table.lines):
            found.append(
                f"{where} column '{name}': {len(column.values)} values, rows differ"
            )
    if table.time is not None:
        found += _bad_floats(table.time, f"{where} time base")
    return found


def check_film(film, where: str = "film") -> list[str]:
    found = _bad_floats(film.time, f"{where} time") + _bad_floats(
        film.values, f"{where} values"
    )
    area = film.area_si()
    found += _bad_floats(area, f"{where} area (SI)")
    finite = np.asarray(area, dtype=float)
    if np.any(finite[np.isfinite(finite)] < 0):
        found.append(f"{where} area negative")
    return found


def check_manifest(rows, where: str = "manifest") -> list[str]:
    found = []
    for row in rows:
        for key, value in row.items():
            if isinstance(value, float) and not math.isfinite(value):
                found.append(f"{where} line {row.get('line')}: {key} = {value!r}")
    return found


def check_import(result, where: str = "import") -> list[str]:
    record = getattr(result, "record", result)
    found = check_record(record, f"{where} record")
    for name in ("time_zero", "tare_offset"):
        value = getattr(result, name, None)
        if isinstance(value, float) and not math.isfinite(value):
            found.append(f"{where} {name} = {value!r}")
    return found


def check_events(events, where: str) -> list[str]:
    found = []
    for e in events:
        for name in ("time_zero", "end_time", "peak", "peak_factor", "free_fall"):
            value = getattr(e, name)
            if not math.isfinite(value):
                found.append(f"{where} event {e.number} {name} = {value!r}")
        if not e.filling_time > 0 or not math.isfinite(e.filling_time):
            found.append(f"{where} event {e.number} filling_time = {e.filling_time!r}")
    return found


def check_flight_log(log, where: str = "scan") -> list[str]:
    found = _bad_floats(log.time, f"{where} time") + _bad_floats(
        log.force, f"{where} force"
    )
    if not math.isfinite(log.weight) or not log.weight > 0:
        found.append(f"{where} weight = {log.weight!r}")
    return found + check_events(log.events, where)


def check_spec(spec, where: str = "spec") -> list[str]:
    found = []
    for v in spec.variables:
        for name, value in v.parameters.items():
            if not math.isfinite(value):
                found.append(f"{where} vary.{v.key}.{name} = {value!r}")
        if v.values is not None:
            found += _bad_floats(v.values, f"{where} vary.{v.key}.values")
        weights = getattr(v, "weights", None)
        if weights is not None and not isinstance(weights, str):
            found += _bad_floats(weights, f"{where} vary.{v.key}.weights")
    return found


def check_extraction(result, where: str = "extraction") -> list[str]:
    found = _frame_floats(result.table, f"{where} table", nan_ok=False)
    found += check_functions(result.functions(), f"{where} functions")
    return found


def check_batch(batch, where: str = "batch") -> list[str]:
    """Every case that is not a failure has a finite positive F_max and t_f."""
    found = []
    for k in range(len(batch)):
        if k in batch.failures:
            continue
        for name in ("max_force", "filling_time"):
            value = float(getattr(batch, name)[k])
            if not math.isfinite(value) or not value > 0:
                found.append(f"{where} case {k}: {name} = {value!r} reported as a success")
        peak = float(batch.peak_time[k])
        if not math.isfinite(peak) or peak < 0:
            found.append(f"{where} case {k}: peak_time = {peak!r} reported as a success")
    return found


def check_intervals(bounds, where: str = "intervals") -> list[str]:
    found = []
    for key, (low, high) in bounds.items():
        low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        ok = np.isfinite(low) & np.isfinite(high) & (low > 0) & (high >= low)
        if not ok.all():
            found.append(f"{where} {key}: [{low[0]!r}, {high[0]!r}] returned")
    return found
