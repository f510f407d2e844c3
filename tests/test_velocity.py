"""Velocity from the impulse (Eq. 7) and from the load's equation of motion."""

import math

import numpy as np
import pytest

from parashock.conditions import Conditions
from parashock.exceptions import ExtractionError, OptionsError
from parashock.extraction.forcefit import fit_force
from parashock.extraction.velocity import impulse_velocity, reference_load_velocity
from parashock.options import ModelOptions

F0, M, VS, TF = 5000.0, 100.0, 70.0, 0.8
T = np.linspace(0, 1, 101)


def pulse(T):
    return F0 * np.sin(np.pi * T) ** 2


def pulse_velocity(T):
    # v = v_s - (t_f/m) int_0^T F0 sin^2(pi T) dT
    return VS - TF / M * F0 * (T / 2 - np.sin(2 * np.pi * T) / (4 * np.pi))


def conditions(**kw):
    base = dict(
        nominal_diameter=5.0,
        suspended_mass=M,
        snatch_velocity=VS,
        air_density=1.2,
        filling_time=TF,
    )
    base.update(kw)
    return Conditions(**base)


@pytest.fixture(scope="module")
def fit():
    samples = np.linspace(0, 1, 400)
    # a degree-20 Chebyshev series represents sin^2 on [0, 1] to ~1e-15
    return fit_force(samples, pulse(samples), 20)


def test_paper_eq7_on_an_analytic_pulse(fit):
    v = impulse_velocity(T, fit, conditions(), method="paper_eq7").velocity
    np.testing.assert_allclose(v, pulse_velocity(T), rtol=1e-9)


def test_load_equation_without_gravity_equals_eq7(fit):
    # a guided horizontal load: gravity has no component along the path
    v = impulse_velocity(T, fit, conditions(trajectory="fixed")).velocity
    np.testing.assert_allclose(v, pulse_velocity(T), rtol=1e-9)


def test_load_equation_vertical_adds_gravity(fit):
    # theta = 0 (vertical, downward): sin(theta) = 0 keeps the path straight
    v = impulse_velocity(T, fit, conditions(trajectory_angle=0.0)).velocity
    np.testing.assert_allclose(v, pulse_velocity(T) + 9.80665 * TF * T, rtol=1e-9)


def test_load_drag_alone_gives_the_quadratic_drag_solution():
    zero = fit_force(np.linspace(0, 1, 30), np.zeros(30), 2)
    cda = 0.8
    c = conditions(trajectory="fixed", load_drag_area=cda)
    v = impulse_velocity(T, zero, c).velocity
    k = 1.2 * cda / (2 * M)
    np.testing.assert_allclose(v, VS / (1 + k * VS * TF * T), rtol=1e-9)


def test_gravity_switch(fit):
    c = conditions(trajectory_angle=0.0)
    v = impulse_velocity(T, fit, c, options=ModelOptions(gravity=False)).velocity
    np.testing.assert_allclose(v, pulse_velocity(T), rtol=1e-9)


def test_horizontal_field_drop_bends_down_and_gains_speed():
    zero = fit_force(np.linspace(0, 1, 30), np.zeros(30), 2)
    c = conditions(filling_time=4.0)  # a long fill, free trajectory from horizontal
    vel = impulse_velocity(T, zero, c)
    # free fall from horizontal at v_s: |v| = sqrt(v_s^2 + (g t)^2), theta = atan(v_s/(g t))
    t = 4.0 * T
    np.testing.assert_allclose(vel.velocity, np.hypot(VS, 9.80665 * t), rtol=1e-9)
    np.testing.assert_allclose(vel.trajectory_angle, np.arctan2(VS, 9.80665 * t), rtol=1e-9)
    assert math.degrees(vel.trajectory_angle[-1]) == pytest.approx(
        60.7346, abs=1e-4
    )  # atan(70/39.2)


def test_a_load_stopped_by_the_force_names_the_impulse_and_the_momentum(fit):
    # impulse of the pulse to t_f: F0 t_f / 2 = 2000 N s against m_l v_s = 1400 N s
    with pytest.raises(ExtractionError) as info:
        impulse_velocity(T, fit, conditions(suspended_mass=20.0), method="load_equation")
    message = str(info.value)
    assert "falls to zero" in message
    assert "impulse of the force to t_f: 2000 N s" in message
    assert "m_l v_s: 1400 N s" in message


def _spied_calls(monkeypatch, records):
    """The load-equation calls (arguments and result) of the records' paper steps,
    the reefed stages' open-canopy tails among them."""
    import parashock as ps
    from parashock.extraction import staged, steps

    calls = []

    def spy(*args, **kwargs):
        vel = impulse_velocity(*args, **kwargs)
        calls.append((args, kwargs, vel))
        return vel

    monkeypatch.setattr(steps, "impulse_velocity", spy)
    monkeypatch.setattr(staged, "impulse_velocity", spy)
    for record in records:
        ps.extract(record, method="paper")
    return calls


def _reference(call, **kwargs):
    (T, force_fit, c), given, _ = call
    return reference_load_velocity(
        T,
        force_fit,
        c,
        filling_time=given["filling_time"],
        area=given["area"],
        options=given["options"],
        **kwargs,
    )


def test_load_equation_on_realistic_records_equals_solve_ivp(monkeypatch):
    # the velocity of real-shaped records (force fits of degree up to ~20, measured
    # area functions, long horizontal fills, a reefed test's stages and their
    # open-canopy tails past T = 1): the fixed RK4 steps against DOP853 at rtol
    # 1e-13, within 1e-9 relative in v and 1e-9 rad in theta (1.3e-10 measured)
    import parashock as ps
    from parashock.data import find_dataset

    records = ps.read_dataset(find_dataset("usaf-realistic")).records[::6]
    records += ps.read_dataset(find_dataset("usaf-synthetic")).records[::9]
    reefed = ps.read_dataset(find_dataset("usaf-reefed")).records[3:4]  # two stages
    calls = _spied_calls(monkeypatch, records + reefed)
    assert len(calls) > len(records) + 2  # a reefed record: its stages and tails
    free = past_fill = 0
    for call in calls:
        (T, _, c), _, vel = call
        free += c.trajectory == "free"
        past_fill += T[-1] > 1 or call[1]["area"][0](0.5) == 1.0
        ref = _reference(call)
        np.testing.assert_allclose(vel.velocity, ref.velocity, rtol=1e-9, atol=0)
        np.testing.assert_allclose(
            vel.trajectory_angle, ref.trajectory_angle, rtol=0, atol=1e-9
        )
    assert free >= 5  # the trajectory-angle equation is exercised
    assert past_fill >= 1  # and the open canopy's (a = 1)


def test_load_equation_error_falls_as_the_fourth_power_of_the_step(monkeypatch):
    # RK4's order: at steps of 1/256 and 1/512 (large enough for the error to stand
    # well above the reference's 1e-13; on a grid of 0.01 they take 3 and 6 steps an
    # interval) halving the step divides the error by 2^4 = 16, within the 10-24 a
    # smooth problem's higher terms leave (15.9 measured)
    import parashock as ps
    from parashock.data import find_dataset

    record = ps.read_dataset(find_dataset("usaf-synthetic")).records[0]
    call = _spied_calls(monkeypatch, [record])[0]
    (T, force_fit, c), given, _ = call
    ref = _reference(call).velocity
    errors = []
    for step in (1 / 256, 1 / 512):
        v = impulse_velocity(T, force_fit, c, **given, step=step).velocity
        errors.append(np.max(np.abs(v / ref - 1)))
    assert errors[1] > 1e-9
    assert 10 < errors[0] / errors[1] < 24, errors


def test_load_equation_refuses_a_bad_grid_or_step(fit):
    with pytest.raises(OptionsError, match="increasing from 0"):
        impulse_velocity(np.linspace(0.5, 1, 6), fit, conditions())
    for step in (0.0, -1e-3, math.nan, math.inf):
        with pytest.raises(OptionsError, match="step"):
            impulse_velocity(T, fit, conditions(), step=step)
    with pytest.warns(DeprecationWarning, match="rtol is ignored"):
        impulse_velocity(T, fit, conditions(), rtol=1e-11)
