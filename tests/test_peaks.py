"""Locating the force peak between nodes (shared by the reference and batch solvers)."""

import numpy as np
import pytest

from parashock.forward.peaks import maximize, segment_peaks


def _segment(f, lo, hi, k=41):
    """Nodes and forces of one segment for two cases, and the exact evaluator."""
    t = np.linspace(lo, hi, k)
    nodes = np.vstack([t, t])
    forces = np.vstack([f(t), f(t)])

    def at(T, interval, cases):
        return f(T)

    return nodes, forces, at


def test_golden_section_finds_an_interior_maximum():
    x, fx = maximize(lambda x: -((x - 0.3) ** 2) + 2.0, np.zeros(1), np.ones(1))
    assert x[0] == pytest.approx(0.3, abs=1e-7)
    assert fx[0] == pytest.approx(2.0, rel=1e-14)


def test_peak_is_refined_between_nodes_across_segments():
    def f(t):
        return np.sin(np.pi * t)  # peak 1 at t = 0.5, between nodes of step 0.0333

    first = _segment(f, 0.0, 0.45, 10)
    second = _segment(f, 0.45, 1.0, 10)
    t_peak, f_max = segment_peaks(*zip(first, second, strict=True))
    np.testing.assert_allclose(t_peak, 0.5, atol=1e-7)
    np.testing.assert_allclose(f_max, 1.0, rtol=1e-13)


def test_a_non_finite_node_force_gives_no_peak():
    def f(t):
        return np.sin(np.pi * t)

    first = list(_segment(f, 0.0, 0.45))
    second = list(_segment(f, 0.45, 1.0))
    first[1] = first[1].copy()
    first[1][1, 5] = np.nan  # case 1 breaks in the first segment only
    t_peak, f_max = segment_peaks(*zip(first, second, strict=True))
    assert f_max[0] == pytest.approx(1.0, rel=1e-13)
    # the second segment's finite peak must not stand in for a broken history
    assert np.isnan(f_max[1]) and np.isnan(t_peak[1])
