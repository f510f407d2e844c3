"""What few tests can give: derive warns below three; CV+ says what n residuals resolve.

The ranks are checked against :func:`parashock.intervals.cv_plus_bounds` itself,
on synthetic residuals: the statement printed is the arithmetic the intervals use.
"""

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import parashock as ps
from parashock.cli import main
from parashock.conditions import condition_groups
from parashock.exceptions import DataWarning
from parashock.intervals import (
    MIN_GROUPS,
    cv_plus_bounds,
    cv_plus_ranks,
    resolution_note,
    resolvable_levels,
)

DATASET = Path(__file__).resolve().parents[1] / "datasets" / "usaf-synthetic"
# ten records of ten different conditions (ten groups)
TEN = [
    "003ft-0.5lb-050fps-A",
    "003ft-1lb-100fps-A",
    "005ft-300lb-200fps-A",
    "012ft-2000lb-300fps-A",
    "016ft-150lb-200fps-A",
    "028ft-439lb-225fps-A",
    "035ft-500lb-250fps-A",
    "064ft-2200lb-205fps-A",
    "080ft-3500lb-180fps-A",
    "100ft-5410lb-156fps-A",
]


@pytest.fixture(scope="module")
def ten():
    records = [ps.read_record(DATASET / f"{k}.csv") for k in TEN]
    assert len(set(condition_groups(records))) == 10
    return records, ps.extract_many(records, method="paper", progress=False)


# ------------------------------------------------------------ derive from few


@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("method", ["mean", "median", "select"])
def test_derive_from_one_or_two_tests_derives_and_warns(ten, n, method):
    extractions = ten[1][:n]
    with pytest.warns(DataWarning, match=f"derived from {n} tests?: unique functions") as w:
        derived = ps.derive(extractions, method)
    (message,) = [str(x.message) for x in w if issubclass(x.category, DataWarning)]
    assert f"at least {MIN_GROUPS} groups of test conditions" in message
    if method == "mean":
        grid = derived.functions.T
        expected = np.mean([e.functions().inflow(grid) for e in extractions], axis=0)
        np.testing.assert_allclose(derived.functions.inflow_ratio, expected, rtol=0, atol=0)


def test_derive_from_three_tests_does_not_warn(ten):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ps.derive(ten[1][:3])


# shown by the command as one line, not raised
@pytest.mark.filterwarnings("default::parashock.exceptions.DataWarning")
def test_the_derive_command_from_two_records_warns_in_one_line(ten, tmp_path, capsys):
    folder = tmp_path / "two"
    folder.mkdir()
    for r in ten[0][:2]:
        shutil.copy(DATASET / f"{r.test_id}.csv", folder)
    out = tmp_path / "f.csv"
    assert main(["derive", str(folder), "--extraction", "paper", "--out", str(out)]) == 0
    err = [
        line
        for line in capsys.readouterr().err.splitlines()
        if "unique functions need many tests" in line
    ]
    assert len(err) == 1 and err[0].startswith("parashock derive: warning: derived from 2")
    assert out.exists()


# ------------------------------------------------- what n residuals resolve


def test_the_ranks_are_those_cv_plus_bounds_takes():
    # residuals 1..n at equal centres: the bounds are -R and +R of the ranks
    for n in range(1, 41):
        residuals = np.arange(1.0, n + 1)
        centres = np.zeros((n, 1))
        for level in np.linspace(0.05, 0.99, 95):
            low, high = cv_plus_bounds(centres, residuals, level)
            lo_rank, hi_rank = cv_plus_ranks(n, level)
            assert (low[0] == -np.inf) == (lo_rank < 1)
            assert (high[0] == np.inf) == (hi_rank > n)
            if lo_rank >= 1:
                assert low[0] == -residuals[::-1][lo_rank - 1]  # lo_rank-th largest R
            if hi_rank <= n:
                assert high[0] == residuals[hi_rank - 1]
            # symmetric: the k-th most extreme on both sides
            if lo_rank >= 1 and hi_rank <= n:
                assert n + 1 - hi_rank == lo_rank


@pytest.mark.parametrize("n", [1, 2, 4, 9, 16, 19, 30, 43])
def test_the_resolvable_levels_are_where_cv_plus_bounds_changes(n):
    below_extreme, finite = resolvable_levels(n)
    assert finite == pytest.approx(n / (n + 1)) and below_extreme == pytest.approx(
        (n - 1) / (n + 1)
    )
    rng = np.random.default_rng(n)
    residuals = rng.permutation(np.arange(1.0, n + 1)) * 0.01  # distinct, largest 0.01 n
    centres = np.zeros((n, 1))
    largest = residuals.max()

    def bounds(level):
        low, high = cv_plus_bounds(centres, residuals, level)
        return low[0], high[0]

    # a finite interval up to n/(n+1) exactly, none above
    low, high = bounds(finite)
    assert np.isfinite(low) and np.isfinite(high)
    assert bounds(finite + 1e-6) == (-np.inf, np.inf)
    # just above (n-1)/(n+1): each bound is the largest residual; at it, a lesser one
    low, high = bounds(below_extreme + 1e-6)
    assert (low, high) == (-largest, largest)
    if n >= 2:
        low, high = bounds(below_extreme)
        assert high < largest and low > -largest


def test_the_note_of_sixteen_residuals_at_ninety_percent():
    # the case of the issue: 16 held-out tests, one -29 % residual, every interval
    # +-35 %: at 90 % each bound is the most extreme of the 16
    note = resolution_note(16, 0.9)
    assert "16 residuals" in note and "most extreme" in note
    assert "88.2 %" in note and "94.1 %" in note  # 15/17 and 16/17
    assert "no finite" not in note
    # 43 residuals at 90 %: the 4th most extreme (floor(0.1 * 44) = 4)
    assert "4th most extreme" in resolution_note(43, 0.9)
    # 5 residuals cannot give a 90 % interval (5/6 = 83.3 %)
    note = resolution_note(5, 0.9)
    assert "no finite 90 % interval" in note and "83.3 %" in note
    # a range of counts is described at its fewest
    assert "13 to 16 residuals" in resolution_note([16, 13, 15], 0.9)


def test_derive_intervals_prints_what_its_residuals_resolve(ten, tmp_path, capsys):
    folder = tmp_path / "ten"
    folder.mkdir()
    for r in ten[0]:
        shutil.copy(DATASET / f"{r.test_id}.csv", folder)
    out = tmp_path / "f.csv"
    argv = [
        "derive",
        str(folder),
        "--extraction",
        "paper",
        "--intervals",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    # ten residuals at predict's 90 %: 10/11 = 90.9 % is the most; each bound the
    # most extreme of the ten
    assert "10 residuals" in text and "most extreme" in text and "90.9 %" in text


def test_validate_loo_prints_what_each_tests_residuals_resolve(ten, tmp_path, capsys):
    folder = tmp_path / "ten"
    folder.mkdir()
    for r in ten[0]:
        shutil.copy(DATASET / f"{r.test_id}.csv", folder)
    argv = ["validate", str(folder), "--extraction", "paper", "--loo", "mean"]
    argv += ["--mode", "continuity", "--level", "0.85", "--out", str(tmp_path / "r.csv")]
    assert main(argv) == 0
    text = capsys.readouterr().out
    # each test's interval: the nine residuals of the other groups; at 85 % the
    # most extreme (8/10 = 80 % < 85 % <= 9/10)
    assert "9 residuals" in text and "most extreme" in text and "80.0 %" in text
