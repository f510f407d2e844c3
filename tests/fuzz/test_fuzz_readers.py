"""Every reader, in process, on mutants of every input kind.

Each case is one seed of one target (``record-7``): the seed picks the input and the
mutations (tests/fuzz/mutate.py), the reader runs under the time limit with every
warning recorded, and the case fails, naming its seed, when anything escapes that is
not a ``ParashockError`` or a ``ParashockWarning``, when another library logs, when a
result read without complaint holds a value that is not finite (or not positive where
the quantity must be), or when the call hangs.

The fast part (``FAST`` cases a target) runs in the default suite; the long campaign,
``PARASHOCK_FUZZ_CASES`` cases over the targets (default 3000), is marked slow::

    PARASHOCK_FUZZ_CASES=3000 python -m pytest tests/fuzz -m slow
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock.ingest import import_test, read_manifest, read_test_sheet, scan_log
from parashock.ingest.logs import read_log
from tests.conftest import DISPERSION

from .harness import (
    CAMPAIGN,
    DATA,
    FLIGHT,
    RAW,
    REALISTIC,
    REPO,
    SYNTH,
    TABLES,
    check_batch,
    check_conditions,
    check_dataset,
    check_extraction,
    check_film,
    check_flight_log,
    check_functions,
    check_import,
    check_intervals,
    check_manifest,
    check_matrix,
    check_raw_table,
    check_record,
    check_spec,
    problems,
    report,
    run_case,
)
from .mutate import (
    mutate,
    mutate_binary,
    mutate_channels,
    mutate_h5,
    mutate_rows,
    poison_number,
    rng_for,
)

pytestmark = pytest.mark.xdist_group("fuzz-readers")


RECORDS = [
    SYNTH / "003ft-2lb-120fps-A.csv",
    SYNTH / "005ft-300lb-200fps-A.csv",
    SYNTH / "020ft-1000lb-330fps-A.csv",
    SYNTH / "003ft-0.5lb-085fps-A.csv",
    REALISTIC / "005ft-300lb-200fps-RA.csv",
    DATA / "record_valid.csv",
    RAW / "expected.csv",
]
MATRICES = [SYNTH / "peak-only.csv", DATA / "matrix_valid.csv"]
DATASET = [DATA / "record_valid.csv", DATA / "matrix_valid.csv", RECORDS[0]]
FUNCTION_TABLES = [
    TABLES / "unique_functions.csv",
    TABLES / "unique_functions.csv",
    TABLES / "unique_functions_continuity.csv",
]
CAMPAIGN_TESTS = [  # (log, film, sheet, options), as tests.csv gives them
    (
        "028ft-439lb-225fps-A.txt",
        "028ft-439lb-225fps-A-film.csv",
        "028ft-439lb-225fps-A.toml",
        {"tare": True, "frame_rate": "25.64 fps", "frame_zero": 1000},
    ),
    (
        "028ft-439lb-225fps-B.csv",
        "028ft-439lb-225fps-B-film.csv",
        "028ft-439lb-225fps-B.toml",
        {
            "tare": True,
            "frame_rate": "29.77 fps",
            "frame_zero": 1000,
            "force_column": "Kraft",
            "force_scale": "0.0125 lbf",
            "time_column": "Zeit",
        },
    ),
    (
        "028ft-200lb-225fps-A.tdms",
        "028ft-200lb-225fps-A-film.csv",
        "028ft-200lb-225fps-A.toml",
        {"tare": True, "frame_rate": "56.57 fps", "frame_zero": 1000},
    ),
]
FIXTURE_LOGS = [  # tests/data/raw, with tests/data/raw/fixture.toml
    ("preamble.txt", {}),
    ("paren_units.csv", {}),
    ("units_row.csv", {}),
    ("decimal_comma.csv", {}),
    ("clock.csv", {}),
    ("datetime.csv", {}),
    ("seconds_index.csv", {}),
    ("three_axis.csv", {"acceleration_column": "ax,ay,az"}),
    ("one_axis.csv", {"acceleration_column": "ax"}),
    ("one_axis.csv", {"acceleration_column": "-ax", "acceleration_kind": "kinematic"}),
]
FLIGHTS = [
    ("serial-imu.txt", {"acceleration_column": "ax,ay,az"}),
    (
        "sensor-box.csv",
        {"acceleration_column": "AccX,AccY,AccZ", "counter_column": "Fraction"},
    ),
]
SPEC = (
    """cases = 40
seed = 11
sampling = "random"

[nominal]
nominal_diameter = "35 ft"
suspended_weight = "600 lbf"
snatch_velocity = "250 ft/s"
altitude = "5000 ft"


[vary.parachute_weight]
distribution = "lognormal"
median = "20 lbf"
sigma = 0.1
"""
    + DISPERSION
)

# cases a target in the default suite; the long campaign shares PARASHOCK_FUZZ_CASES
# among the targets in the same proportions
FAST = {
    "record": 24,
    "matrix": 12,
    "dataset": 10,
    "dataset-h5": 10,
    "functions": 12,
    "log-text": 24,
    "log-xlsx": 10,
    "log-tdms": 14,
    "film": 16,
    "sheet": 12,
    "manifest": 10,
    "import": 20,
    "scan": 3,
    "spec": 12,
    "extract": 14,
}
LONG_CASES = int(os.environ.get("PARASHOCK_FUZZ_CASES", "3000"))
LONG_FIRST_SEED = 100_000  # the long campaign's seeds are not the fast part's


def _cases(counts: dict[str, int], first: int = 0, groups: int = 2) -> list:
    """One param per case, spread over ``groups`` xdist groups (the corpus is per
    worker anyway: a group only keeps a share of the cases on one worker)."""
    names = [f"{target}-{first + k}" for target, n in counts.items() for k in range(n)]
    return [
        pytest.param(name, marks=pytest.mark.xdist_group(f"fuzz-readers-{i % groups}"))
        for i, name in enumerate(names)
    ]


def _long_counts() -> dict[str, int]:
    total = sum(FAST.values())
    return {t: max(1, round(LONG_CASES * n / total)) for t, n in FAST.items()}


# ---------------------------------------------------------------------- corpus


@pytest.fixture(scope="session")
def corpus(tmp_path_factory):
    """Inputs made here: raw tests in the generator's styles (xlsx, TDMS, counts,
    acceleration), an HDF5 dataset, a function table without interval data."""
    from nptdms import TdmsFile

    from parashock.functions import InputFunctions
    from parashock.synth.rawlogs import write_raw_test

    root = tmp_path_factory.mktemp("fuzz-corpus")
    record = ps.read_record(RECORDS[0])
    raw = {}
    for style in ("xlsx", "tdms", "semicolon", "accel", "accel-kinematic"):
        raw[style] = write_raw_test(record, root / style, style=style, seed=3)
    h5 = root / "dataset.h5"
    ps.write_dataset(ps.read_dataset(DATASET), h5)
    shipped = ps.read_functions(FUNCTION_TABLES[0])
    plain = root / "plain_functions.csv"
    ps.write_functions(
        InputFunctions(shipped.T, shipped.area_ratio, shipped.inflow_ratio), plain
    )
    import openpyxl

    workbook = openpyxl.load_workbook(raw["xlsx"].log)
    sheet = workbook.worksheets[0]
    rows = [list(r) for r in sheet.iter_rows(values_only=True)]
    channels = []
    for path in (CAMPAIGN / CAMPAIGN_TESTS[2][0], raw["tdms"].log):
        tdms = TdmsFile.read(path)
        channels.append(
            [
                {
                    "group": g.name,
                    "name": c.name,
                    "data": c[:],
                    "properties": dict(c.properties),
                }
                for g in tdms.groups()
                for c in g.channels()
            ]
        )
    return {
        "raw": raw,
        "h5": h5,
        "plain_functions": plain,
        "xlsx_rows": rows,
        "xlsx_sheet": sheet.title,
        "tdms_channels": channels,
    }


# ------------------------------------------------------------------ mutants


def _rel(path: Path) -> str:
    try:
        return str(Path(path).relative_to(REPO))
    except ValueError:
        return str(path)


def _text_mutant(source: Path, case: str, target: Path) -> str:
    mutant = mutate(Path(source).read_bytes(), case)
    target.write_bytes(mutant.data)
    return (
        f"input {_rel(source)} -> {target}; ops: {mutant.describe()}; reproduce: "
        f"python tests/fuzz/mutate.py {_rel(source)} {case} OUT"
    )


def _binary_mutant(source: Path, case: str, target: Path) -> str:
    mutant = mutate_binary(Path(source).read_bytes(), case)
    target.write_bytes(mutant.data)
    return (
        f"input {_rel(source)} -> {target}; ops: {mutant.describe()}; reproduce: "
        f"python tests/fuzz/mutate.py {_rel(source)} {case} OUT --binary"
    )


def _write_xlsx(rows, title: str, target: Path) -> None:
    import openpyxl
    from openpyxl.cell.cell import ILLEGAL_CHARACTERS_RE

    workbook = openpyxl.Workbook()
    sheet = workbook.active
    sheet.title = title
    for row in rows:
        sheet.append(
            [
                ILLEGAL_CHARACTERS_RE.sub("", c)[:32000] if isinstance(c, str) else c
                for c in row
            ]
        )
    workbook.save(target)


def _xlsx_mutant(corpus, case: str, target: Path) -> str:
    rng = rng_for(case + ":xlsx")
    if rng.random() < 0.25:
        return _binary_mutant(corpus["raw"]["xlsx"].log, case, target)
    rows, ops = mutate_rows(corpus["xlsx_rows"], case)
    _write_xlsx(rows, corpus["xlsx_sheet"], target)
    return (
        f"worksheet of {corpus['raw']['xlsx'].log.name} -> {target}; ops: {'; '.join(ops)}"
    )


def _tdms_mutant(corpus, case: str, target: Path) -> str:
    from nptdms import ChannelObject, TdmsWriter

    rng = rng_for(case + ":tdms")
    k = rng.randrange(len(corpus["tdms_channels"]))
    source = (CAMPAIGN / CAMPAIGN_TESTS[2][0], corpus["raw"]["tdms"].log)[k]
    if rng.random() < 0.3:
        return _binary_mutant(source, case, target)
    channels, ops = mutate_channels(corpus["tdms_channels"][k], case)
    with TdmsWriter(target) as writer:
        writer.write_segment(
            [
                ChannelObject(c["group"], c["name"], c["data"], properties=c["properties"])
                for c in channels
            ]
        )
    if rng.random() < 0.2:  # and then damaged on disk
        damaged = mutate_binary(target.read_bytes(), case + ":bytes")
        target.write_bytes(damaged.data)
        ops += damaged.ops
    return f"channels of {_rel(source)} -> {target}; ops: {'; '.join(ops)}"


def _pick(case: str, items, what: str = "input"):
    return rng_for(f"{case}:{what}").choice(items)


def _poison_option(case: str, value, unit: str):
    """Mostly the option as given; now and then a poisoned number with its unit."""
    rng = rng_for(case + ":option")
    if rng.random() < 0.85:
        return value, ""
    new = f"{poison_number(rng)} {rng.choice((unit, unit, 'furlong', ''))}".strip()
    return new, f"; option {value!r} -> {new!r}"


# ----------------------------------------------------------------- the targets


def _record(case, corpus, tmp):
    source = _pick(case, RECORDS)
    path = tmp / source.name
    details = _text_mutant(source, case, path)
    return (lambda: ps.read_record(path)), check_record, details


def _matrix(case, corpus, tmp):
    source = _pick(case, MATRICES)
    path = tmp / source.name
    details = _text_mutant(source, case, path)
    return (lambda: ps.read_matrix(path)), check_matrix, details


def _dataset(case, corpus, tmp):
    folder = tmp / "ds"
    folder.mkdir()
    for source in DATASET:
        shutil.copy(source, folder / source.name)
    source = _pick(case, DATASET)
    details = _text_mutant(source, case, folder / source.name)
    skip_bad = rng_for(case + ":skip").random() < 0.3
    details += f"; skip_bad={skip_bad}"
    return (lambda: ps.read_dataset(folder, skip_bad=skip_bad)), check_dataset, details


def _dataset_h5(case, corpus, tmp):
    path = tmp / "dataset.h5"
    if rng_for(case + ":h5").random() < 0.3:
        details = _binary_mutant(corpus["h5"], case, path)
    else:
        shutil.copy(corpus["h5"], path)
        details = f"HDF5 dataset {path}; ops: {'; '.join(mutate_h5(path, case))}"
    return (lambda: ps.read_dataset(path)), check_dataset, details


DESIGNS = [
    dict(nominal_diameter=8.5344, suspended_mass=199.13, snatch_velocity=68.58),
    dict(nominal_diameter=0.9144, suspended_mass=0.907, snatch_velocity=36.58),
    dict(nominal_diameter=30.48, suspended_mass=2478.0, snatch_velocity=51.82),
]


def _functions(case, corpus, tmp):
    from parashock.conditions import Conditions
    from parashock.intervals import Calibration
    from parashock.options import ModelOptions

    source = _pick(case, [*FUNCTION_TABLES, corpus["plain_functions"]])
    path = tmp / source.name
    details = _text_mutant(source, case, path)
    designs = [Conditions(air_density=1.0216, **d) for d in DESIGNS]
    long_run = int(case.rsplit("-", 1)[1]) >= LONG_FIRST_SEED

    def call():
        functions = ps.read_functions(path)
        calibration = Calibration.from_table(functions, source=str(path))
        bounds = None
        # the continuity mode's 30 folds take 1.5 s: in the long campaign only
        if calibration is not None and (calibration.mode != "continuity" or long_run):
            options = ModelOptions(mode=calibration.mode)
            bounds = calibration.intervals(designs[:1], 0.9, options)
        batch = ps.solve_batch(functions, designs, errors="report", histories=False)
        return functions, bounds, batch

    def check(result):
        functions, bounds, batch = result
        found = check_functions(functions) + check_batch(batch, "solve_batch")
        return found + (check_intervals(bounds) if bounds is not None else [])

    return call, check, details


def _log_text(case, corpus, tmp):
    raw = corpus["raw"]
    sources = [CAMPAIGN / CAMPAIGN_TESTS[0][0], CAMPAIGN / CAMPAIGN_TESTS[1][0]]
    sources += [RAW / name for name, _ in FIXTURE_LOGS[:8]]
    sources += [raw["semicolon"].log, raw["accel"].log]
    source = _pick(case, sources)
    path = tmp / source.name
    details = _text_mutant(source, case, path)
    return (lambda: read_log(path)), check_raw_table, details


def _log_xlsx(case, corpus, tmp):
    path = tmp / "log.xlsx"
    details = _xlsx_mutant(corpus, case, path)
    sheet = corpus["xlsx_sheet"] if rng_for(case + ":sheet").random() < 0.5 else None
    return (lambda: read_log(path, sheet=sheet)), check_raw_table, details


def _log_tdms(case, corpus, tmp):
    path = tmp / "log.tdms"
    details = _tdms_mutant(corpus, case, path)
    return (lambda: read_log(path)), check_raw_table, details


def _film(case, corpus, tmp):
    raw = corpus["raw"]
    films = [(CAMPAIGN / f, o["frame_rate"]) for _, f, _, o in CAMPAIGN_TESTS]
    films += [(raw["xlsx"].film, raw["xlsx"].options["frame_rate"])]
    source, rate = _pick(case, films)
    path = tmp / source.name
    details = _text_mutant(source, case, path)
    rate, changed = _poison_option(case, rate, "fps")
    zero = 1000.0
    if changed and rng_for(case + ":zero").random() < 0.5:
        zero = float(rng_for(case + ":zero").choice((np.nan, np.inf, -1e308, 1e308, -1.0)))
        changed += f"; frame_zero {zero!r}"
    return (
        (lambda: ps.read_film(path, frame_rate=rate, frame_zero=zero)),
        check_film,
        details + changed,
    )


def _sheet(case, corpus, tmp):
    from parashock.io.fields import conditions_from_fields

    sheets = [CAMPAIGN / s for _, _, s, _ in CAMPAIGN_TESTS]
    sheets += [RAW / "fixture.toml", FLIGHT / "drop.toml"]
    source = _pick(case, sheets)
    path = tmp / source.name
    details = _text_mutant(source, case, path)

    def call():
        fields, lines = read_test_sheet(path)
        if not all(isinstance(v, str) for v in fields.values()):
            raise AssertionError(f"read_test_sheet gave values that are not text: {fields}")
        return conditions_from_fields(fields, source=str(path), lines=lines)

    return call, lambda c: check_conditions(c, "sheet"), details


def _campaign_copy(tmp: Path) -> Path:
    folder = tmp / "campaign"
    shutil.copytree(CAMPAIGN, folder)
    return folder


def _manifest(case, corpus, tmp):
    folder = _campaign_copy(tmp)
    path = folder / "tests.csv"
    details = _text_mutant(CAMPAIGN / "tests.csv", case, path)
    skip_bad = rng_for(case + ":skip").random() < 0.5

    def call():
        rows = read_manifest(path)
        records, failures = ps.import_campaign(path, skip_bad=skip_bad)
        return rows, records

    def check(result):
        rows, records = result
        found = check_manifest(rows)
        for record in records:
            found += check_record(record, f"record '{record.test_id}'")
        return found

    return call, check, details + f"; skip_bad={skip_bad}"


def _import(case, corpus, tmp):
    rng = rng_for(case + ":import")
    raw = corpus["raw"]
    tests = [(CAMPAIGN / a, CAMPAIGN / b, CAMPAIGN / c, o) for a, b, c, o in CAMPAIGN_TESTS]
    tests += [(RAW / name, None, RAW / "fixture.toml", o) for name, o in FIXTURE_LOGS]
    tests += [(r.log, r.film, r.sheet, r.options) for r in raw.values()]
    log, film, sheet, options = tests[rng.randrange(len(tests))]
    options = dict(options)
    if log.suffix == ".tdms":
        options.setdefault("force_column", "Loads/Riser")
    which = rng.choice(["log", "log", "film", "sheet"] if film else ["log", "log", "sheet"])
    files = {"log": log, "film": film, "sheet": sheet}
    source = files[which]
    target = tmp / source.name
    if which == "log" and source.suffix == ".xlsx":
        details = _xlsx_mutant(corpus, case, target)
    elif which == "log" and source.suffix == ".tdms":
        details = (
            _tdms_mutant(corpus, case, target)
            if log.parent != CAMPAIGN
            else (_binary_mutant(source, case, target))
        )
    else:
        details = _text_mutant(source, case, target)
    files[which] = target
    if "frame_rate" in options:
        options["frame_rate"], changed = _poison_option(case, options["frame_rate"], "fps")
        details += changed
    options = {k: v for k, v in options.items() if v is not None}

    def call():
        return import_test(
            files["log"], files["film"], files["sheet"], details=True, **options
        )

    return call, check_import, details + f"; options {options}"


def _scan(case, corpus, tmp):
    rng = rng_for(case + ":scan")
    name, options = FLIGHTS[rng.randrange(len(FLIGHTS))]
    log, sheet = FLIGHT / name, FLIGHT / "drop.toml"
    if rng.random() < 0.2:
        sheet = tmp / "drop.toml"
        details = _text_mutant(FLIGHT / "drop.toml", case, sheet)
    else:
        target = tmp / name
        details = _text_mutant(log, case, target)
        log = target

    def call():
        return scan_log(log, sheet, **options)

    return call, check_flight_log, details + f"; options {options}"


def _spec(case, corpus, tmp):
    from parashock.sweeps import sample

    source = tmp / "spec-original.toml"
    source.write_text(SPEC)
    path = tmp / "spec.toml"
    details = _text_mutant(source, case, path)

    def call():
        spec = ps.read_spec(path)
        drawn = sample(spec) if spec.cases <= 1000 else None
        return spec, drawn

    def check(result):
        spec, drawn = result
        found = check_spec(spec)
        if drawn is not None:
            for column in drawn.columns:
                values = drawn[column].to_numpy(dtype=float)
                if not np.all(np.isfinite(values)):
                    found.append(f"spec sample: {column} has values that are not finite")
        return found

    # the input is the module's SPEC text: write it to spec.toml to reproduce
    return call, check, details.replace(_rel(source), "spec.toml")


def _extract(case, corpus, tmp):
    source = _pick(case, RECORDS[:6])
    path = tmp / source.name
    details = _text_mutant(source, case, path)
    method = "joint" if int(case.rsplit("-", 1)[1]) % 7 == 0 else "paper"

    def call():
        record = ps.read_record(path)
        c = record.conditions
        if not (record.has_force and record.has_area and c.filling_time):
            return record, None
        return record, ps.extract(record, method=method)

    def check(result):
        record, extraction = result
        found = check_record(record)
        return found + (check_extraction(extraction) if extraction is not None else [])

    return call, check, details + f"; extract(method={method!r})"


BUILDERS = {
    "record": _record,
    "matrix": _matrix,
    "dataset": _dataset,
    "dataset-h5": _dataset_h5,
    "functions": _functions,
    "log-text": _log_text,
    "log-xlsx": _log_xlsx,
    "log-tdms": _log_tdms,
    "film": _film,
    "sheet": _sheet,
    "manifest": _manifest,
    "import": _import,
    "scan": _scan,
    "spec": _spec,
    "extract": _extract,
}
assert set(BUILDERS) == set(FAST)


def _run(case: str, corpus, tmp_path: Path, capfd) -> None:
    target = case.rsplit("-", 1)[0]
    call, check, details = BUILDERS[target](case, corpus, tmp_path)
    outcome = run_case(call, check, what=case)
    found = problems(outcome)
    out, err = capfd.readouterr()
    if err.strip():
        found.append(f"printed to stderr: {err.strip()[:300]!r}")
    if found:
        pytest.fail(report(case, details, found), pytrace=False)


@pytest.mark.parametrize("case", _cases(FAST))
def test_reader_holds(case, corpus, tmp_path, capfd):
    _run(case, corpus, tmp_path, capfd)


@pytest.mark.slow
@pytest.mark.parametrize("case", _cases(_long_counts(), LONG_FIRST_SEED, groups=8))
def test_reader_holds_long(case, corpus, tmp_path, capfd):
    _run(case, corpus, tmp_path, capfd)


def test_mutants_are_reproducible_and_varied():
    data = RECORDS[0].read_bytes()
    assert mutate(data, "record-1").data == mutate(data, "record-1").data
    mutants = {mutate(data, f"record-{k}").data for k in range(40)}
    assert len(mutants - {data}) >= 35
