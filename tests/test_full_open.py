"""The full-open area Sp_max: header key, film plateau, and its use downstream."""

import json
import warnings

import numpy as np
import pytest

import parashock as ps
from parashock.averaging import inverse_variance_mean
from parashock.cli import main
from parashock.data import shipped_functions_path
from parashock.exceptions import PlausibilityWarning
from parashock.extraction.fullopen import plateau_area, with_full_open_area
from parashock.io.fields import conditions_from_fields, record_from_parts
from tests.conftest import PREDICT_44, REPO

FIELDS = {
    "test_id": "x",
    "nominal_diameter": "28 ft",
    "suspended_weight": "439 lbf",
    "snatch_velocity": "225 ft/s",
    "altitude": "6075 ft",
}


@pytest.mark.parametrize(
    ("text", "ratio"),
    [("0.44", 0.44), ("0.44 S0", 0.44), (f"{0.44 * np.pi * 28**2 / 4!r} ft^2", 0.44)],
)
def test_the_header_key_is_a_ratio_of_s0_or_an_area(text, ratio):
    c = conditions_from_fields({**FIELDS, "full_open_area": text})
    assert c.full_open_area_ratio == pytest.approx(ratio, rel=1e-12)
    assert conditions_from_fields(FIELDS).full_open_area_ratio is None


def test_a_full_open_area_beyond_the_cloth_is_refused_and_an_odd_one_warned():
    with pytest.raises(ps.exceptions.ValueRangeError, match="at most 0.565"):
        conditions_from_fields({**FIELDS, "full_open_area": "0.6"})
    with pytest.warns(PlausibilityWarning, match=r"'x'.*0\.250 is outside"):
        conditions_from_fields({**FIELDS, "full_open_area": "0.25"})


def test_plateau_is_a_robust_mean_of_the_frames_after_the_fill():
    rng = np.random.default_rng(5)
    T = np.linspace(0, 1.5, 61)
    sp = np.where(T < 1, 100 * T**2, 100.0) * (1 + rng.normal(0, 0.03, T.size))
    sp[-3] = 180.0  # a blurred frame
    area, frames = plateau_area(T, sp)
    after = T >= 1
    after_clean = after.copy()
    after_clean[-3] = False
    clean = sp[after_clean]
    assert frames == after.sum() - 1
    assert area == pytest.approx(np.mean(clean), rel=1e-12)
    assert area == pytest.approx(100.0, rel=0.02)
    assert plateau_area(T[:-19], sp[:-19]) == (pytest.approx(np.nan, nan_ok=True), 0)


def test_a_larger_full_open_area_raises_the_predicted_peak():
    base = conditions_from_fields(FIELDS)
    functions = ps.read_functions(shipped_functions_path("prescribed_area"))
    peaks = []
    for ratio in (None, 0.38, 0.46):
        c = base.replace(full_open_area_ratio=ratio)
        peaks.append(ps.solve_batch(functions, [c]).max_force[0])
    assert peaks[1] < peaks[0] < peaks[2]


def test_predict_takes_the_full_open_area(capsys):
    def run(*extra):
        assert main([*PREDICT_44, "--json", *extra]) == 0
        return json.loads(capsys.readouterr().out)["max_force"]["value"]

    assert run("--full-open-area", "0.46") > run() > run("--full-open-area", "0.38")
    assert main([*PREDICT_44, "--full-open-area", "0.7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--full-open-area" in err[0]


def test_a_record_is_predicted_with_its_own_measured_full_open_area():
    read = ps.read_record(
        REPO / "datasets" / "usaf-realistic" / "028ft-200lb-225fps-RA.csv"
    )
    # reading computes nothing from the samples: the header states no Sp_max
    assert read.full_open_area_source is None
    assert read.conditions.full_open_area_ratio is None
    record = with_full_open_area(read)
    assert record.full_open_area_source == "film"
    assert with_full_open_area(record) is record  # the step runs once
    assert record.data is read.data  # the SI samples are shared, not converted again
    measured = record.conditions.full_open_area_ratio
    assert 0.35 < measured < 0.38  # this canopy's truth: 0.363
    functions = ps.read_functions(shipped_functions_path("prescribed_area"))
    # validation takes the step itself, from the record as read
    report = ps.validate(functions, [read], modes=("prescribed_area",))
    model = ps.solve_batch(
        functions, [record.conditions.replace(filling_time=None, full_open_area_ratio=None)]
    )
    own = ps.solve_batch(functions, [record.conditions.replace(filling_time=None)])
    predicted = report.table["prescribed_area:max_force_predicted"].iloc[0]
    assert predicted == pytest.approx(own.max_force[0], rel=1e-9)
    assert own.max_force[0] < model.max_force[0]


def test_the_header_overrides_the_film():
    path = REPO / "datasets" / "usaf-realistic" / "028ft-200lb-225fps-RA.csv"
    text = path.read_text().replace("# altitude:", "# full_open_area: 0.40\n# altitude:", 1)
    record = with_full_open_area(ps.io.record_csv.parse_record(text, source="with-key.csv"))
    assert record.full_open_area_source == "header"
    assert record.conditions.full_open_area_ratio == 0.40


def test_inverse_variance_mean_weighs_by_precision_and_between_test_spread():
    values = np.array([[1.0, 2.0], [3.0, 2.0], [2.0, 2.0]])
    equal = inverse_variance_mean(values, np.full(values.shape, 0.5))
    np.testing.assert_allclose(equal, values.mean(axis=0), rtol=1e-12)
    # tests that agree within their variances: tau^2 = 0, the fixed-effect mean
    agree = np.array([[1.0], [1.2]])
    var = np.array([[1.0], [4.0]])
    assert inverse_variance_mean(agree, var)[0] == pytest.approx((1.0 + 1.2 / 4) / 1.25)
    # tests far apart beyond their variances: tau^2 > 0 pulls the weights together
    apart = np.array([[0.0], [10.0]])
    var = np.array([[0.01], [1.0]])
    w = 1 / var[:, 0]
    fixed = np.sum(w * apart[:, 0]) / w.sum()
    q = np.sum(w * (apart[:, 0] - fixed) ** 2)
    tau2 = (q - 1) / (w.sum() - np.sum(w**2) / w.sum())
    ws = 1 / (var[:, 0] + tau2)
    assert inverse_variance_mean(apart, var)[0] == pytest.approx(
        np.sum(ws * apart[:, 0]) / ws.sum(), rel=1e-12
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inverse_variance_mean(values, np.full(values.shape, 1e-6))


def test_an_implausible_measured_plateau_warns_naming_the_test():
    path = REPO / "datasets" / "usaf-realistic" / "028ft-200lb-225fps-RA.csv"
    record = with_full_open_area(ps.read_record(path))
    table = record.table.copy()
    table["projected_area"] = table["projected_area"] * 0.6  # plateau 0.22 S0
    read = record_from_parts(
        record.header, table, record.units, record.labels, source="odd.csv"
    )
    with pytest.warns(PlausibilityWarning, match=r"'028ft-200lb-225fps-RA'.*film.*0\.2"):
        odd = with_full_open_area(read)
    assert odd.full_open_area_source == "film"
    assert odd.conditions.full_open_area_ratio == pytest.approx(
        0.6 * record.conditions.full_open_area_ratio, rel=1e-9
    )
