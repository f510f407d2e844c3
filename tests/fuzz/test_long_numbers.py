"""A damaged cell's long run of digits is read in a time linear in its length.

Every number the readers take (a log's cells, a rate, an events time, a stage list,
a quantity with its unit) is matched by one pattern, :data:`parashock.units.NUMBER_PATTERN`.
Written as ``\\d+\\.?\\d*`` it backtracked quadratically on a run of digits that does
not end the cell: a 30,000-digit cell in a text log took 32 s to read, a
200,000-digit worksheet cell (the fuzz campaign's) over 3 minutes. The checks run in
a child process with a time limit of 120 s, so that a regression fails instead of
stalling the suite; the linear patterns take milliseconds (a million digits).

A column label's pattern (a text log's or a workbook's header, a record's) is linear
too: its name lazy between two ``\\s*`` backtracked cubically on a run of spaces
before a damaged header cell (2,000 spaces in a record's header took 6 s) and
quadratically on one inside it (a 40,000-character text-log header cell, 7 s). A test
sheet's key lines are found in one pass: a search per key, whose ``^\\s*`` ran over
every following blank line, was quadratic in the blank lines and in the keys. A
unit text over :data:`parashock.units.MAX_UNIT_LENGTH` characters is refused before
pint, whose parser is quadratic in it (13 s on 40,000 characters).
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
    from parashock import read_record, units
    from parashock.ingest import clocks, clocktext, rawtables, read_test_sheet, sheet
    from parashock.ingest import textlogs
    from parashock.ingest.logs import read_log
    from parashock.io import csvtext
    from parashock.io.stagefields import read_quantity_list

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

    # column labels: a long run of spaces before, inside or after a damaged cell
    spaces = " " * 1_000_000
    texts = ("a" + spaces + "x", spaces + "x", "a [s]" + spaces + "x", "(s)" + spaces + "x")
    for name, match in {
        "LABEL": rawtables.LABEL.match,
        "LABEL_PATTERN": csvtext.LABEL_PATTERN.match,
        "PAREN_LABEL_PATTERN": csvtext.PAREN_LABEL_PATTERN.match,
    }.items():
        for text in texts + ("a" + "\n" * 1_000_000 + "x", "a " * 500_000 + "x"):
            assert not match(text), name
        assert match(" force [lbf] ") or match(" force (lbf) "), name
    assert rawtables.split_label(" force" + spaces + "[lbf] ") == ("force", "lbf")
    assert csvtext.LABEL_PATTERN.match(" t" + spaces + "[s] ").groups() == ("t", "s")

    # a test sheet's key lines: one pass, however many blank lines and keys
    assert sheet._key_lines("a = 1\n" + "\n" * 1_000_000 + "# c\nb = 2\n")["b"] == 1_000_003
    assert len(sheet._key_lines("".join(f"k{i} = 1\n" for i in range(100_000)))) == 100_000

    # through the readers: a text log's header cell, a record's header, a test sheet
    log.write_text("time [s],force" + " " * 60_000 + "x\n" + "0.0,1\n" * 10)
    assert list(read_log(log).columns)[1].endswith("x")
    record = log.with_name("record.csv")
    record.write_text(
        "# parashock record v1\n# test_id: X\ntime [s]," + spaces + "x\n0.0,1\n"
    )
    try:
        read_record(record)
    except ParashockError:
        pass  # a header without a unit
    toml = log.with_name("sheet.toml")
    toml.write_text('a = "1"\n' + "\n" * 1_000_000 + '# c\nb = "2"\n')
    assert read_test_sheet(toml)[1]["b"] == 1_000_003
    # a unit text pint would parse in quadratic time is refused before it
    from parashock.exceptions import UnitError
    from parashock.ingest.textlogs import is_unit

    assert not is_unit("a" * 1_000_000)
    try:
        units.parse_unit("a" * 1_000_000, "force", field="force")
    except UnitError as exc:
        assert "1000000 characters" in str(exc) and len(str(exc)) < 200, str(exc)
    else:
        raise AssertionError("a million-character unit was read")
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
