"""Disturbed flights: today's flight bit for bit without disturbance, wind through drag, model
error, seeded gusts, integral action, and the refusals of bad disturbance settings."""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.config import load_config
from uavnav.errors import ConfigError
from uavnav.flight.airframe import HUMMINGBIRD
from uavnav.flight.controller import ControllerGains, se3_command
from uavnav.flight.disturbance import DisturbanceConfig, draw_sequence, ou_gust
from uavnav.flight.mission import FlightConfig
from uavnav.flight.quadrotor import QuadState, step
from uavnav.flight.references import Hover, SmoothStep
from uavnav.flight.simulate import reference_state, simulate, simulate_trials
from uavnav.trajectory.flat import FlatOutput

PD_ONLY = ControllerGains(integral=(0.0, 0.0, 0.0), observer_bandwidth=0.0)
INTEGRAL = ControllerGains(integral=(36.0, 36.0, 36.0), observer_bandwidth=0.0)
HOLDERS = pytest.mark.parametrize(
    "holder", [ControllerGains(), INTEGRAL], ids=["observer", "integral"]
)
STEP = SmoothStep(start=(0.0, 0.0, 1.0), end=(1.0, 0.0, 1.0), duration=2.5)


@partial(jax.jit, static_argnames=("substeps",))
def _todays_loop(initial, flats, airframe, gains, dt, substeps):
    """The closed loop as it was before disturbances: SE(3) without integral, drag-free model."""
    h = dt / substeps

    def control_period(state, flat):
        command = se3_command(state, flat, airframe, gains).rotor_speeds
        state = jax.lax.fori_loop(0, substeps, lambda _, s: step(s, command, h, airframe), state)
        return state, state

    return jax.lax.scan(control_period, initial, flats)[1]


@pytest.mark.slow
def test_zero_disturbance_reproduces_todays_flight_bit_for_bit():
    result = simulate(STEP, HUMMINGBIRD, PD_ONLY, disturbance=DisturbanceConfig(seed=7))
    n = len(result.commands)
    flats = FlatOutput(*(jnp.asarray(x[:n]) for x in STEP.flat(result.times)))
    start = QuadState(*(jnp.asarray(x) for x in reference_state(STEP, HUMMINGBIRD)))
    states = _todays_loop(start, flats, HUMMINGBIRD, PD_ONLY, jnp.asarray(0.01), 1)
    assert np.array_equal(result.states.position[1:], np.asarray(states.position))
    assert np.array_equal(result.states.attitude[1:], np.asarray(states.attitude))
    assert result.vehicle is None and result.wind is None
    assert not DisturbanceConfig(seed=7).active


def _hover_offset(gains: ControllerGains, disturbance: DisturbanceConfig, duration: float):
    hover = Hover(position=(0.0, 0.0, 1.0), duration=duration)
    result = simulate(hover, HUMMINGBIRD, gains, disturbance=disturbance)
    return result.states.position[-1] - np.array([0.0, 0.0, 1.0])


@pytest.mark.slow
@HOLDERS
def test_steady_wind_on_a_hover_blows_it_downwind_unless_held(holder):
    wind = DisturbanceConfig(wind=3.0, wind_direction_deg=90.0, drag=True)  # toward +y
    offset = _hover_offset(PD_ONLY, wind, 8.0)
    # Level hover, air at −3 m/s along body y: rotor drag 4·Ω_h·k_d·3 plus frame drag c_Dy·3²,
    # balanced by k_x·m·e (small tilt): e ≈ (4 Ω_h k_d w + c_D w²) / (m k_x) ≈ 3.97 cm.
    f = HUMMINGBIRD
    push = 4 * f.hover_rotor_speed * f.rotor_drag * 3.0 + f.parasitic_drag_y * 9.0
    expected = push / (f.mass * PD_ONLY.position[1])
    assert offset[1] == pytest.approx(expected, rel=0.05)
    assert abs(offset[0]) < 1e-3
    held = _hover_offset(holder, wind, 15.0)
    assert np.linalg.norm(held) < 2e-3


@HOLDERS
def test_mass_error_sags_by_the_hand_worked_offset_and_is_held(holder):
    heavier = DisturbanceConfig(mass_error=0.2)
    offset = _hover_offset(PD_ONLY, heavier, 6.0)
    # thrust m(g − k_x e_z) must carry 1.2 m g: e_z = −0.2 g / k_x = −5.45 cm.
    assert offset[2] == pytest.approx(-0.2 * 9.81 / 36.0, rel=1e-4)
    assert np.allclose(offset[:2], 0.0, atol=1e-9)
    assert abs(_hover_offset(holder, heavier, 15.0)[2]) < 1e-3
    result = simulate(Hover(duration=0.1), HUMMINGBIRD, disturbance=heavier)
    assert result.vehicle.mass == pytest.approx(0.6) and result.airframe.mass == 0.5


def test_inertia_and_motor_errors_reach_the_vehicle_not_the_controller():
    d = DisturbanceConfig(inertia_error=-0.5, motor_time_constant=0.02)
    result = simulate(STEP, HUMMINGBIRD, disturbance=d)
    assert result.vehicle.inertia_x == pytest.approx(0.5 * HUMMINGBIRD.inertia_x)
    assert result.vehicle.motor_time_constant == 0.02
    assert result.airframe == HUMMINGBIRD
    exact = simulate(STEP, HUMMINGBIRD)
    assert not np.array_equal(result.states.position, exact.states.position)


def test_gusts_are_seeded_and_have_the_intensity_as_standard_deviation():
    d = DisturbanceConfig(gust=1.5, gust_time_constant=0.05, drag=True, seed=3)
    a, b = draw_sequence(d, 1000, 0.01), draw_sequence(d, 1000, 0.01)
    assert np.array_equal(a.wind, b.wind)
    assert not np.array_equal(a.wind, draw_sequence(d, 1000, 0.01, seed=4).wind)
    with jax.enable_x64(True):
        long = np.asarray(ou_gust(jax.random.PRNGKey(0), 200_000, 0.01, 1.5, 0.05))
    # ~20 000 independent samples per axis (n·dt / 2τ): the variance within 5 % of σ²
    np.testing.assert_allclose(long.var(axis=0), 1.5**2, rtol=0.05)
    np.testing.assert_allclose(long.mean(axis=0), 0.0, atol=0.1)
    lag1 = np.mean(long[1:] * long[:-1], axis=0) / long.var(axis=0)
    np.testing.assert_allclose(lag1, math.exp(-0.01 / 0.05), atol=0.02)


@pytest.mark.slow
def test_gusted_flights_are_reproducible_and_trials_equal_single_flights():
    d = DisturbanceConfig(wind=2.0, gust=1.0, drag=True, mass_error=0.1, position_noise=1e-3)
    trials = simulate_trials(STEP, HUMMINGBIRD, [5, 6], disturbance=d)
    again = simulate(STEP, HUMMINGBIRD, disturbance=DisturbanceConfig(**{**vars(d), "seed": 6}))
    np.testing.assert_allclose(trials[1].states.position, again.states.position, atol=1e-12)
    assert not np.allclose(trials[0].states.position, trials[1].states.position)
    repeat = simulate_trials(STEP, HUMMINGBIRD, [5, 6], disturbance=d)
    assert np.array_equal(trials[0].states.position, repeat[0].states.position)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("disturbance.wind=-1", "disturbance.wind"),
        ("disturbance.gust=-0.5", "disturbance.gust"),
        ("disturbance.mass_error=-1", "disturbance.mass_error"),
        ("disturbance.inertia_error=-1.5", "disturbance.inertia_error"),
        ("disturbance.position_noise=-1", "disturbance.position_noise"),
        ("disturbance.gust_time_constant=0", "disturbance.gust_time_constant"),
        ("disturbance.windy=3", "disturbance.windy"),
        ("disturbance.wind=3", "set disturbance.drag=true"),
        ("disturbance.drag=true", "has none"),  # the default airframe, os4, has no coefficients
    ],
)
def test_bad_disturbances_are_refused_naming_the_key(override, key):
    with pytest.raises(ConfigError, match=key):
        load_config(FlightConfig, overrides=[override])


def test_observer_estimates_the_weight_the_model_lacks():
    """Hovering 20 % heavier, the unmodelled acceleration is −0.2·g/1.2 at the nominal thrust;
    once held, the observer's estimate d̂ makes the nominal thrust m(g − d̂) carry 1.2·m·g."""
    result = simulate(
        Hover(duration=6.0), HUMMINGBIRD, disturbance=DisturbanceConfig(mass_error=0.2)
    )
    thrust = HUMMINGBIRD.thrust_factor * np.sum(result.commands[-1] ** 2)
    assert thrust == pytest.approx(1.2 * 0.5 * 9.81, rel=1e-4)


def test_gains_of_the_integral_are_validated():
    with pytest.raises(ConfigError, match=r"gains\.integral"):
        ControllerGains(integral=(1.0, -1.0, 0.0))
    with pytest.raises(ConfigError, match=r"gains\.integral_error_band"):
        ControllerGains(integral_error_band=0.0)
    with pytest.raises(ConfigError, match=r"gains\.observer_bandwidth"):
        ControllerGains(observer_bandwidth=-1.0)
