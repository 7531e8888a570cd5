"""The airframe: the physical parameters of a '+' quadrotor, checked, and the named presets.

:class:`Airframe` is a config record (``--set airframe=hummingbird``, ``--set
airframe.mass=0.7``) and a JAX pytree at the same time, so the dynamics of
:mod:`uavnav.flight.quadrotor` take it as an ordinary argument inside ``jit`` and a disturbed
flight can fly a perturbed copy of it (:mod:`uavnav.flight.disturbance`). The frame and rotor
conventions the parameters refer to are stated once, in :mod:`uavnav.flight.quadrotor`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import jax
import numpy as np

from uavnav.errors import ConfigError

#: Airframe fields of the aerodynamic model (all zero: no drag known).
AERO_COEFFICIENTS = (
    "parasitic_drag_x",
    "parasitic_drag_y",
    "parasitic_drag_z",
    "rotor_drag",
    "induced_inflow",
    "translational_lift",
)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating))


@dataclass(frozen=True)
class Airframe:
    """Physical parameters of a '+' quadrotor, in SI units. Defaults: the OS4 of Bouabdallah.

    Source of the defaults: S. Bouabdallah, "Design and control of quadrotors with application to
    autonomous flying", EPFL thesis 3727 (2007), OS4 parameter table, as used by the paper.
    """

    name: str = "os4"
    """Label used in configs and reports."""
    mass: float = 0.65
    """m (kg)."""
    arm_length: float = 0.23
    """l, rotor hub to centre of mass (m)."""
    inertia_x: float = 7.5e-3
    """Ix, roll moment of inertia (kg·m²)."""
    inertia_y: float = 7.5e-3
    """Iy, pitch moment of inertia (kg·m²)."""
    inertia_z: float = 1.3e-2
    """Iz, yaw moment of inertia (kg·m²)."""
    rotor_inertia: float = 6e-5
    """Jr, inertia of one rotor about its axis (kg·m²); drives the gyroscopic term."""
    thrust_factor: float = 3.13e-5
    """b, thrust of one rotor per squared speed (N·s²)."""
    drag_factor: float = 7.5e-7
    """d, reaction torque of one rotor per squared speed (N·m·s²)."""
    rotor_speed_min: float = 0.0
    """Lowest rotor speed (rad/s); assumed (the rotors may stop)."""
    rotor_speed_max: float = 450.0
    """Highest rotor speed (rad/s); assumed: about twice the hover speed (≈ 226 rad/s), i.e. a
    thrust-to-weight ratio near 4."""
    motor_time_constant: float = 0.0
    """τ_m, first-order lag of a rotor behind its command (s); 0 = instantaneous, as the paper's
    model treats rotor speeds as inputs (assumed)."""
    gravity: float = 9.81
    """g (m/s²)."""
    parasitic_drag_x: float = 0.0
    """c_Dx, frame drag along body x (N/(m/s)²); 0 = none known."""
    parasitic_drag_y: float = 0.0
    """c_Dy, frame drag along body y (N/(m/s)²)."""
    parasitic_drag_z: float = 0.0
    """c_Dz, frame drag along body z (N/(m/s)²)."""
    rotor_drag: float = 0.0
    """k_d, in-plane rotor drag (H force) per rotor speed and airspeed (N/(rad/s · m/s))."""
    induced_inflow: float = 0.0
    """k_z, axial (induced inflow) force per rotor speed and airspeed (N/(rad/s · m/s))."""
    translational_lift: float = 0.0
    """k_h, extra thrust per rotor per squared in-plane airspeed (N/(m/s)²)."""

    def __post_init__(self) -> None:
        if not all(_is_number(getattr(self, f.name)) for f in dataclasses.fields(self)[1:]):
            return  # rebuilt from traced leaves inside jit: already validated outside
        positive = (
            "mass",
            "arm_length",
            "inertia_x",
            "inertia_y",
            "inertia_z",
            "thrust_factor",
            "drag_factor",
            "rotor_speed_max",
            "gravity",
        )
        for name in positive:
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ConfigError(f"airframe.{name} must be a positive number, got {value!r}")
        for name in (
            "rotor_inertia",
            "rotor_speed_min",
            "motor_time_constant",
            *AERO_COEFFICIENTS,
        ):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ConfigError(f"airframe.{name} must be ≥ 0, got {value!r}")
        if self.rotor_speed_min >= self.rotor_speed_max:
            raise ConfigError(
                f"airframe.rotor_speed_min ({self.rotor_speed_min}) must be below "
                f"rotor_speed_max ({self.rotor_speed_max})"
            )
        if self.max_thrust <= self.mass * self.gravity:
            raise ConfigError(
                f"airframe {self.name!r} cannot hover: 4·b·Ω_max² = {self.max_thrust:.3g} N is "
                f"not above m·g = {self.mass * self.gravity:.3g} N"
            )

    @property
    def has_aerodynamics(self) -> bool:
        """Whether any drag coefficient is known (non-zero)."""
        return any(getattr(self, name) != 0 for name in AERO_COEFFICIENTS)

    @property
    def inertia(self) -> np.ndarray:
        """Diagonal of the body inertia (Ix, Iy, Iz) (kg·m²)."""
        return np.array([self.inertia_x, self.inertia_y, self.inertia_z])

    @property
    def max_thrust(self) -> float:
        """4·b·Ω_max² (N)."""
        return 4.0 * self.thrust_factor * self.rotor_speed_max**2

    @property
    def hover_rotor_speed(self) -> float:
        """Speed of each rotor at hover, sqrt(m·g / (4·b)) (rad/s)."""
        return float(np.sqrt(self.mass * self.gravity / (4.0 * self.thrust_factor)))


jax.tree_util.register_dataclass(
    Airframe,
    data_fields=[f.name for f in dataclasses.fields(Airframe) if f.name != "name"],
    meta_fields=["name"],
)

#: RotorPy's AscTec Hummingbird (rotorpy/vehicles/hummingbird_params.py, RotorPy 3.0.0), mapped
#: onto this model: k_eta → thrust factor b, k_m → drag factor d, its hub distance 0.17 m → arm
#: length l (RotorPy mounts the rotors in an 'x'; here they sit on the body axes, so roll/pitch
#: torque per rotor-thrust difference is l instead of l/√2), tau_m → motor time constant. RotorPy
#: models no rotor inertia, so Jr = 0. Its aerodynamic coefficients c_Dx, c_Dy, c_Dz, k_d, k_z and
#: k_h are taken as they are (same file; RotorPy cites the UNM thesis
#: digitalrepository.unm.edu/cgi/viewcontent.cgi?article=1189&context=ece_etds and IEEE 7991501,
#: and notes that it divided k_d and k_z by ten); they act only when a flight has drag on.
HUMMINGBIRD = Airframe(
    name="hummingbird",
    mass=0.500,
    arm_length=0.17,
    inertia_x=3.65e-3,
    inertia_y=3.68e-3,
    inertia_z=7.03e-3,
    rotor_inertia=0.0,
    thrust_factor=5.57e-6,
    drag_factor=1.36e-7,
    rotor_speed_min=0.0,
    rotor_speed_max=1500.0,
    motor_time_constant=0.005,
    gravity=9.81,
    parasitic_drag_x=0.5e-2,
    parasitic_drag_y=0.5e-2,
    parasitic_drag_z=1e-2,
    rotor_drag=1.19e-4,
    induced_inflow=2.32e-4,
    translational_lift=3.39e-3,
)

OS4 = Airframe()

AIRFRAMES: dict[str, Airframe] = {"os4": OS4, "hummingbird": HUMMINGBIRD}


def airframe_by_name(name: str) -> Airframe:
    """One of the presets in :data:`AIRFRAMES`; an unknown name lists the known ones."""
    if name not in AIRFRAMES:
        raise ConfigError(f"airframe {name!r} is unknown; known airframes: {sorted(AIRFRAMES)}")
    return AIRFRAMES[name]
