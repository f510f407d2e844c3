"""A Ctrl-C dropped by a callback from C still ends the run, and nothing lands."""

import ctypes
import signal
import threading
import time

import pytest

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


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_dropped_interrupt_is_remembered_and_no_output_lands(tmp_path):
    target = tmp_path / "out.csv"
    # Ctrl-C's Python handler, as a command starts with it (this test process may
    # have SIGINT ignored, after a Dask cluster's close: remembering leaves that)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _remembered_and_nothing_lands(target)
    finally:
        signal.signal(signal.SIGINT, before)


def _remembered_and_nothing_lands(target):
    tmp_path = target.parent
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
