"""The command line on mutated inputs and option values: exit codes, one line, no
partial output, inputs untouched.

Each case (``predict-3``) runs one command through ``main([...])`` in process, with a
fresh output folder and its inputs copied into an input folder, one of them mutated
(or an option value poisoned). The promise of README.md: exit 0, 1 or 2; on 1 or 2
exactly one stderr line that is not a ``parashock <cmd>: warning:`` line, no
traceback; on failure nothing written in the output folder (no output, no
temporary file); the inputs byte-identical; on success the outputs read back, with
finite values. A few cases run as ``python -m parashock`` for the real exit status.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import parashock as ps
from parashock.cli import main
from parashock.exceptions import ParashockError

from .harness import (
    CAMPAIGN,
    CASE_LIMIT,
    CLI_LIMIT,
    DATA,
    FLIGHT,
    RAW,
    SYNTH,
    TABLES,
    check_dataset,
    check_functions,
    check_record,
    describe_error,
    problems,
    report,
    run_case,
)
from .mutate import (
    UNIT_SWAPS,
    mutate,
    mutate_binary,
    poison_number,
    rng_for,
)

pytestmark = pytest.mark.xdist_group("fuzz-cli")


DATASET = [
    SYNTH / "003ft-2lb-120fps-A.csv",
    SYNTH / "005ft-300lb-200fps-A.csv",
    DATA / "matrix_valid.csv",
]
DESIGN = (
    (
        "test_id,nominal_diameter [ft],suspended_weight [lbf],snatch_velocity [ft/s],"
        "altitude [ft]\n"
    )
    + """D-1,28,200,225,5000
D-2,28,439,250,6075
D-3,64,2200,205,1000
D-4,3,1,70,0
D-5,100,5000,170,2000
"""
)
PREDICT = {
    "--nominal-diameter": "28 ft",
    "--suspended-weight": "439 lbf",
    "--snatch-velocity": "225 ft/s",
    "--altitude": "6075 ft",
}
# options predict takes, with the unit of their usual values ("" for numbers)
PREDICT_OPTIONS = {
    "--nominal-diameter": "ft",
    "--suspended-weight": "lbf",
    "--snatch-velocity": "ft/s",
    "--altitude": "ft",
    "--air-density": "slug/ft^3",
    "--suspended-mass": "kg",
    "--filling-time": "s",
    "--suspension-line-length": "ft",
    "--parachute-weight": "lbf",
    "--trajectory-angle": "deg",
    "--load-drag-area": "ft^2",
    "--drag-coefficient": "",
    "--full-open-area": "",
    "--level": None,
    "--end-time": None,
    "--initial-phase-end": None,
    "--pflanz-exponent": None,
    "--opening-force-coefficient": None,
    "--filling-distance": None,
}
DESIGN_RANGE = {
    "--nominal-diameter": (0.8, 150, "ft"),
    "--suspended-weight": (4, 25_000, "lbf"),
    "--snatch-velocity": (15, 700, "ft/s"),
    "--altitude": (1, 65_000, "ft"),
}
OPTION_VALUES = ("0", "-1", "1e308", "1e-320", "nan", "inf", "abc", "28 furlong", "")

FAST = {
    "import": 10,
    "import-manifest": 5,
    "extract": 6,
    "derive": 5,
    "validate": 5,
    "predict": 10,
    "sweep": 6,
    "convert": 6,
}
SUBPROCESS = ["import-0", "predict-2", "sweep-3", "validate-5"]
LONG_CASES = max(1, int(os.environ.get("PARASHOCK_FUZZ_CASES", "3000")) // 10)
LONG_FIRST_SEED = 100_000


def _cases(counts, first=0, groups=1):
    names = [f"{cmd}-{first + k}" for cmd, n in counts.items() for k in range(n)]
    return [
        pytest.param(name, marks=pytest.mark.xdist_group(f"fuzz-cli-{i % groups}"))
        for i, name in enumerate(names)
    ]


def _long_counts():
    total = sum(FAST.values())
    return {c: max(1, round(LONG_CASES * n / total)) for c, n in FAST.items()}


# ----------------------------------------------------------------------- helpers


def _tree_hashes(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _mutate_file(path: Path, case: str) -> str:
    """Mutate ``path`` in place (text, or bytes for TDMS/xlsx/HDF5); the operators."""
    data = path.read_bytes()
    binary = path.suffix.lower() in (".tdms", ".xlsx", ".h5")
    mutant = (mutate_binary if binary else mutate)(data, case)
    path.write_bytes(mutant.data)
    return f"{path.name}: {mutant.describe()}"


def _poisoned(rng, unit) -> str:
    value = rng.choice((*OPTION_VALUES, poison_number(rng)))
    if unit and value and rng.random() < 0.6 and not value.endswith("furlong"):
        value = f"{value} {rng.choice((unit, unit, unit, *UNIT_SWAPS[:12]))}"
    return value


class Case:
    """One command: its arguments, its input and output folders, what was mutated."""

    def __init__(self, case: str, tmp: Path):
        self.case = case
        self.command = case.rsplit("-", 1)[0]
        self.rng = rng_for(case + ":cli")
        self.inputs = tmp / "in"
        self.out = tmp / "out"
        self.inputs.mkdir()
        self.out.mkdir()
        self.notes: list[str] = []
        self.readback = None  # function of stdout: problems of the outputs
        self.argv = getattr(self, "_" + self.command.replace("-", "_"))()

    def copy(self, source: Path, name: str | None = None) -> Path:
        target = self.inputs / (name or source.name)
        if source.is_dir():
            shutil.copytree(source, target)
        else:
            shutil.copy(source, target)
        return target

    def dataset(self) -> Path:
        folder = self.inputs / "ds"
        folder.mkdir()
        for source in DATASET:
            shutil.copy(source, folder / source.name)
        victim = folder / self.rng.choice(DATASET).name
        self.notes.append(_mutate_file(victim, self.case))
        return folder

    # ------------------------------------------------------------ the commands

    def _import(self):
        rng = self.rng
        kind = rng.choice(("campaign", "campaign", "fixture", "fixture", "flight"))
        out = self.out / "record.csv"
        if kind == "flight":
            log = self.copy(FLIGHT / "serial-imu.txt")
            sheet = self.copy(FLIGHT / "drop.toml")
            self.notes.append(_mutate_file(rng.choice((log, sheet)), self.case))
            argv = ["import", "--force", str(log), "--conditions", str(sheet)]
            argv += ["--acceleration-column", "ax,ay,az"]
            argv += ["--list-events"] if rng.random() < 0.5 else ["--event", "1"]
        elif kind == "fixture":
            name, options = rng.choice(
                (
                    ("clock.csv", []),
                    ("preamble.txt", []),
                    ("decimal_comma.csv", []),
                    ("seconds_index.csv", []),
                    ("three_axis.csv", ["--acceleration-column", "ax,ay,az"]),
                    ("units_row.csv", ["--tare"]),
                )
            )
            log = self.copy(RAW / name)
            sheet = self.copy(RAW / "fixture.toml")
            self.notes.append(_mutate_file(rng.choice((log, log, sheet)), self.case))
            argv = ["import", "--force", str(log), "--conditions", str(sheet), *options]
        else:
            k = rng.randrange(3)
            row = CAMPAIGN.joinpath("tests.csv").read_text().splitlines()[1 + k].split(",")
            log, film, sheet = (self.copy(CAMPAIGN / n) for n in row[:3])
            self.notes.append(_mutate_file(rng.choice((log, log, film, sheet)), self.case))
            argv = ["import", "--force", str(log), "--film", str(film)]
            argv += ["--conditions", str(sheet), "--frame-rate", row[4]]
            argv += ["--frame-zero", row[5], "--tare"]
            for flag, value in zip(
                ("--force-column", "--force-scale", "--time-column"), row[6:9], strict=True
            ):
                if value:
                    argv += [flag, value]
            if rng.random() < 0.2:
                flag = rng.choice(("--frame-rate", "--frame-zero", "--force-scale"))
                value = _poisoned(rng, "fps" if flag == "--frame-rate" else "")
                argv += [flag, value]
                self.notes.append(f"{flag} {value!r}")
        if "--list-events" not in argv:
            argv += ["--out", str(out)]
            self.readback = lambda stdout: check_record(ps.read_record(out))
        return argv

    def _import_manifest(self):
        folder = self.copy(CAMPAIGN, "campaign")
        files = sorted(p for p in folder.iterdir() if p.suffix != ".md")
        victim = folder / "tests.csv" if self.rng.random() < 0.6 else self.rng.choice(files)
        self.notes.append(_mutate_file(victim, self.case))
        out = self.out / ("campaign.h5" if self.rng.random() < 0.4 else "campaign")
        argv = ["import", "--manifest", str(folder / "tests.csv"), "--out", str(out)]
        if self.rng.random() < 0.3:
            argv.append("--skip-bad")
        self.readback = lambda stdout: check_dataset(ps.read_dataset(out))
        return argv

    def _extract(self):
        folder = self.dataset()
        out = self.out / "extracted"
        argv = ["extract", str(folder), "--out", str(out), "--no-bands"]
        joint = self.rng.random() < 0.15
        argv += [] if joint else ["--extraction", "paper"]
        argv += ["--no-plots"] if self.rng.random() < 0.8 else []
        if self.rng.random() < 0.3:
            argv.append("--skip-bad")

        def readback(stdout):
            found = []
            tables = sorted(out.glob("*.csv"))
            if not tables:
                found.append(f"extract: exit 0 with no table in {out}")
            for table in tables:
                frame = pd.read_csv(table, comment="#")
                found += _numeric_problems(frame, f"extract table {table.name}")
            return found

        self.readback = readback
        return argv

    def _derive(self):
        folder = self.dataset()
        out = self.out / "functions.csv"
        self.readback = lambda stdout: check_functions(ps.read_functions(out))
        return ["derive", str(folder), "--method", "mean", "--extraction", "paper"] + [
            "--out",
            str(out),
        ]

    def _validate(self):
        out = self.out / "report.csv"
        if self.rng.random() < 0.4:  # a mutated function table, valid records
            folder = self.inputs / "ds"
            folder.mkdir()
            for source in DATASET:
                shutil.copy(source, folder / source.name)
            table = self.copy(TABLES / "unique_functions.csv", "functions.csv")
            self.notes.append(_mutate_file(table, self.case))
            extra = ["--functions", str(table)]
        else:
            folder, extra = self.dataset(), []
        if self.rng.random() < 0.3:
            extra += ["--baselines"]

        def readback(stdout):
            return _numeric_problems(pd.read_csv(out), "validate report", inf_only=True)

        self.readback = readback
        return ["validate", str(folder), "--out", str(out), *extra]

    def _predict(self):
        rng = self.rng
        options = dict(PREDICT)
        if rng.random() < 0.15:  # a design over and a little beyond the paper's range
            for flag, (low, high, unit) in DESIGN_RANGE.items():
                value = float(np.exp(rng.uniform(np.log(low), np.log(high))))
                options[flag] = f"{value:.4g} {unit}"
            self.notes.append("a random design: " + str(options))
        else:
            for _ in range(rng.choice((1, 1, 2))):
                core = rng.random() < 0.6
                flag = rng.choice(tuple(PREDICT) if core else tuple(PREDICT_OPTIONS))
                options[flag] = _poisoned(rng, PREDICT_OPTIONS[flag])
                self.notes.append(f"{flag} {options[flag]!r}")
        if rng.random() < 0.1:
            del options[rng.choice(tuple(PREDICT))]
            self.notes.append("a required option left out")
        argv = ["predict"] + [x for kv in options.items() for x in kv]
        table = self.copy(TABLES / "unique_functions.csv", "functions.csv")
        argv += ["--functions", str(table)]
        if rng.random() < 0.2:
            argv += ["--mode", "continuity"]
        json_out = rng.random() < 0.5
        argv += ["--json"] if json_out else []
        history = self.out / "history.csv"
        if rng.random() < 0.4:
            argv += ["--out", str(history)]

        def readback(stdout):
            found = []
            if json_out:
                summary = json.loads(stdout)
                for key in ("max_force", "peak_time", "filling_time"):
                    value = summary[key]["value"]
                    if (
                        not np.isfinite(value)
                        or value < 0
                        or (key != "peak_time" and not value)
                    ):
                        found.append(f"predict --json {key} = {value!r}")
            else:
                match = re.search(r"^max_force\s+(\S+)", stdout, flags=re.M)
                if not match or not np.isfinite(float(match.group(1))):
                    found.append(f"predict printed max_force {match and match.group(1)!r}")
            if "--out" in argv:
                frame = pd.read_csv(history, comment="#")
                found += _numeric_problems(frame, "predict history", nan_ok=False)
            return found

        self.readback = readback
        return argv

    def _sweep(self):
        design = self.inputs / "design.csv"
        design.write_text(DESIGN)
        self.notes.append(_mutate_file(design, self.case))
        suffix = self.rng.choice((".csv", ".csv", ".h5", ".parquet"))
        out = self.out / f"results{suffix}"

        def readback(stdout):
            if suffix == ".csv":
                rows = pd.read_csv(out)
            elif suffix == ".parquet":
                rows = pd.read_parquet(out)
            else:
                import h5py

                with h5py.File(out, "r") as h5:
                    rows = pd.DataFrame({k: h5["sweep"][k][()] for k in h5["sweep"]})
                rows["status"] = rows["status"].map(
                    lambda s: s.decode() if isinstance(s, bytes) else str(s)
                )
            found = []
            ok = ~rows["status"].astype(str).str.startswith("failed")
            for key in ("max_force", "filling_time"):
                values = rows.loc[ok, key].to_numpy(dtype=float)
                if not np.all(np.isfinite(values) & (values > 0)):
                    found.append(f"sweep: {key} not finite and positive in a success row")
            return found

        self.readback = readback
        return ["sweep", str(design), "--out", str(out)]

    def _convert(self):
        if self.rng.random() < 0.4:
            source = self.inputs / "dataset.h5"
            ps.write_dataset(ps.read_dataset(DATASET), source)
            self.notes.append(_mutate_file(source, self.case))
            out = self.out / "folder"
        else:
            source = self.dataset()
            out = self.out / "dataset.h5"
        self.readback = lambda stdout: check_dataset(ps.read_dataset(out))
        return ["convert", str(source), "--out", str(out)]


def _numeric_problems(frame, where, nan_ok=True, inf_only=False) -> list[str]:
    found = []
    for name in frame.columns:
        if pd.api.types.is_numeric_dtype(frame[name]) and not pd.api.types.is_bool_dtype(
            frame[name]
        ):
            values = frame[name].to_numpy(dtype=float)
            bad = np.isinf(values) if inf_only or nan_ok else ~np.isfinite(values)
            if bad.any():
                found.append(f"{where}: column '{name}' holds {values[bad][0]!r}")
    return found


def _leftovers(folder: Path) -> list[str]:
    return [
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.name.startswith(".") or ".part" in p.name or p.name.endswith(".tmp")
    ]


def _stderr_problems(err: str, command: str, code: int) -> tuple[list[str], list[str]]:
    """(problems, the lines that are not warnings)."""
    word = command.split("-")[0]
    lines = [line for line in err.splitlines() if line.strip()]
    warning = f"parashock {word}: warning:"
    # a file written is reported on stderr when stdout is JSON (predict --json)
    others = [
        line
        for line in lines
        if not line.startswith(warning) and not (code == 0 and line.startswith("wrote "))
    ]
    found = []
    if "Traceback" in err:
        found.append("a traceback on stderr: " + err[err.index("Traceback") :][-600:])
    if code in (1, 2) and len(others) != 1:
        found.append(
            f"exit {code} with {len(others)} non-warning stderr lines: {others[:4]}"
        )
    if code == 0 and others:
        found.append(f"exit 0 with non-warning stderr lines: {others[:4]}")
    for line in others if code in (1, 2) else []:
        if not line.startswith(f"parashock {word}: "):
            found.append(f"stderr line not prefixed 'parashock {word}: ': {line[:200]!r}")
    return found, others


def _names_a_place(line: str, inputs: Path, argv) -> bool:
    """Whether an error line names an input file, an option or a field."""
    names = {p.name for p in inputs.rglob("*")} | {"command line"}
    flags = [str(a)[2:] for a in argv if str(a).startswith("--")]
    names |= {f.replace("-", "_") for f in flags}
    return (
        any(n in line for n in names)
        or re.search(r"--[a-z]", line) is not None
        or "field '" in line
        or "option" in line
    )


def _in_process(case: str, tmp_path: Path, capfd) -> None:
    c = Case(case, tmp_path)
    before = _tree_hashes(c.inputs)
    details = f"argv {c.argv}; mutated {'; '.join(c.notes) or 'nothing'}"

    def call():
        try:
            return main(c.argv)
        except SystemExit as exc:  # argparse's own exit
            return exc.code if isinstance(exc.code, int) else 2

    outcome = run_case(call, limit=CLI_LIMIT, what=case)
    out, err = capfd.readouterr()
    found = problems(outcome)
    code = outcome.value
    if outcome.error is not None:  # any other than a ParashockError is in problems()
        if isinstance(outcome.error, ParashockError):
            found.append(
                f"main() raised instead of returning: {describe_error(outcome.error)}"
            )
    elif code not in (0, 1, 2):
        found.append(f"exit status {code!r}, not 0, 1 or 2")
    else:
        more, others = _stderr_problems(err, c.command, code)
        found += more
        if (
            code == 2
            and len(others) == 1
            and not _names_a_place(others[0], c.inputs, c.argv)
        ):
            found.append(f"exit 2 message names no file or field: {others[0][:200]!r}")
    leftovers = _leftovers(c.out)
    if leftovers:
        found.append(f"temporary files left in the output folder: {leftovers}")
    if code != 0 and any(c.out.iterdir()):
        found.append(f"exit {code} but the output folder holds {sorted(os.listdir(c.out))}")
    if _tree_hashes(c.inputs) != before:
        found.append("an input file changed")
    if code == 0 and not found and c.readback is not None:
        back = run_case(lambda: c.readback(out), what=case + " read-back")
        if isinstance(back.error, ParashockError):
            found.append("read-back of the output failed: " + describe_error(back.error))
        found += [f"read-back: {p}" for p in problems(back)]
        found += [f"read-back: {p}" for p in (back.value or [])]
    if found:
        tail = f"; stderr {err[-400:]!r}" if err else ""
        pytest.fail(report(case, details + tail, found), pytrace=False)


@pytest.mark.parametrize("case", _cases(FAST))
def test_command_holds(case, tmp_path, capfd):
    _in_process(case, tmp_path, capfd)


@pytest.mark.slow
@pytest.mark.parametrize("case", _cases(_long_counts(), LONG_FIRST_SEED, groups=4))
def test_command_holds_long(case, tmp_path, capfd):
    _in_process(case, tmp_path, capfd)


@pytest.mark.parametrize("case", SUBPROCESS)
def test_command_exit_status_in_a_process(case, tmp_path):
    c = Case(case, tmp_path)
    before = _tree_hashes(c.inputs)
    try:
        run = subprocess.run(
            [sys.executable, "-m", "parashock", *c.argv],
            capture_output=True,
            text=True,
            timeout=6 * CASE_LIMIT,
            cwd=tmp_path,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case}: python -m parashock {c.argv} hung", pytrace=False)
    found = []
    if run.returncode not in (0, 1, 2):
        found.append(f"exit status {run.returncode}, not 0, 1 or 2")
    more, _ = _stderr_problems(run.stderr, c.command, run.returncode)
    found += more
    if run.returncode != 0 and any(c.out.iterdir()):
        found.append(f"exit {run.returncode} but the output folder holds files")
    if _leftovers(c.out):
        found.append(f"temporary files left: {_leftovers(c.out)}")
    if _tree_hashes(c.inputs) != before:
        found.append("an input file changed")
    if found:
        details = (
            f"argv {c.argv}; mutated {'; '.join(c.notes)}; stderr {run.stderr[-600:]!r}"
        )
        pytest.fail(report(case, details, found), pytrace=False)
