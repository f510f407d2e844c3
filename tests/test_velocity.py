"""Velocity from the impulse (Eq. 7) and from the load's equation of motion."""

import math

import numpy as np
import pytest

from parashock.conditions import Conditions
from parashock.exceptions import ExtractionError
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


def test_load_equation_on_realistic_records_equals_solve_ivp(monkeypatch):
    # the velocity of real-shaped records (force fits of degree up to ~20, measured
    # area functions, long horizontal fills): the fixed RK4 steps against DOP853 at
    # rtol 1e-13, within 1e-9 relative in v and 1e-9 rad in theta
    import parashock as ps
    from parashock.data import find_dataset
    from parashock.extraction import steps

    calls = []

    def spy(*args, **kwargs):
        vel = impulse_velocity(*args, **kwargs)
        calls.append((args, kwargs, vel))
        return vel

    monkeypatch.setattr(steps, "impulse_velocity", spy)
    records = ps.read_dataset(find_dataset("usaf-realistic")).records
    synthetic = ps.read_dataset(find_dataset("usaf-synthetic")).records
    for record in records[::6] + synthetic[::9]:
        ps.extract(record, method="paper")
    assert len(calls) == len(records[::6]) + len(synthetic[::9])
    free = 0
    for (T, force_fit, c), kwargs, vel in calls:
        free += c.trajectory == "free"
        tf = kwargs["filling_time"]
        ref = reference_load_velocity(
            T, force_fit, c, filling_time=tf, area=kwargs["area"], options=kwargs["options"]
        )
        v, theta = ref.velocity, ref.trajectory_angle
        np.testing.assert_allclose(vel.velocity, v, rtol=1e-9, atol=0)
        np.testing.assert_allclose(vel.trajectory_angle, theta, rtol=0, atol=1e-9)
    assert free >= 5  # the trajectory-angle equation is exercised
