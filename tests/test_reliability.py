"""What the model returns outside its range is marked; what is not finite fails.

The marks are checked against independent facts of each case: a peak at t = 0 is
the largest force of the solver's own history at its first node, and the filling
distance t_f v_s / D0 is computed here from the result and the conditions.
"""

import json

import numpy as np
import pytest

from parashock import exceptions as exc
from parashock.cli import main
from parashock.data import shipped_functions_path
from parashock.forward.batch import solve_batch
from parashock.forward.results import (
    EXTRAPOLATED_FILLING_DISTANCE,
    EXTRAPOLATED_FILLING_TIME,
)
from parashock.functions import InputFunctions
from parashock.io.fields import conditions_from_fields
from parashock.io.tables import read_functions
from parashock.options import ModelOptions
from parashock.sweeps import sweep

pytestmark = [
    pytest.mark.xdist_group("reliability"),
    # light large canopies at speed are implausible too: that is the point here
    pytest.mark.filterwarnings("ignore::parashock.exceptions.PlausibilityWarning"),
]


def _case(d0, w, v, test_id="case"):
    return conditions_from_fields(
        {
            "test_id": test_id,
            "nominal_diameter": d0,
            "suspended_weight": w,
            "snatch_velocity": v,
            "altitude": "6075 ft",
        }
    )


def test_batch_marks_a_peak_at_snatch_and_a_long_fill():
    functions = read_functions(shipped_functions_path("prescribed_area"))
    cases = [
        _case("28 ft", "439 lbf", "225 ft/s"),  # the paper's C-9: in range
        _case("28 ft", "20 lbf", "600 ft/s"),  # a light canopy at speed
        _case("50 ft", "150 lbf", "400 ft/s"),  # t_f = 11.5 s: a long fill
    ]
    batch = solve_batch(functions, cases, ModelOptions(), histories=True)
    assert batch.status(0) == "ok"
    # case 1 peaks at the first node of its own history
    history = batch.history_arrays(1)
    assert np.argmax(history["force"]) == 0
    assert batch.status(1) == "extrapolated: peak at snatch"
    for k in range(3):
        distance = (
            batch.filling_time[k] * cases[k].snatch_velocity / cases[k].nominal_diameter
        )
        beyond = distance > EXTRAPOLATED_FILLING_DISTANCE
        at_snatch = batch.status(k) == "extrapolated: peak at snatch"
        long = batch.filling_time[k] > EXTRAPOLATED_FILLING_TIME
        assert (beyond or long) == ("beyond" in batch.status(k)) or at_snatch


def test_a_filling_time_at_the_jump_to_a_stalled_pass_is_a_failure():
    # 100 ft, 5 lbf at 600 ft/s: the reference solver fills in t_f = 291 s; at the
    # batch's fixed steps every pass beyond t_f = 31 s stops the load within a step,
    # so its condition jumps there from -0.93 to the stall. A bracket closing on the
    # jump is no root: the case fails (it once came out as t_f = 40 s). Likewise
    # 120 ft, 5 lbf at 20 ft/s (reference: t_f = 419 s, F_max = 22.4 N; once 274 s
    # and 27.7 N)
    functions = read_functions(shipped_functions_path("prescribed_area"))
    cases = [_case("100 ft", "5 lbf", "600 ft/s"), _case("120 ft", "5 lbf", "20 ft/s")]
    for engine in ("numba", "numpy"):
        batch = solve_batch(functions, cases, errors="report", engine=engine)
        for k in range(2):
            assert batch.status(k).startswith("failed: no filling time found")
            assert "use the reference solver" in batch.failures[k]


def test_a_result_that_is_not_finite_and_positive_is_a_failure():
    functions = read_functions(shipped_functions_path("prescribed_area"))
    bad = InputFunctions(functions.T, functions.area_ratio, functions.inflow_ratio * 1e-12)
    batch = solve_batch(
        bad, [_case("28 ft", "439 lbf", "225 ft/s")], ModelOptions(), errors="report"
    )
    assert 0 in batch.failures and batch.status(0).startswith("failed")
    assert np.isnan(batch.max_force[0]) and np.isnan(batch.filling_time[0])


def test_sweep_status_and_summary_count_the_marked_cases():
    functions = read_functions(shipped_functions_path("prescribed_area"))
    cases = [_case("28 ft", "439 lbf", "225 ft/s"), _case("28 ft", "20 lbf", "600 ft/s")]
    table, summary = sweep(functions, cases)
    assert list(table["status"]) == ["ok", "extrapolated: peak at snatch"]
    assert summary.extrapolated == 1 and summary.failed == 0


def test_predict_prints_the_mark_and_json_carries_it(capsys):
    # an imposed filling time of 30 s for the C-9 at 225 ft/s: 240 D0/v_s of travel
    argv = ["predict", "--nominal-diameter", "28 ft", "--suspended-weight", "439 lbf",
            "--snatch-velocity", "225 ft/s", "--altitude", "6075 ft"]  # fmt: skip
    assert main([*argv, "--filling-time", "30 s", "--json"]) == 0
    status = json.loads(capsys.readouterr().out)["status"]
    assert status.startswith("extrapolated: t_f = 30 s beyond 20 D0/v_s")
    assert main([*argv, "--filling-time", "30 s"]) == 0
    assert "status                 extrapolated" in capsys.readouterr().out
    assert main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "ok"


def test_predict_names_the_field_when_the_canopy_model_cannot_hold_it(capsys):
    argv = ["predict", "--nominal-diameter", "28 ft", "--suspended-weight", "439 lbf",
            "--snatch-velocity", "225 ft/s", "--altitude", "6075 ft",
            "--suspension-line-length", "0.01 ft"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "field 'suspension_line_length'" in err[0]


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("nominal_diameter", "1e-300 ft", "10 um to 100 km"),
        ("snatch_velocity", "1e-320 ft/s", "1e-5 m/s to 100 km/s"),
        ("suspended_weight", "1e308 lbf", "not finite in SI"),
        ("filling_time", "1e9 s", "0.1 us to 1e6 s"),
    ],
)
def test_physical_limits_are_errors_at_reading(key, value, expected):
    fields = {
        "test_id": "x",
        "nominal_diameter": "28 ft",
        "suspended_weight": "439 lbf",
        "snatch_velocity": "225 ft/s",
        "altitude": "6075 ft",
        key: value,
    }
    with pytest.raises(exc.ValueRangeError, match=expected) as info:
        conditions_from_fields(fields, source="sheet.toml")
    assert info.value.field == key


def test_function_tables_beyond_any_canopy_are_refused():
    functions = read_functions(shipped_functions_path("prescribed_area"))
    phi = functions.inflow_ratio.copy()
    phi[3] = -1e12
    with pytest.raises(exc.FunctionTableError, match="inflow ratio within"):
        InputFunctions(functions.T, functions.area_ratio, phi)
    area = functions.area_ratio.copy()
    area[5] = 50.0
    with pytest.raises(exc.FunctionTableError, match="area ratio of at most"):
        InputFunctions(functions.T, area, functions.inflow_ratio)
