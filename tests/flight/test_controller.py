"""The SE(3) controller and the mixer."""

from __future__ import annotations

import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.flight.airframe import HUMMINGBIRD, OS4
from uavnav.flight.controller import ControllerGains, SE3Controller, mix
from uavnav.flight.quadrotor import allocation_matrix, hover_state
from uavnav.flight.references import Hover


def test_mixer_inverts_the_allocation_matrix():
    rng = np.random.default_rng(1)
    a = np.asarray(allocation_matrix(OS4))
    for _ in range(10):
        squared = rng.uniform(150.0**2, 300.0**2, size=4)
        wrench = a @ squared
        omega = np.asarray(mix(wrench[0], wrench[1:], OS4))
        np.testing.assert_allclose(omega**2, squared, rtol=1e-10)
    np.testing.assert_allclose(
        np.asarray(mix(0.65 * 9.81, np.zeros(3), OS4)), OS4.hover_rotor_speed
    )


def test_mixer_saturates_each_rotor():
    omega = np.asarray(mix(100.0, np.array([0.0, 0.0, 0.0]), OS4))
    np.testing.assert_allclose(omega, OS4.rotor_speed_max)
    omega = np.asarray(mix(1.0, np.array([5.0, 0.0, 0.0]), OS4))
    assert omega[1] == 0.0 and omega[3] == OS4.rotor_speed_max


def test_hover_command_is_the_hand_worked_rotor_speed():
    ctrl = SE3Controller(HUMMINGBIRD)
    flat = Hover(position=(0.0, 0.0, 0.0)).flat(0.0)
    command = ctrl.update(0.0, hover_state(HUMMINGBIRD), flat)
    # sqrt(0.5 * 9.81 / (4 * 5.57e-6)) = sqrt(220152.6) = 469.2042 rad/s on every rotor
    np.testing.assert_allclose(command.rotor_speeds, 469.2042, atol=1e-4)
    assert float(command.thrust) == pytest.approx(0.5 * 9.81, rel=1e-12)


def test_errors_are_opposed():
    ctrl = SE3Controller(OS4)
    flat = Hover(position=(0.0, 0.0, 1.0)).flat(0.0)
    low = hover_state(OS4, (0.0, 0.0, 0.9))
    assert float(ctrl.update(0.0, low, flat).thrust) > 0.65 * 9.81
    # Displaced to +y: roll positive (body z leans toward −y needs a positive roll), so the
    # commanded roll moment is positive; displaced to +x: pitch moment negative.
    right = hover_state(OS4, (0.0, 0.1, 1.0))
    assert float(ctrl.update(0.0, right, flat).moment[0]) > 0
    ahead = hover_state(OS4, (0.1, 0.0, 1.0))
    assert float(ctrl.update(0.0, ahead, flat).moment[1]) < 0
    # A yaw error of +0.1 rad gives a negative yaw moment.
    yawed = hover_state(OS4, (0.0, 0.0, 1.0))._replace(
        attitude=np.array([0.0, 0.0, np.sin(0.05), np.cos(0.05)])
    )
    assert float(ctrl.update(0.0, yawed, flat).moment[2]) < 0


def test_feedback_acceleration_is_capped():
    ctrl = SE3Controller(OS4)
    flat = Hover(position=(0.0, 0.0, 11.0)).flat(0.0)
    # 10 m below: k_x·10 = 360 m/s² of feedback, capped to 15: thrust = m (g + 15) = 16.1265 N.
    command = ctrl.update(0.0, hover_state(OS4, (0.0, 0.0, 1.0)), flat)
    assert float(command.thrust) == pytest.approx(0.65 * (9.81 + 15.0), rel=1e-12)


def test_gains_are_validated():
    with pytest.raises(ConfigError, match=r"gains\.position"):
        ControllerGains(position=(1.0, -1.0, 1.0))
    with pytest.raises(ConfigError, match=r"gains\.rate"):
        ControllerGains(rate=(1.0, 1.0))
    with pytest.raises(ConfigError, match="max_feedback_acceleration"):
        ControllerGains(max_feedback_acceleration=0.0)
