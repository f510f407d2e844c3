"""A Ctrl-C dropped by a callback from C still ends the run, and nothing lands."""

import ctypes
import signal
import threading
import time

import pytest

from parashock.cli import main
from parashock.cli._common import COMMANDS
from parashock.exceptions import ExtractionError
from parashock.interrupts import check, interrupted, remembering
from parashock.io.atomic import commit_outputs


def _interrupt_inside_a_c_callback():
    """SIGINT this process while a ctypes callback runs (its exception is dropped)."""

    @ctypes.CFUNCTYPE(None)
    def callback():
        # at the main thread, where Python runs its handlers
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:  # the handler runs between bytecodes here
            pass

    callback()  # returns: ctypes prints "Exception ignored" and goes on
    return True


@pytest.fixture
def python_sigint():
    """Ctrl-C's Python handler for the test, as a command starts with it.

    A test process may hold another (remembering then leaves SIGINT alone, as it
    should): this test failed so in one CI run.
    """
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_dropped_interrupt_is_remembered_and_no_output_lands(tmp_path, python_sigint):
    target = tmp_path / "out.csv"
    with remembering():
        assert not interrupted()
        assert _interrupt_inside_a_c_callback()  # the run went on
        assert interrupted()
        with pytest.raises(KeyboardInterrupt):
            commit_outputs({target: lambda p: p.write_text("a,b\n")})
        with pytest.raises(KeyboardInterrupt):
            check()
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_an_interrupt_outputs_land(tmp_path):
    target = tmp_path / "out.csv"
    with remembering():
        commit_outputs({target: lambda p: p.write_text("a,b\n")})
        check()
    assert target.read_text() == "a,b\n"


def _interrupt_turned_into(error):
    """A command's run whose Ctrl-C a library turns into ``error`` (numba: SystemError)."""

    def run(args):
        try:
            signal.raise_signal(signal.SIGINT)  # counted, and raised here
        except KeyboardInterrupt as exc:
            raise error from exc
        raise AssertionError("SIGINT raised nothing")

    return run


@pytest.mark.parametrize(
    "error",
    [
        SystemError("returned a result with an exception set"),
        ExtractionError("record 'X': the fit failed"),
    ],
    ids=["library-error", "parashock-error"],
)
def test_an_interrupt_turned_into_another_error_is_the_interruption(
    error, tmp_path, capsys, monkeypatch, python_sigint
):
    """Exit 130 with one line, not the other error's traceback or message."""
    help_text, configure, _ = COMMANDS["synth"]
    monkeypatch.setitem(
        COMMANDS, "synth", (help_text, configure, _interrupt_turned_into(error))
    )
    assert main(["synth", "--out", str(tmp_path / "out")]) == 130
    assert capsys.readouterr().err.splitlines() == ["parashock: interrupted"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_error_without_an_interrupt_is_raised(tmp_path, monkeypatch, python_sigint):
    help_text, configure, _ = COMMANDS["synth"]

    def run(args):
        raise SystemError("a library's own failure")

    monkeypatch.setitem(COMMANDS, "synth", (help_text, configure, run))
    with pytest.raises(SystemError, match="own failure"):
        main(["synth", "--out", str(tmp_path / "out")])
