"""What disturbs a flight: wind and gusts, drag, a vehicle that is not the controller's model,
sensor noise. All off by default (a default flight is the paper's: the vehicle is the model).

- **Steady wind** ``wind`` m/s, horizontal, blowing *toward* ``wind_direction_deg`` (counter-
  clockwise from world +x, the grid's row axis).
- **Gusts**: an Ornstein–Uhlenbeck process per world axis (the first-order Gauss–Markov form of
  the Dryden longitudinal spectrum), stationary with standard deviation ``gust`` m/s and
  correlation time ``gust_time_constant`` s, discretised exactly at the control period:
  w_{k+1} = a w_k + σ √(1 − a²) ξ_k with a = exp(−dt/τ) and ξ_k ~ N(0, 1); the first sample is
  drawn from the stationary law, so every sample has variance σ².
- Wind and gusts move the *air*; they act on the vehicle only through the aerodynamic forces of
  :mod:`uavnav.flight.quadrotor`, switched on with ``drag`` (RotorPy's model and coefficients).
- **Model error**: the flown vehicle has mass m(1 + ``mass_error``) and inertia
  J(1 + ``inertia_error``); the controller keeps the nominal airframe.
- **Sensor noise**: white Gaussian noise on the position and velocity the controller sees.

The random draws come from one ``jax.random`` key per flight (``seed``), split once into one key
for the gusts and one for each sensor: same seed, same bits.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError
from uavnav.flight.airframe import Airframe


@dataclass(frozen=True)
class DisturbanceConfig:
    """Disturbances of a simulated flight; every one is off by default."""

    wind: float = 0.0
    """Steady horizontal wind speed (m/s); acts through drag."""
    wind_direction_deg: float = 0.0
    """Direction the steady wind blows toward, counter-clockwise from world +x (degrees)."""
    gust: float = 0.0
    """Turbulence intensity: standard deviation of the Ornstein–Uhlenbeck gust on each world axis
    (m/s); acts through drag."""
    gust_time_constant: float = 2.0
    """Correlation time τ of the gusts (s); assumed: RotorPy's Dryden vertical scale at 2 m
    altitude (L_w = 2 m) at 1 m/s."""
    seed: int = 0
    """Seed of the gusts and sensor noise (``--trials N`` flies seeds seed … seed+N−1)."""
    drag: bool = False
    """Rotor drag, induced inflow, translational lift and frame drag on the vehicle (RotorPy's
    model with the airframe's coefficients; the airframe must have them)."""
    mass_error: float = 0.0
    """Flown mass = model mass × (1 + mass_error); the controller keeps the model's."""
    inertia_error: float = 0.0
    """Flown inertia = model inertia × (1 + inertia_error), all three axes."""
    position_noise: float = 0.0
    """Standard deviation of the white noise on the position the controller sees (m)."""
    velocity_noise: float = 0.0
    """Standard deviation of the white noise on the velocity the controller sees (m/s)."""
    motor_time_constant: float | None = None
    """Motor time constant of the flown vehicle (s); None keeps the airframe's."""

    def __post_init__(self) -> None:
        for name in ("wind", "gust", "position_noise", "velocity_noise"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"disturbance.{name} must be a number ≥ 0, got {value!r}")
        if not (math.isfinite(self.gust_time_constant) and self.gust_time_constant > 0):
            raise ConfigError(
                "disturbance.gust_time_constant must be a positive number of seconds, got "
                f"{self.gust_time_constant!r}"
            )
        if not math.isfinite(self.wind_direction_deg):
            raise ConfigError(
                f"disturbance.wind_direction_deg must be a finite angle, got "
                f"{self.wind_direction_deg!r}"
            )
        for name in ("mass_error", "inertia_error"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > -1):
                raise ConfigError(
                    f"disturbance.{name} must be a fraction > −1 (the flown value is the model's "
                    f"× (1 + {name})), got {value!r}"
                )
        tau = self.motor_time_constant
        if tau is not None and not (math.isfinite(tau) and tau >= 0):
            raise ConfigError(
                f"disturbance.motor_time_constant must be ≥ 0 seconds or null, got {tau!r}"
            )
        if self.seed < 0:
            raise ConfigError(f"disturbance.seed must be ≥ 0, got {self.seed}")
        if (self.wind > 0 or self.gust > 0) and not self.drag:
            raise ConfigError(
                "disturbance.wind and disturbance.gust act through drag: set disturbance.drag=true"
            )

    @property
    def active(self) -> bool:
        """Whether anything differs from the undisturbed flight."""
        return self != DisturbanceConfig(seed=self.seed)

    @property
    def random(self) -> bool:
        """Whether the flight depends on the seed (gusts or sensor noise)."""
        return self.gust > 0 or self.position_noise > 0 or self.velocity_noise > 0

    @property
    def steady_wind(self) -> np.ndarray:
        """(3,) the steady wind vector in the world frame (m/s)."""
        angle = math.radians(self.wind_direction_deg)
        return np.array([self.wind * math.cos(angle), self.wind * math.sin(angle), 0.0])


def flown_airframe(airframe: Airframe, disturbance: DisturbanceConfig) -> Airframe:
    """The vehicle that flies: the model's airframe with the mass, inertia and motor errors."""
    if disturbance.drag and not airframe.has_aerodynamics:
        raise ConfigError(
            f"disturbance.drag needs drag coefficients, and airframe {airframe.name!r} has none "
            "(fly airframe=hummingbird, RotorPy's)"
        )
    scale = 1.0 + disturbance.inertia_error
    changes = {
        "mass": airframe.mass * (1.0 + disturbance.mass_error),
        "inertia_x": airframe.inertia_x * scale,
        "inertia_y": airframe.inertia_y * scale,
        "inertia_z": airframe.inertia_z * scale,
    }
    if disturbance.motor_time_constant is not None:
        changes["motor_time_constant"] = disturbance.motor_time_constant
    try:
        return dataclasses.replace(airframe, **changes)
    except ConfigError as exc:
        raise ConfigError(
            f"disturbance.mass_error {disturbance.mass_error}: the flown vehicle is invalid ({exc})"
        ) from None


class DisturbanceSequence(NamedTuple):
    """Per control step k (held over [t_k, t_k+1)), with a leading (N,) time axis."""

    wind: jnp.ndarray
    """(N, 3) velocity of the air, world frame (m/s): steady wind + gust."""
    position_noise: jnp.ndarray
    """(N, 3) error added to the position the controller sees (m)."""
    velocity_noise: jnp.ndarray
    """(N, 3) error added to the velocity the controller sees (m/s)."""


def ou_gust(key: jax.Array, n: int, dt: float, intensity: float, tau: float) -> np.ndarray:
    """(n, 3) stationary Ornstein–Uhlenbeck samples at spacing ``dt`` (s), std ``intensity``:
    w_0 = σ ξ_0, w_k = a w_{k−1} + σ √(1 − a²) ξ_k, the recursion run as a first-order filter."""
    from scipy.signal import lfilter

    a = math.exp(-dt / tau)
    xi = np.asarray(jax.random.normal(key, (n, 3), dtype=jnp.float64))
    first = intensity * xi[0]
    kick = intensity * math.sqrt(1.0 - a * a)
    rest, _ = lfilter([kick], [1.0, -a], xi[1:], axis=0, zi=(a * first)[None, :])
    return np.concatenate([first[None], rest])


def draw_sequence(
    disturbance: DisturbanceConfig, n: int, dt: float, seed: int | None = None
) -> DisturbanceSequence:
    """The wind and sensor noise of ``n`` control steps for ``seed`` (default: the config's)."""
    with jax.enable_x64(True):
        key = jax.random.PRNGKey(disturbance.seed if seed is None else seed)
        gust_key, position_key, velocity_key = jax.random.split(key, 3)
        wind = jnp.broadcast_to(jnp.asarray(disturbance.steady_wind), (n, 3))
        if disturbance.gust > 0:
            wind = wind + ou_gust(gust_key, n, dt, disturbance.gust, disturbance.gust_time_constant)
        position = disturbance.position_noise * jax.random.normal(position_key, (n, 3))
        velocity = disturbance.velocity_noise * jax.random.normal(velocity_key, (n, 3))
        return DisturbanceSequence(
            *(np.asarray(x, dtype=np.float64) for x in (wind, position, velocity))
        )
