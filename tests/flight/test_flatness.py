"""Flatness: hover and circle by hand; body rates and angular accelerations by finite diff."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.flight.airframe import OS4
from uavnav.flight.flatness import FlightLimits, feasibility, flat_to_state
from uavnav.flight.references import Circle, Hover
from uavnav.trajectory.flat import FlatOutput


def _wiggle(t: np.ndarray) -> FlatOutput:
    """An arbitrary smooth flat output with closed-form derivatives, yaw moving too."""
    a = np.array([1.0, 2.0, 3.0])
    amp = np.array([0.8, 0.5, 0.3])
    ph = a * t[..., None]
    derivs = [
        amp * np.sin(ph),
        amp * a * np.cos(ph),
        -amp * a**2 * np.sin(ph),
        -amp * a**3 * np.cos(ph),
        amp * a**4 * np.sin(ph),
    ]
    yaw = 0.7 * np.sin(1.5 * t) + 0.2
    return FlatOutput(
        *derivs,
        yaw=yaw,
        yaw_rate=1.05 * np.cos(1.5 * t),
        yaw_acceleration=-1.575 * np.sin(1.5 * t),
    )


def test_hover_needs_weight_and_no_rotation():
    fs = flat_to_state(Hover(yaw=0.3).flat(np.array([0.0, 1.0])), OS4)
    np.testing.assert_allclose(np.asarray(fs.thrust), 0.65 * 9.81)
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(
        np.asarray(fs.rotation[0]), [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15
    )
    np.testing.assert_allclose(np.asarray(fs.body_rates), 0.0, atol=1e-15)


def test_circle_tilt_and_thrust_by_hand():
    v, radius = 1.5, 2.0
    fs = flat_to_state(Circle(radius=radius, speed=v).flat(np.linspace(0, 5, 7)), OS4)
    tilt = np.degrees(np.arccos(np.asarray(fs.rotation[..., 2, 2])))
    np.testing.assert_allclose(tilt, np.degrees(math.atan(v**2 / (radius * 9.81))), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(fs.thrust), 0.65 * math.hypot(9.81, v**2 / radius))
    # The thrust axis sweeps a cone at the turn rate v/R: |(p, q)| = (v/R) sin(tilt).
    rates = np.asarray(fs.body_rates)
    cone = v / radius * math.sin(math.atan(v**2 / (radius * 9.81)))
    np.testing.assert_allclose(np.hypot(rates[:, 0], rates[:, 1]), cone, rtol=1e-12)


def test_body_rates_and_angular_accelerations_match_finite_differences():
    t = np.linspace(0.1, 3.0, 9)
    h = 1e-5
    fs = flat_to_state(_wiggle(t), OS4)
    plus = flat_to_state(_wiggle(t + h), OS4)
    minus = flat_to_state(_wiggle(t - h), OS4)
    r, rp, rm = (np.asarray(x.rotation) for x in (fs, plus, minus))
    r_dot = (rp - rm) / (2 * h)
    skew = np.einsum("nji,njk->nik", r, r_dot)  # Rᵀ Ṙ = ω̂ (body frame)
    omega_fd = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=-1)
    np.testing.assert_allclose(np.asarray(fs.body_rates), omega_fd, atol=1e-7)
    alpha_fd = (np.asarray(plus.body_rates) - np.asarray(minus.body_rates)) / (2 * h)
    np.testing.assert_allclose(np.asarray(fs.angular_acceleration), alpha_fd, atol=1e-6)
    thrust_fd = (np.asarray(plus.thrust) - np.asarray(minus.thrust)) / (2 * h)
    jerk_along_zb = np.einsum("ni,ni->n", _wiggle(t).jerk, r[:, :, 2])
    np.testing.assert_allclose(thrust_fd, OS4.mass * jerk_along_zb, atol=1e-7)


def test_feasibility_names_the_active_bound():
    v, radius = 2.0, 1.0
    tilt = math.degrees(math.atan(v**2 / (radius * 9.81)))  # 22.18°
    circle = Circle(radius=radius, speed=v, duration=3.0)
    tight = feasibility(circle, OS4, FlightLimits(max_tilt_deg=20.0, max_body_rate=50.0))
    assert not tight and tight.active_limit == "tilt"
    assert tight.peak_tilt_deg == pytest.approx(tilt, rel=1e-9)
    assert tight.ratio == pytest.approx(tilt / 20.0, rel=1e-9)
    loose = feasibility(circle, OS4, FlightLimits(max_tilt_deg=30.0, max_body_rate=50.0))
    assert loose.feasible and loose.active_limit == "tilt"
    assert loose.peak_thrust_n == pytest.approx(0.65 * math.hypot(9.81, v**2 / radius))
    assert loose.thrust_limit_n == pytest.approx(0.8 * 4 * 3.13e-5 * 450.0**2)
    # The thrust axis sweeps a cone at the turn rate v/R = 2 rad/s: |(p, q)| = 2 sin(tilt).
    cone = 2.0 * math.sin(math.radians(tilt))
    rate = feasibility(circle, OS4, FlightLimits(max_tilt_deg=80.0, max_body_rate=0.5))
    assert rate.active_limit == "body_rate" and rate.peak_body_rate >= cone - 1e-12


def test_limits_are_validated():
    with pytest.raises(ConfigError, match="max_tilt_deg"):
        FlightLimits(max_tilt_deg=95.0)
    with pytest.raises(ConfigError, match="thrust_margin"):
        FlightLimits(thrust_margin=0.0)


class _YawWiggle:
    """Hover at (0, 0, 1) while the heading swings as ψ(t) = sin(6t) (rad)."""

    duration = 2.0

    def flat(self, t):
        t = np.asarray(t, dtype=float)
        hover = Hover(position=(0.0, 0.0, 1.0)).flat(t)
        return hover._replace(
            yaw=np.sin(6 * t), yaw_rate=6 * np.cos(6 * t), yaw_acceleration=-36 * np.sin(6 * t)
        )


def test_rotor_saturation_is_checked_per_rotor_by_hand():
    hover = feasibility(Hover(duration=1.0), OS4)
    # each rotor carries m g / 4 out of b Ω_max²
    fraction = 0.65 * 9.81 / 4 / (3.13e-5 * 450.0**2)
    assert hover.peak_rotor_thrust_fraction == pytest.approx(fraction, rel=1e-9)
    assert hover.feasible
    # Yaw acceleration up to 36 rad/s² asks M_z = I_z·36 from the d-weighted rotor pairs: one pair
    # at Ω² = m g / (4b) + I_z·36 / (4d), 1.02 of Ω_max², while the total thrust is only m g.
    wiggle = feasibility(_YawWiggle(), OS4, FlightLimits(max_body_rate=50.0))
    expected = (0.65 * 9.81 / (4 * 3.13e-5) + 1.3e-2 * 36 / (4 * 7.5e-7)) / 450.0**2
    assert not wiggle and wiggle.active_limit == "rotor"
    assert wiggle.peak_rotor_thrust_fraction == pytest.approx(expected, rel=1e-4)
    assert wiggle.peak_thrust_n == pytest.approx(0.65 * 9.81)
    # its peak is where |ψ̈| is largest: t = (π/2 + kπ)/6, the first at 0.262 s
    assert min(abs(wiggle.peak_time_s - (math.pi / 2 + k * math.pi) / 6) for k in range(4)) < 6e-3
    assert wiggle.peak_rotor in (1, 2, 3, 4) and wiggle.peak_segment is None
