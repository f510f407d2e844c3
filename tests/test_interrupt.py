"""Ctrl-C, as a terminal sends it (SIGINT to the whole foreground process group).

Whenever it comes (while the modules load, a Dask cluster starts, or the work runs),
the command prints one line, shuts its cluster down, exits 130 and leaves nothing
partial behind.
"""

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.conftest import REPO

pytestmark = [
    pytest.mark.skipif(os.name != "posix", reason="process groups and SIGINT: POSIX"),
    pytest.mark.xdist_group("interrupt"),
]

DATASET = REPO / "datasets" / "usaf-synthetic"


def _default_interrupt():
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(arguments, folder, after):
    """Run ``python -m parashock ARGUMENTS``, SIGINT its process group ``after``
    seconds on; return (status, the lines on stderr)."""
    process = subprocess.Popen(
        [sys.executable, "-m", "parashock", *arguments],
        cwd=folder,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own group, as a terminal's foreground job
        # and Ctrl-C's default action, as a terminal's foreground job has it: a
        # process started with SIGINT ignored (as a test process may have it,
        # after a Dask cluster's close) keeps it ignored, and Python then installs
        # no KeyboardInterrupt
        preexec_fn=_default_interrupt,
    )
    time.sleep(after)
    os.killpg(process.pid, signal.SIGINT)
    try:
        _, err = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # pragma: no cover - a hang is the failure
        os.killpg(process.pid, signal.SIGKILL)
        raise
    # the workers and every other process of the group are gone with it
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.2)
    else:
        os.killpg(process.pid, signal.SIGKILL)
        raise AssertionError("processes of the interrupted command outlived it")
    text = err.decode("utf-8", "replace")
    # a progress bar's own line (carriage returns) is not a message
    lines = [line for line in text.split("\n") if line.strip() and "\r" not in line]
    return process.returncode, lines


def _nothing_partial(folder):
    left = sorted(p.name for p in folder.iterdir())
    assert left == [], f"left behind: {left}"


def test_an_interrupted_extraction_says_one_line_and_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    arguments = ["extract", str(DATASET), "--extraction", "paper", "--out", str(out)]
    status, lines = _interrupt(arguments, tmp_path, 2.0)
    # 130, or killed by SIGINT (-2): a shell reports either as 130
    assert status in (130, -signal.SIGINT), lines
    assert lines == ["parashock: interrupted"]
    _nothing_partial(out)


@pytest.mark.slow  # a Dask cluster's start and shutdown: once, in CI's slow pass
@pytest.mark.parametrize("moment", ["starting", "working"])
def test_an_interrupt_shuts_the_dask_cluster_down_quietly(tmp_path, moment):
    out = tmp_path / "out"
    out.mkdir()
    table = out / "table.csv"
    arguments = ["derive", str(DATASET), "--extraction", "paper", "--intervals"]
    arguments += ["--workers", "2", "--out", str(table)]
    if moment == "starting":  # the extraction is over and the cluster starts
        status, lines = _interrupt(arguments, tmp_path, 2.5)
    else:  # the cluster is up and the 30 folds run (about 20 s of them)
        status, lines = _interrupt(arguments, tmp_path, 8.0)
    assert status in (130, -signal.SIGINT), lines
    assert lines == ["parashock: interrupted"]
    _nothing_partial(out)
