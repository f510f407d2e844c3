"""Ctrl-C that no library can swallow: remembered, and checked before outputs land.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the main thread is.
Inside a callback from C (numba's compiler and its cache call back into Python
through ctypes) the exception is printed as "ignored" and dropped, and the run goes
on as if no key had been pressed. While :func:`remembering` is in force, every
SIGINT is also counted; :func:`check` raises ``KeyboardInterrupt`` once one has
come, and the output writer calls it before it moves a run's files into place, so
that an interrupted run leaves nothing, whatever it was doing when the key came.
"""

from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["remembering", "check", "interrupted"]

_COUNT = [0]


def _handler(signum, frame):
    _COUNT[0] += 1
    raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether a SIGINT came while :func:`remembering` was in force."""
    return _COUNT[0] > 0


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT came (one a callback may have dropped)."""
    if interrupted():
        raise KeyboardInterrupt


@contextlib.contextmanager
def remembering():
    """Count SIGINTs (each still raises ``KeyboardInterrupt``) within the block.

    Only in the main thread and where SIGINT has Python's default handler (a
    process started with SIGINT ignored keeps it ignored; an embedding application's
    own handler is left alone).
    """
    own = (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    )
    if own:
        signal.signal(signal.SIGINT, _handler)
    _COUNT[0] = 0
    try:
        yield
    finally:
        if own:
            signal.signal(signal.SIGINT, signal.default_int_handler)
