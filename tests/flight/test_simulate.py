"""Closed-loop flights against analytic references, scan vs. loop, retraces, metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavnav.errors import ConfigError, TrajectoryError
from uavnav.flight.airframe import HUMMINGBIRD, OS4
from uavnav.flight.controller import ControllerGains, SE3Controller
from uavnav.flight.quadrotor import Quadrotor, QuadState, hover_state
from uavnav.flight.references import Circle, Hover, SmoothStep
from uavnav.flight.simulate import (
    FlightResult,
    _fly,
    flight_metrics,
    reference_state,
    simulate,
    tilt_deg,
)

STEP = SmoothStep(start=(0.0, 0.0, 1.0), end=(1.0, 0.0, 1.0), duration=2.5)


def _errors(result: FlightResult) -> np.ndarray:
    return np.linalg.norm(result.states.position - result.reference, axis=-1)


def test_hover_holds_position_with_thrust_equal_to_weight():
    result = simulate(Hover(position=(1.0, 2.0, 3.0), duration=2.0), OS4)
    np.testing.assert_allclose(
        result.states.position, np.tile([1.0, 2.0, 3.0], (201, 1)), atol=1e-14
    )
    # each rotor at sqrt(m g / (4 b)) = 225.678 rad/s, so b Σ Ω² = m g
    np.testing.assert_allclose(result.commands, math.sqrt(0.65 * 9.81 / (4 * 3.13e-5)), rtol=1e-12)
    assert flight_metrics(result)["peak_thrust_n"] == pytest.approx(0.65 * 9.81, rel=1e-12)


@pytest.mark.slow
def test_step_error_is_far_below_the_lag_without_feed_forward():
    t = np.linspace(0.0, STEP.duration, 2001)
    jerk = float(np.max(np.linalg.norm(STEP.flat(t).jerk, axis=-1)))
    gains = ControllerGains()
    # Without angular feed-forward the attitude lags by k_Ω/k_R seconds behind a tilt rate of
    # about jerk/g, an acceleration error jerk·k_Ω/k_R that the position loop turns into
    # about jerk·k_Ω/(k_R·k_x) of position error (quasi-static).
    lag_estimate = jerk * gains.rate[0] / (gains.attitude[0] * gains.position[0])
    no_ff = _errors(simulate(STEP, OS4, ControllerGains(feedforward=False))).max()
    assert 0.3 * lag_estimate < no_ff < 1.5 * lag_estimate
    # With it, only the zero-order hold of the command remains: below jerk·dt/(2 k_x).
    with_ff = _errors(simulate(STEP, OS4, gains)).max()
    assert with_ff < jerk * 0.01 / (2 * gains.position[0])
    assert with_ff < 0.01 * no_ff


def test_circle_tilt_is_atan_v2_over_rg_and_error_vanishes():
    v, radius = 1.0, 2.0
    circle = Circle(center=(0.0, 0.0, 1.0), radius=radius, speed=v, duration=5.0)
    on_ref = simulate(circle, OS4)
    expected = math.degrees(math.atan(v**2 / (radius * 9.81)))  # 2.918°
    np.testing.assert_allclose(tilt_deg(on_ref.states.attitude), expected, atol=1e-5)
    assert _errors(on_ref).max() < 1e-6
    # Started at rest on the circle's first point, the error of the PD law decays to a small
    # steady value within 3 s, and so does the default law with its disturbance observer.
    start = hover_state(OS4, circle.flat(0.0).position)
    pd_only = ControllerGains(integral=(0, 0, 0), observer_bandwidth=0.0)
    from_rest = simulate(circle, OS4, pd_only, initial_state=start)
    e = _errors(from_rest)
    assert e.max() > 0.05
    assert e[from_rest.times > 3.0].max() < 1e-4
    observed = _errors(simulate(circle, OS4, initial_state=start))
    assert observed[from_rest.times > 3.0].max() < 1e-3


def test_perturbed_start_converges_on_hummingbird():
    start = reference_state(STEP, HUMMINGBIRD)
    start = start._replace(position=start.position + np.array([0.3, -0.2, 0.1]))
    pd_only = ControllerGains(integral=(0, 0, 0), observer_bandwidth=0.0)
    result = simulate(STEP, HUMMINGBIRD, pd_only, initial_state=start, hold=2.5)
    e = _errors(result)
    assert e[0] == pytest.approx(math.sqrt(0.14))
    assert e[-1] < 1e-4
    # Neither the observer (default) nor the integral's anti-windup (error band, freeze at the
    # cap) lets the 0.37 m start wind them up: an excursion at most 10 % above the PD law's,
    # settled within 1 mm.
    integral = ControllerGains(integral=(36.0, 36.0, 36.0), observer_bandwidth=0.0)
    for gains in (ControllerGains(), integral):
        held = _errors(simulate(STEP, HUMMINGBIRD, gains, initial_state=start, hold=2.5))
        assert held.max() < 1.1 * e.max()
        assert held[-1] < 1e-3


def test_scan_matches_a_plain_loop_of_controller_and_vehicle():
    result = simulate(STEP, HUMMINGBIRD)
    vehicle, controller = Quadrotor(HUMMINGBIRD), SE3Controller(HUMMINGBIRD)
    state = QuadState(*(np.asarray(x) for x in reference_state(STEP, HUMMINGBIRD)))
    for k in range(60):
        command = controller.update(k * 0.01, state, STEP.flat(k * 0.01))
        np.testing.assert_allclose(command.rotor_speeds, result.commands[k], rtol=1e-10)
        state = vehicle.step(state, command.rotor_speeds, 0.01)
        np.testing.assert_allclose(state.position, result.states.position[k + 1], atol=1e-12)


def test_flights_of_similar_length_reuse_one_compiled_loop():
    simulate(Hover(duration=2.0), OS4)
    before = _fly._cache_size()
    simulate(Hover(duration=2.3), OS4)
    simulate(SmoothStep(duration=1.7), OS4)
    assert _fly._cache_size() == before


def test_metrics_of_a_hand_made_flight():
    times = np.array([0.0, 1.0, 2.0])
    flown = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 2.0]])
    reference = flown + np.array([[0.0, 0.0, 0.0], [0.0, 0.3, 0.4], [0.0, 0.0, 0.0]])
    level = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    level[1] = [math.sin(math.radians(10) / 2), 0.0, 0.0, math.cos(math.radians(10) / 2)]
    rotors = np.full((3, 4), 200.0)
    states = QuadState(flown, np.zeros((3, 3)), level, np.zeros((3, 3)), rotors)
    result = FlightResult(times, reference, states, rotors[:2], OS4)
    m = flight_metrics(result, cell_size=(1.0, 2.0, 0.5))
    assert m["rmse_m"] == pytest.approx(math.sqrt(0.25 / 3))
    assert m["max_error_m"] == pytest.approx(0.5)
    assert m["flown_length_m"] == pytest.approx(7.0)
    assert m["flown_length_cells"] == pytest.approx(math.hypot(3.0, 2.0) + 4.0)
    assert m["duration_s"] == 2.0
    assert m["peak_thrust_n"] == pytest.approx(3.13e-5 * 4 * 200.0**2)
    assert m["peak_tilt_deg"] == pytest.approx(10.0)


def test_bad_inputs_are_refused_before_flying():
    with pytest.raises(ConfigError, match="dt"):
        simulate(STEP, OS4, dt=0.0)
    with pytest.raises(ConfigError, match="substeps"):
        simulate(STEP, OS4, substeps=0)

    class Broken:
        duration = 1.0

        def flat(self, t):
            f = Hover().flat(t)
            return f._replace(position=f.position[..., :2])

    with pytest.raises(TrajectoryError, match="position"):
        simulate(Broken(), OS4)
