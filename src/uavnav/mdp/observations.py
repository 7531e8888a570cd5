"""What the network sees of a state, chosen by config.

- ``coords`` (the paper's): the cell's coordinates normalised to [−1, 1] per axis. Works on one
  map only: the network must memorise where the obstacles are.
- ``onehot``: one indicator per cell (R·C·A inputs); a tabular baseline in network form.
- ``patch``: the occupancy of the (2k+1)³ cells around the agent (cells off the grid count as
  occupied) plus the vector to the goal divided by the grid's largest side. It carries no
  absolute position, which is what a policy needs to fly maps it was not trained on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import jax
import jax.numpy as jnp

from uavnav.errors import ConfigError
from uavnav.mdp.core import EnvParams


@dataclass(frozen=True)
class ObservationConfig:
    """Which encoding of the state the learner receives."""

    kind: Literal["coords", "onehot", "patch"] = "coords"
    """Encoding: "coords" (paper), "onehot", or "patch" (local occupancy + goal vector)."""
    patch_radius: int = 2
    """k of the (2k+1)³ patch ("patch" only)."""

    def __post_init__(self) -> None:
        if self.kind not in ("coords", "onehot", "patch"):
            raise ConfigError(
                f"observation.kind must be coords, onehot or patch, got {self.kind!r}"
            )
        if self.patch_radius < 1:
            raise ConfigError(f"observation.patch_radius must be ≥ 1, got {self.patch_radius}")

    def size(self, shape: tuple[int, int, int]) -> int:
        """Length of the observation vector on a grid of this shape."""
        if self.kind == "coords":
            return 3
        if self.kind == "onehot":
            return shape[0] * shape[1] * shape[2]
        side = 2 * self.patch_radius + 1
        return side**3 + 3


def observe(params: EnvParams, position: jax.Array, cfg: ObservationConfig) -> jax.Array:
    """float32 observation of the agent at ``position`` (int32 (3,))."""
    shape = params.occupancy.shape
    dims = jnp.asarray(shape, dtype=jnp.float32)
    pos = position.astype(jnp.float32)
    if cfg.kind == "coords":
        return 2.0 * pos / jnp.maximum(dims - 1.0, 1.0) - 1.0
    if cfg.kind == "onehot":
        flat = (position[0] * shape[1] + position[1]) * shape[2] + position[2]
        return jax.nn.one_hot(flat, shape[0] * shape[1] * shape[2], dtype=jnp.float32)
    k = cfg.patch_radius
    padded = pad_occupancy(params.occupancy[None], k)
    return patch_features(padded, jnp.int32(0), position, params.goal, shape, k)


def pad_occupancy(occupancy: jax.Array, k: int) -> jax.Array:
    """Occupancy (M, R, C, A) of a bank of maps padded by k occupied cells on every side, so a
    patch is one ``dynamic_slice`` (done once per bank, not once per step)."""
    return jnp.pad(occupancy, ((0, 0), (k, k), (k, k), (k, k)), constant_values=True)


def patch_features(
    padded: jax.Array,
    map_index: jax.Array,
    position: jax.Array,
    goal: jax.Array,
    shape: tuple[int, ...],
    k: int,
) -> jax.Array:
    """The "patch" observation from a padded bank (see :func:`pad_occupancy`)."""
    side = 2 * k + 1
    start = (map_index, position[0], position[1], position[2])
    patch = jax.lax.dynamic_slice(padded, start, (1, side, side, side))
    to_goal = (goal - position).astype(jnp.float32) / max(shape)
    return jnp.concatenate([patch.reshape(-1).astype(jnp.float32), to_goal])
