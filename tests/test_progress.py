"""Progress bars: when they show, and that the long calls move them.

The bars only show progress: every test here checks what a bar is told (through a
recording stand-in for :func:`parashock.progress.progress_bar`) or what a terminal
would see, never how long anything takes.
"""

import io
import sys
import types

import numpy as np
import pytest

import parashock as ps
from parashock.cli import main
from parashock.data import find_dataset, shipped_functions_path
from parashock.exceptions import OptionsError
from parashock.options import MODES
from parashock.progress import progress_bar, show_progress

DATASET = find_dataset("usaf-synthetic")
TWO = ["003ft-0.5lb-070fps-A", "028ft-439lb-225fps-A"]


class Terminal(io.StringIO):
    """A stderr that says it is a terminal, and keeps what is written to it."""

    def isatty(self):
        return True


class Pipe(io.StringIO):
    def isatty(self):
        return False


# --------------------------------------------------------------- the decision


def test_explicit_true_and_false_are_kept_whatever_stderr_is(monkeypatch):
    for stream in (Terminal(), Pipe()):
        monkeypatch.setattr(sys, "stderr", stream)
        assert show_progress(True) is True
        assert show_progress(False) is False


def test_auto_shows_on_a_terminal_and_not_on_a_pipe(monkeypatch):
    monkeypatch.setattr(sys, "stderr", Terminal())
    assert show_progress("auto") is True
    assert show_progress() is True  # "auto" is the default
    monkeypatch.setattr(sys, "stderr", Pipe())
    assert show_progress("auto") is False
    monkeypatch.setattr(sys, "stderr", None)  # pythonw, a closed console
    assert show_progress("auto") is False


def test_auto_shows_in_a_jupyter_kernel(monkeypatch):
    # a kernel's stderr is no terminal; its IPython shell is ipykernel's
    monkeypatch.setattr(sys, "stderr", Pipe())
    shell = types.SimpleNamespace(config={"IPKernelApp": {}})
    fake = types.SimpleNamespace(get_ipython=lambda: shell)
    monkeypatch.setitem(sys.modules, "IPython", fake)
    monkeypatch.setitem(sys.modules, "ipykernel", types.ModuleType("ipykernel"))
    assert show_progress("auto") is True
    # plain IPython in a terminal-less console is no kernel
    plain = types.SimpleNamespace(get_ipython=lambda: types.SimpleNamespace(config={}))
    monkeypatch.setitem(sys.modules, "IPython", plain)
    assert show_progress("auto") is False
    # IPython imported but not running (get_ipython() is None)
    monkeypatch.setitem(
        sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: None)
    )
    assert show_progress("auto") is False


@pytest.mark.parametrize("value", ["yes", 1, None, "Auto"])
def test_other_values_are_refused(value):
    with pytest.raises(OptionsError, match="progress: expected True, False or 'auto'"):
        show_progress(value)


def test_a_bar_not_shown_writes_nothing(monkeypatch):
    pipe = Pipe()
    monkeypatch.setattr(sys, "stderr", pipe)
    bar = progress_bar("auto", total=3, desc="x")
    bar.update(3)
    bar.close()
    assert bar.disable and pipe.getvalue() == ""
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    bar = progress_bar("auto", total=3, desc="shown")
    bar.update(3)
    bar.close()
    assert "shown" in terminal.getvalue() and "3/3" in terminal.getvalue()


# ------------------------------------------------------- a recording stand-in


class Bar:
    """What a long call tells its bar: updates, each with the postfix then shown."""

    def __init__(self, progress="auto", **options):
        self.progress = progress
        self.options = options
        self.total = options.get("total")
        self.n = 0
        self.postfix = {}
        self.updates = []
        self.descriptions = [options.get("desc")]
        self.closed = False
        self.disable = not show_progress(progress)

    def update(self, k=1):
        self.n += k
        self.updates.append((k, dict(self.postfix)))

    def set_postfix(self, ordered_dict=None, refresh=True, **values):
        self.postfix = {**(ordered_dict or {}), **values}

    def set_postfix_str(self, s="", refresh=True):
        self.postfix = {"text": s}

    def set_description(self, desc=None, refresh=True):
        self.descriptions.append(desc)

    def refresh(self):
        pass

    def close(self):
        self.closed = True


@pytest.fixture
def bars(monkeypatch):
    """Replace ``progress_bar`` in the named modules; the bars made are listed."""
    made = []

    def factory(progress="auto", **options):
        bar = Bar(progress, **options)
        made.append(bar)
        return bar

    def install(*modules):
        for module in modules:
            monkeypatch.setattr(module, "progress_bar", factory)
        return made

    return install


@pytest.fixture(scope="module")
def two_records():
    dataset = ps.read_dataset(DATASET)
    return [dataset.by_id(k) for k in TWO]


# ------------------------------------------------------------- extract_many


def test_extract_many_moves_a_bar_record_by_record(bars, two_records):
    from parashock.extraction import pipeline

    made = bars(pipeline)
    results = ps.extract_many(two_records, method="paper", progress=True)
    (bar,) = made
    assert bar.total == 2 and bar.n == 2 and [k for k, _ in bar.updates] == [1, 1]
    assert bar.options["unit"] == "record" and bar.closed and not bar.disable
    # and the results are those of the silent call
    quiet = ps.extract_many(two_records, method="paper", progress=False)
    assert made[1].disable
    for a, b in zip(results, quiet, strict=True):
        assert a.table.equals(b.table)


def test_extract_many_names_the_joint_fits_on_its_bar(bars, two_records):
    from parashock.extraction import pipeline

    made = bars(pipeline)
    ps.extract_many(two_records, progress=True)
    steps, joint = made  # the paper steps record by record, then the joint fits
    assert steps.n == 2 and steps.closed and "joint" not in steps.options["desc"]
    assert "joint" in joint.options["desc"] and joint.total == joint.n == 2
    assert joint.closed


def test_the_extract_command_shows_a_record_bar_on_a_terminal_only(
    two_records, tmp_path, monkeypatch, capsys
):
    folder = tmp_path / "set"
    folder.mkdir()
    for record in two_records:
        ps.write_record(record, folder / f"{record.test_id}.csv")
    argv = ["extract", str(folder), "--no-plots", "--extraction", "paper", "--no-bands"]
    # captured (CI, a pipe): no bar at all
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "record" not in err and "%|" not in err
    # a terminal: the bar counts the records
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    text = terminal.getvalue()
    assert "extract" in text and "/2 [" in text and "record" in text
    assert "write" in text and "file/s]" in text  # the tables (and figures) as written
    assert "extracted 2 records" in capsys.readouterr().out


# ------------------------------------------------------------- derive: fit


@pytest.fixture(scope="module")
def clean_three():
    from parashock.synth.generator import PLANS, generate_record

    plans = {p.test_id: (i, p) for i, p in enumerate(PLANS)}
    ids = ["003ft-1lb-100fps-A", "028ft-439lb-225fps-A", "064ft-2200lb-205fps-A"]
    records = [generate_record(plans[k][1], plans[k][0], clean=True)[0] for k in ids]
    return ps.extract_many(records, method="paper", progress=False)


def test_the_fit_bar_moves_with_each_iteration_and_shows_the_cost(bars, clean_three):
    from parashock.averaging import fit

    made = bars(fit)
    derived = ps.derive(
        clean_three, "fit", mode="continuity", max_iterations=6, progress=True
    )
    (bar,) = made
    details = derived.details
    # one step a Jacobian (an iteration of the optimiser), each with its cost
    assert bar.n == details["iterations"] == len(bar.updates) >= 2
    costs = [float(postfix["cost"]) for _, postfix in bar.updates]
    assert costs[0] == pytest.approx(details["cost_start"], rel=1e-3)
    assert costs[-1] == pytest.approx(details["cost_end"], rel=1e-3)
    assert all(b <= a for a, b in zip(costs, costs[1:], strict=False))
    assert bar.closed and bar.total == bar.n  # it ends at the iterations it took
    # off: the same pair
    quiet = ps.derive(
        clean_three, "fit", mode="continuity", max_iterations=6, progress=False
    )
    np.testing.assert_array_equal(
        quiet.functions.inflow_ratio, derived.functions.inflow_ratio
    )


# ------------------------------------------------------- validate and sweep


def test_validate_moves_a_bar_per_mode(bars, two_records):
    from parashock import validation

    made = bars(validation)
    pairs = {m: ps.read_functions(shipped_functions_path(m)) for m in MODES}
    ps.validate(pairs, two_records, progress=True)
    (bar,) = made
    assert bar.total == 2 and bar.n == 2 and bar.closed and not bar.disable


def test_sweep_takes_auto_and_moves_its_bar_by_cases(bars, monkeypatch):
    from parashock.sweeps import engine

    made = bars(engine)
    pair = ps.read_functions(shipped_functions_path("prescribed_area"))
    design = ps.read_record(DATASET / f"{TWO[1]}.csv").conditions.replace(filling_time=None)
    cases = [design.replace(snatch_velocity=v) for v in (50.0, 60.0, 70.0)]
    monkeypatch.setattr(sys, "stderr", Pipe())
    ps.sweep(pair, cases, chunk=2)
    (bar,) = made
    assert bar.progress == "auto" and bar.disable  # the default, off on a pipe
    assert bar.total == 3 and [k for k, _ in bar.updates] == [2, 1]
