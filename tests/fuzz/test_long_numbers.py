"""A damaged cell's long run of digits is read in a time linear in its length.

Every number the readers take (a log's cells, a rate, an events time, a stage list,
a quantity with its unit) is matched by one pattern, :data:`parashock.units.NUMBER_PATTERN`.
Written as ``\\d+\\.?\\d*`` it backtracked quadratically on a run of digits that does
not end the cell: a 30,000-digit cell in a text log took 32 s to read, a
200,000-digit worksheet cell (the fuzz campaign's) over 3 minutes. The checks run in
a child process with a time limit of 120 s, so that a regression fails instead of
stalling the suite; the linear patterns take milliseconds (a million digits).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

CHILD = textwrap.dedent(
    r"""
    import sys
    from pathlib import Path

    from parashock.exceptions import ParashockError
    from parashock.ingest import clocks, clocktext, textlogs
    from parashock.ingest.logs import read_log
    from parashock.io.stagefields import read_quantity_list
    from parashock import units

    digits = "1" * 1_000_000
    tails = ("x", "\nx", ".5e", " kHz x\nx", " lbf" + " " * 100_000 + "x\nx")
    for name, match in {
        "textlogs": textlogs._NUMBER.match,
        "clocks": clocks._SECONDS.match,
        "split_number": units.split_number,
    }.items():
        for tail in tails:
            match(digits + tail)
        assert match("-1.5e3"), name
        assert match(".5"), name
    assert units.split_number(" 12.5 lbf ") == ("12.5", "lbf")
    assert units.split_number("12 lbf\nx") is None

    # through the readers: a text log with a 60,000-digit cell, a rate, a quantity
    log = Path(sys.argv[1])
    log.write_text(
        "time [s],force [lbf]\n0.000,0\n0.001," + "1" * 60_000 + "x\n0.002,5\n0.003,7\n"
    )
    table = read_log(log)
    assert table.lines[-1] == 5, table.lines  # a damaged row ends the preamble
    for call in (
        lambda: clocktext.parse_rate(digits + " kHz x\nx", "sample_rate"),
        lambda: units.parse_number_and_unit(digits + "\nx", "force"),
        lambda: read_quantity_list({"t": "1.2, " + digits + " s x\nx"}, "t", "time"),
    ):
        try:
            call()
        except ParashockError:
            pass
    print("linear")
    """
)


def test_long_runs_of_digits_are_read_in_linear_time(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(tmp_path / "long.csv")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "linear"
