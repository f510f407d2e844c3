"""Averaging into near-unique functions, checked on records with a known truth.

Records made by the generator without per-test variation, without elastic lines and
without noise (``clean=True``) are described exactly by the toolkit's own model in
``continuity`` mode: every extracted and every derived inflow function must match
the generating one, and in continuity mode the derived pair must predict every
test's F_max within 1 percent.
"""

import numpy as np
import pytest

from parashock.averaging import METHODS, ForceTargets, derive, spread
from parashock.extraction import extract
from parashock.forward.batch import solve_batch
from parashock.functions import InputFunctions
from parashock.options import ModelOptions
from parashock.synth.generator import PLANS, TRUTH, Draw, generate_record, truth_inflow
from parashock.validation import validate

# the module-scoped fixtures are built once: every test of the module on one worker
pytestmark = pytest.mark.xdist_group("test_averaging")

CLEAN_IDS = [
    "003ft-0.5lb-070fps-A",
    "003ft-1lb-100fps-A",
    "012ft-2000lb-300fps-A",
    "028ft-439lb-225fps-A",
    "035ft-500lb-250fps-A",
    "064ft-2200lb-205fps-A",
    "100ft-5410lb-156fps-A",
]
T_B = 0.15


def central_inflow(T):
    d = Draw(
        TRUTH.inflow_end,
        TRUTH.inflow_exponent,
        0.0,
        1.786,
        TRUTH.initial_area_ratio,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    return truth_inflow(d)(T)


@pytest.fixture(scope="module")
def clean():
    plans = {p.test_id: (i, p) for i, p in enumerate(PLANS)}
    records = [generate_record(plans[k][1], plans[k][0], clean=True)[0] for k in CLEAN_IDS]
    # the paper's extraction: exact on noise-free records (the round trips below)
    return [extract(r, method="paper") for r in records]


def test_clean_extractions_match_the_generating_inflow(clean):
    for e in clean:
        T = e.table["T"].to_numpy()
        late = T >= T_B
        truth = central_inflow(T[late])
        # relative: phi falls to ~0.15 at T = 1, where an absolute bound says little;
        # 5 % is the budget of fitting noise-free samples (force and film)
        error = np.max(np.abs(e.table["inflow_ratio"].to_numpy()[late] / truth - 1))
        assert error < 0.05, e.test_id


@pytest.fixture(scope="module")
def derived(clean):
    out = {}
    for method in ("mean", "median"):
        out[method] = derive(clean, method)
    for mode in ("prescribed_area", "continuity"):
        out[f"select-{mode}"] = derive(clean, "select", mode=mode)
        out[f"fit-{mode}"] = derive(clean, "fit", mode=mode, max_iterations=8)
    return out


def test_every_method_recovers_the_generating_inflow(derived):
    for name, d in derived.items():
        f = d.functions
        late = f.T >= T_B
        error = np.max(np.abs(f.inflow_ratio[late] / central_inflow(f.T[late]) - 1))
        assert error < 0.05, name
        assert f.area_ratio[-1] == 1.0 and np.all(f.area_ratio > 0)


def test_continuity_mode_predicts_every_clean_test_within_one_percent(clean, derived):
    records = [e.record for e in clean]
    lines = []
    for name, d in derived.items():
        report = validate(d.functions, records)
        dev_c = report.table["continuity:deviation"].to_numpy()
        dev_p = report.table["prescribed_area:deviation"].to_numpy()
        lines.append(
            f"{name:26s} continuity max |dev| {np.max(np.abs(dev_c)):5.2f} %, "
            f"prescribed_area max |dev| {np.max(np.abs(dev_p)):5.1f} %"
        )
        if name == "fit-prescribed_area":
            continue  # a pair fitted for the other mode
        assert np.max(np.abs(dev_c)) < 1.0, name
    print("\n".join(lines))  # shown with -s: the prescribed-area deviations beside them


def test_select_picks_the_best_candidate(clean, derived):
    d = derived["select-continuity"]
    records = [e.record for e in clean]
    candidates = {e.test_id: e.functions() for e in clean}
    candidates["mean"] = derived["mean"].functions
    assert set(d.details["candidates"]) == set(candidates)
    # every candidate's RMS F_max deviation, measured by validation on its own
    rms = {}
    for name, pair in candidates.items():
        deviation = validate(pair, records, modes=("continuity",)).table
        rms[name] = np.sqrt(np.mean((deviation["continuity:deviation"] / 100) ** 2))
        assert d.details["candidates"][name] == pytest.approx(rms[name], rel=1e-9)
    assert d.details["selected"] == min(rms, key=rms.get)


def test_fit_improves_the_history_misfit_over_its_start(clean, derived):
    # the fit starts from its spline closest to the mean pair and minimises the
    # force-history misfit plus its penalties; validation, an evaluation of its
    # own, checks the result against the histories
    records = [e.record for e in clean]
    nrmse = {}
    for mode in ("prescribed_area", "continuity"):
        d = derived[f"fit-{mode}"]
        first = InputFunctions(
            d.functions.T, d.details["start_area"], d.details["start_inflow"]
        )
        column = f"{mode}:history_nrmse"
        start = validate(first, records, modes=(mode,)).table[column].mean()
        end = validate(d.functions, records, modes=(mode,)).table[column].mean()
        nrmse[mode] = (start, end)
    # prescribed area: the mean pair misses the clean histories (each test's area
    # history differs), and the fit brings them closer
    start, end = nrmse["prescribed_area"]
    assert end < start
    # continuity: the start is within 0.1 % of the clean histories already; there
    # the penalties outweigh the misfit and the fit trades a little of it for
    # smoothness, staying within 1 % of F_max (RMS over the history)
    start, end = nrmse["continuity"]
    assert start < 1e-3 and end < 1e-2


def test_prescribed_area_mode_reproduces_each_clean_test_from_its_own_pair(clean):
    # a test's own pair in the paper's mode, t_f from the continuity integral with
    # the test's own phi: its filling time and peak come back (the extraction is
    # exact up to the fits of noise-free samples: 1 % for t_f; 1.5 % for the peak,
    # which the 3 ft models' fills of 13-15 film frames set by their last frames)
    for e in clean:
        c = e.conditions.replace(filling_time=None)
        res = solve_batch(e.functions(), [c], ModelOptions(mode="prescribed_area"))
        assert res.filling_time[0] == pytest.approx(e.conditions.filling_time, rel=0.01)
        assert res.max_force[0] == pytest.approx(e.record.max_force, rel=0.015), e.test_id


def test_spread_and_provenance(clean, derived):
    f = derived["mean"].functions
    s = spread(clean)
    # the tests' spread, computed here from their tables
    phi = np.array([e.table["inflow_ratio"].to_numpy() for e in clean])
    np.testing.assert_allclose(f.extra["inflow_ratio_std"], phi.std(axis=0, ddof=1))
    np.testing.assert_allclose(s["inflow_ratio_min"], phi.min(axis=0))
    assert np.all(s["area_ratio_min"] <= f.area_ratio + 1e-12)
    assert np.all(f.area_ratio <= s["area_ratio_max"] + 1e-12)
    assert f.metadata["method"] == "mean"
    assert f.metadata["tests"].split(", ") == CLEAN_IDS
    assert {"parashock_version", "created", "options"} <= set(f.metadata)


def test_force_targets_bin_the_measured_force(clean):
    record = clean[0].record
    targets = ForceTargets.from_records([record], points=30, span=1.4)
    t, f = record.force_trace()
    edges = np.linspace(0, 1.4 * record.conditions.filling_time, 31)
    # each bin holds the mean of the samples in it (last bin closed)
    for k in range(30):
        inside = (t >= edges[k]) & ((t < edges[k + 1]) | ((k == 29) & (t <= edges[-1])))
        assert targets.force[0, k] == pytest.approx(f[inside].mean(), rel=1e-12)
    np.testing.assert_allclose(targets.times[0], 0.5 * (edges[:-1] + edges[1:]))
    assert targets.conditions[0].filling_time is None  # t_f is to be predicted


def test_unknown_method():
    with pytest.raises(ValueError, match="method"):
        derive([], "bogus")
    assert METHODS == ("mean", "median", "select", "fit")
