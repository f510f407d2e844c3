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
from parashock.synth.generator import PLANS, TRUTH, Draw, generate_record, truth_inflow
from parashock.validation import validate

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
    return [extract(r) for r in records]


def test_clean_extractions_match_the_generating_inflow(clean):
    for e in clean:
        T = e.table["T"].to_numpy()
        late = T >= T_B
        error = np.max(
            np.abs(e.table["inflow_ratio"].to_numpy()[late] - central_inflow(T[late]))
        )
        assert error < 0.03, e.test_id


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
        error = np.max(np.abs(f.inflow_ratio[late] - central_inflow(f.T[late])))
        assert error < 0.03, name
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
    rms = d.details["candidates"]
    assert d.details["selected"] == min(rms, key=rms.get)
    assert set(rms) == {e.test_id for e in clean} | {"mean"}


def test_fit_reduces_the_misfit_it_minimises(derived):
    for mode in ("prescribed_area", "continuity"):
        details = derived[f"fit-{mode}"].details
        assert details["cost_end"] <= details["cost_start"]


def test_spread_and_provenance(clean, derived):
    f = derived["mean"].functions
    s = spread(clean)
    np.testing.assert_allclose(f.extra["inflow_ratio_std"], s["inflow_ratio_std"])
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
