"""Input-function tables: validation, interpolation, the functions format."""

import numpy as np
import pytest

from parashock.exceptions import FunctionTableError
from parashock.functions import InputFunctions
from parashock.io.tables import parse_functions, read_functions, write_functions

T = np.linspace(0, 1, 21)


def pair(**kw):
    values = dict(T=T, area_ratio=0.05 + 0.95 * T**2, inflow_ratio=1 - 0.8 * T)
    values.update(kw)
    return InputFunctions(values["T"], values["area_ratio"], values["inflow_ratio"])


@pytest.mark.parametrize(
    ("changes", "word"),
    [
        ({"T": np.linspace(0.1, 1, 21)}, "start at T = 0"),
        ({"T": np.linspace(0, 0.9, 21)}, "end at T = 1"),
        ({"area_ratio": np.where(T < 0.2, 0.0, 0.05 + 0.95 * T**2)}, "positive"),
        ({"area_ratio": 0.05 + 0.9 * T**2}, "area_ratio = 1 at T = 1"),
        ({"inflow_ratio": np.where(T == 0.5, np.nan, 1.0)}, "finite"),
    ],
)
def test_bad_tables_are_refused(changes, word):
    with pytest.raises(FunctionTableError, match=word):
        pair(**changes)


def test_interpolant_and_its_derivative():
    f = pair()
    grid = np.linspace(0, 1, 333)
    # a quadratic table is reproduced by the cubic spline exactly (not-a-knot)
    np.testing.assert_allclose(f.area(grid), 0.05 + 0.95 * grid**2, rtol=1e-12)
    np.testing.assert_allclose(f.area_rate(grid), 1.9 * grid, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f.inflow(grid), 1 - 0.8 * grid, rtol=1e-12)
    # beyond T = 1 the canopy is open
    assert f.area(1.2) == 1.0 and f.area_rate(1.2) == 0.0
    assert f.inflow(1.2) == pytest.approx(0.2)
    # at T = 1 itself, the left limit
    assert f.area_rate(1.0) == pytest.approx(1.9)


def test_csv_and_h5_round_trip(tmp_path):
    f = pair()
    f.metadata.update({"method": "mean", "tests": "A, B"})
    for name in ("f.csv", "f.h5"):
        write_functions(f, tmp_path / name)
        g = read_functions(tmp_path / name)
        np.testing.assert_array_equal(g.T, f.T)
        np.testing.assert_array_equal(g.area_ratio, f.area_ratio)
        np.testing.assert_array_equal(g.inflow_ratio, f.inflow_ratio)
        assert g.metadata["method"] == "mean"
    text = (tmp_path / "f.csv").read_text()
    assert text.startswith("# parashock functions v1\n# ")
    assert "\nT,area_ratio,inflow_ratio\n" in text


def test_malformed_table_text():
    with pytest.raises(FunctionTableError, match="first line"):
        parse_functions("T,area_ratio,inflow_ratio\n0,1,1\n", source="x")
    with pytest.raises(FunctionTableError, match="inflow_ratio"):
        parse_functions("# parashock functions v1\nT,area_ratio\n0,1\n1,1\n", source="x")


def test_area_interpolant_keeps_a_monotone_table_monotone():
    # a fill that ramps and then stops: a C2 cubic spline overshoots at the corners
    a = 0.05 + 0.95 * np.clip((T - 0.2) / 0.3, 0.0, 1.0)
    fine = np.linspace(0, 1, 4001)
    from scipy.interpolate import CubicSpline

    assert CubicSpline(T, a).derivative()(fine).min() < -0.1  # the case is real
    f = pair(area_ratio=a)
    np.testing.assert_allclose(f.area(T), a, rtol=0, atol=1e-15)  # through the table
    assert f.area_rate(fine).min() >= 0.0
    assert np.all(np.diff(f.area(fine)) >= -1e-15)
    # da/dT is the interpolant's own: central differences agree to O(h^2) away
    # from the knots (where the interpolant is C1, the second derivative jumps)
    h = 1e-6
    off_knots = np.min(np.abs(fine[:, None] - T[None, :]), axis=1) > 10 * h
    inner = fine[off_knots]
    central = (f.area(inner + h) - f.area(inner - h)) / (2 * h)
    np.testing.assert_allclose(f.area_rate(inner), central, atol=1e-5)
