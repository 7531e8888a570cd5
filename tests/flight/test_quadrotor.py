"""The quadrotor model: hand-worked wrenches, free fall, gyroscopic term, motor lag, RotorPy."""

from __future__ import annotations

import copy

import jax
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.flight.airframe import HUMMINGBIRD, OS4, Airframe, airframe_by_name
from uavnav.flight.quadrotor import (
    Quadrotor,
    QuadState,
    allocation_matrix,
    hover_state,
    quaternion_from_matrix,
    rotation_matrix,
    rotor_wrench,
)


def _state(**changes: object) -> QuadState:
    return hover_state(OS4)._replace(**changes)


def test_hover_rotor_speed_is_hand_worked_os4_value():
    # sqrt(0.65 * 9.81 / (4 * 3.13e-5)) = sqrt(50930.5...) = 225.678 rad/s
    assert OS4.hover_rotor_speed == pytest.approx(225.678, abs=1e-3)
    thrust, torque = rotor_wrench(np.full(4, OS4.hover_rotor_speed), OS4)
    assert float(thrust) == pytest.approx(0.65 * 9.81, rel=1e-12)
    np.testing.assert_allclose(np.asarray(torque), 0.0, atol=1e-15)


def test_wrench_matches_the_papers_formulas_and_right_hand_rule():
    b, d, arm = OS4.thrust_factor, OS4.drag_factor, OS4.arm_length
    omega = np.array([200.0, 210.0, 220.0, 230.0])
    w2 = omega**2
    thrust, torque = rotor_wrench(omega, OS4)
    assert float(thrust) == pytest.approx(b * w2.sum())
    expected = [
        arm * b * (w2[3] - w2[1]),
        arm * b * (w2[2] - w2[0]),
        d * (w2[1] + w2[3] - w2[0] - w2[2]),
    ]
    np.testing.assert_allclose(np.asarray(torque), expected, rtol=1e-12)
    # Rotor 4 sits on +y: r × F = (0, l, 0) × (0, 0, F) = (l F, 0, 0), a positive roll torque.
    _, only4 = rotor_wrench(np.array([0.0, 0.0, 0.0, 100.0]), OS4)
    assert float(only4[0]) == pytest.approx(arm * b * 1e4) and float(only4[1]) == 0.0
    # Rotor 1 sits on +x: (l, 0, 0) × (0, 0, F) = (0, −l F, 0), a negative pitch torque.
    _, only1 = rotor_wrench(np.array([100.0, 0.0, 0.0, 0.0]), OS4)
    assert float(only1[1]) == pytest.approx(-arm * b * 1e4) and float(only1[0]) == 0.0


def test_free_fall_matches_half_g_t_squared():
    vehicle = Quadrotor(OS4)
    state = _state(position=np.array([0.0, 0.0, 10.0]), rotor_speeds=np.zeros(4))
    for _ in range(100):
        state = vehicle.step(state, np.zeros(4), 0.01)
    assert state.position[2] == pytest.approx(10.0 - 0.5 * 9.81 * 1.0**2, abs=1e-12)
    assert state.velocity[2] == pytest.approx(-9.81, abs=1e-12)
    np.testing.assert_allclose(state.position[:2], 0.0, atol=1e-15)


def test_gyroscopic_torque_sign_and_size_hand_worked():
    # Ω1 = Ω3 = 250, Ω2 = Ω4 = 200: Ω_r = 100 rad/s; roll/pitch torques cancel; pitching at
    # q = 1 rad/s gives ṗ = −Jr Ω_r q / Ix = −6e-5 * 100 * 1 / 7.5e-3 = −0.8 rad/s².
    omega = np.array([250.0, 200.0, 250.0, 200.0])
    state = _state(body_rates=np.array([0.0, 1.0, 0.0]), rotor_speeds=omega)
    h = 1e-6
    new = Quadrotor(OS4).step(state, omega, h)
    p_dot = new.body_rates[0] / h
    assert p_dot == pytest.approx(-0.8, rel=1e-5)
    # Rolling instead: q̇ = +Jr Ω_r p / Iy.
    state = _state(body_rates=np.array([1.0, 0.0, 0.0]), rotor_speeds=omega)
    new = Quadrotor(OS4).step(state, omega, h)
    assert new.body_rates[1] / h == pytest.approx(0.8, rel=1e-5)


def test_constant_yaw_rate_integrates_to_the_exact_rotation():
    r = 2.0
    state = _state(body_rates=np.array([0.0, 0.0, r]))
    vehicle = Quadrotor(OS4)
    omega = np.full(4, OS4.hover_rotor_speed)
    for _ in range(50):
        state = vehicle.step(state, omega, 0.01)
    angle = r * 0.5
    np.testing.assert_allclose(
        state.attitude, [0, 0, np.sin(angle / 2), np.cos(angle / 2)], atol=1e-9
    )


def test_motor_lag_is_the_exact_first_order_response():
    vehicle = Quadrotor(HUMMINGBIRD)
    state = hover_state(HUMMINGBIRD)
    command = np.array([600.0, 400.0, 2000.0, -5.0])
    new = vehicle.step(state, command, 0.01)
    held = np.clip(command, 0.0, 1500.0)
    expected = held + (state.rotor_speeds - held) * np.exp(-0.01 / 0.005)
    np.testing.assert_allclose(new.rotor_speeds, expected, rtol=1e-12)


def test_rotation_and_quaternion_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[3] >= 0 else -q
        with jax.enable_x64(True):
            m = np.asarray(rotation_matrix(q))
            back = np.asarray(quaternion_from_matrix(m))
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(back, q, atol=1e-12)
    # scalar-last: (0, 0, sin 45°, cos 45°) turns body x into world y.
    m = np.asarray(rotation_matrix(np.array([0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])))
    np.testing.assert_allclose(m @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-7)


def test_airframe_presets_and_validation():
    assert airframe_by_name("hummingbird") is HUMMINGBIRD
    assert HUMMINGBIRD.thrust_factor == 5.57e-6 and HUMMINGBIRD.drag_factor == 1.36e-7
    with pytest.raises(ConfigError, match="known airframes"):
        airframe_by_name("x500")
    with pytest.raises(ConfigError, match=r"airframe\.mass"):
        Airframe(mass=-1.0)
    with pytest.raises(ConfigError, match="cannot hover"):
        Airframe(rotor_speed_max=200.0)
    a = np.asarray(allocation_matrix(OS4))
    assert np.linalg.matrix_rank(a) == 4


@pytest.mark.parametrize(
    ("aero", "seed", "vdot_atol", "wdot_atol"),
    [
        pytest.param(False, 0, 1e-6, 1e-4, id="drag-free"),
        pytest.param(True, 1, 1e-5, 1e-3, id="aero-in-wind"),
    ],
)
def test_model_matches_rotorpy_multirotor_in_plus_configuration(
    aero: bool, seed: int, vdot_atol: float, wdot_atol: float
):
    """Equivalence with an independent implementation: RotorPy's Multirotor derivatives, given
    rotors placed and spun as in our '+' convention (no rotor inertia). Drag-free, and with
    RotorPy's aerodynamic wrench (aero=True: frame drag, rotor drag, induced inflow,
    translational lift) with its Hummingbird coefficients in wind."""
    pytest.importorskip("rotorpy")
    from rotorpy.vehicles.hummingbird_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    frame = HUMMINGBIRD
    arm = frame.arm_length
    params = copy.deepcopy(quad_params)
    params["rotor_pos"] = {
        "r1": np.array([arm, 0, 0]),
        "r2": np.array([0, -arm, 0]),
        "r3": np.array([-arm, 0, 0]),
        "r4": np.array([0, arm, 0]),
    }
    params["rotor_directions"] = np.array([-1, 1, -1, 1])
    vehicle = Multirotor(params, aero=aero)
    rng = np.random.default_rng(seed)
    h = 1e-7
    ours = Quadrotor(frame)
    for _ in range(3):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        omega = rng.uniform(300, 700, size=4)
        wind = rng.normal(scale=3.0, size=3) if aero else np.zeros(3)
        state = QuadState(rng.normal(size=3), rng.normal(size=3), q, rng.normal(size=3), omega)
        theirs = vehicle.statedot(
            {
                "x": state.position,
                "v": state.velocity,
                "q": q,
                "w": state.body_rates,
                "wind": wind,
                "rotor_speeds": omega,
            },
            {"cmd_motor_speeds": omega},
            h,
        )
        new = ours.step(state, omega, h, wind=wind if aero else None)
        np.testing.assert_allclose(
            (new.velocity - state.velocity) / h, theirs["vdot"], rtol=1e-5, atol=vdot_atol
        )
        np.testing.assert_allclose(
            (new.body_rates - state.body_rates) / h, theirs["wdot"], rtol=1e-5, atol=wdot_atol
        )
        if aero:  # and the drag is not negligible here: it moves the acceleration > 0.1 m/s²
            drag_free = ours.step(state, omega, h)
            assert np.linalg.norm((new.velocity - drag_free.velocity) / h) > 0.1


def test_drag_coefficients_are_rotorpys_and_validated():
    assert HUMMINGBIRD.has_aerodynamics and not OS4.has_aerodynamics
    assert (HUMMINGBIRD.rotor_drag, HUMMINGBIRD.induced_inflow) == (1.19e-4, 2.32e-4)
    with pytest.raises(ConfigError, match=r"airframe\.rotor_drag"):
        Airframe(rotor_drag=-1.0)
