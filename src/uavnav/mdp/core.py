"""The paper's MDP on a 3D occupancy grid, as pure JAX functions.

``reset`` and ``step`` are pure: they ``jit`` and ``vmap`` over many environments *and* many
maps, because the map (occupancy, start, goal) lives in :class:`EnvParams` (arrays), while the
reward scheme and the rules live in the static, hashable :class:`MDPConfig`.

Semantics (the paper's, with our defaults marked):

- actions 0..5 move one cell along +row, −row, +col, −col, +altitude, −altitude;
- reaching the goal: ``goal_reward`` (+100), terminated;
- entering an obstacle: ``obstacle_reward`` (−100), terminated when ``obstacle_terminates``
  (default); otherwise the agent stays in its cell and the episode goes on;
- a move that would leave the grid: by default (``out_of_grid="stay"``) an invalid transition:
  state unchanged, ``step_reward`` (−1); with ``"obstacle"`` it is treated like an obstacle;
- every other step: ``step_reward`` (−1);
- after ``max_steps`` steps without termination the episode is truncated (Gymnasium's
  terminated/truncated distinction is kept).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError
from uavnav.maps.grid import MOVES, GridMap

#: Outcome codes, one table for steps and episodes: a step yields none, goal, obstacle or
#: off_grid; an episode that used up ``max_steps`` ends in timeout (never a step's outcome).
OUTCOME_NONE, OUTCOME_GOAL, OUTCOME_OBSTACLE, OUTCOME_OFF_GRID, OUTCOME_TIMEOUT = 0, 1, 2, 3, 4
#: The name of each outcome code (indexed by the code).
OUTCOME_NAMES = ("none", "goal", "obstacle", "off_grid", "timeout")


@dataclass(frozen=True)
class MDPConfig:
    """Reward scheme and rules of the grid world (static under ``jit``)."""

    goal_reward: float = 100.0
    """Reward for entering the goal cell (paper: +100)."""
    obstacle_reward: float = -100.0
    """Reward for entering an obstacle cell (paper: −100)."""
    step_reward: float = -1.0
    """Reward of every other step (paper: −1)."""
    obstacle_terminates: bool = True
    """End the episode on an obstacle (paper); if false the agent stays put and goes on."""
    out_of_grid: Literal["stay", "obstacle"] = "stay"
    """A move off the grid: "stay" = invalid transition (state unchanged, step_reward) or
    "obstacle" = treated as entering an obstacle."""
    max_steps: int = 100
    """Steps before truncation (assumed; the paper does not state it)."""

    def __post_init__(self) -> None:
        if self.max_steps < 1:
            raise ConfigError(f"mdp.max_steps must be ≥ 1, got {self.max_steps}")
        if self.out_of_grid not in ("stay", "obstacle"):
            raise ConfigError(
                f"mdp.out_of_grid must be 'stay' or 'obstacle', got {self.out_of_grid!r}"
            )
        for name in ("goal_reward", "obstacle_reward", "step_reward"):
            if not np.isfinite(getattr(self, name)):
                raise ConfigError(f"mdp.{name} must be finite, got {getattr(self, name)}")


class EnvParams(NamedTuple):
    """The map as arrays, so that ``vmap`` can run many maps at once."""

    occupancy: jax.Array
    """bool (R, C, A); True = obstacle."""
    start: jax.Array
    """int32 (3,)."""
    goal: jax.Array
    """int32 (3,)."""


class EnvState(NamedTuple):
    """Where the agent is and how long the episode has run."""

    position: jax.Array
    """int32 (3,) cell (row, col, altitude)."""
    time: jax.Array
    """int32 () steps taken in this episode."""


class StepResult(NamedTuple):
    """What one step returns."""

    state: EnvState
    reward: jax.Array
    """float32 ()."""
    terminated: jax.Array
    """bool (): goal reached or obstacle hit (when that terminates)."""
    truncated: jax.Array
    """bool (): ``max_steps`` reached without termination."""
    outcome: jax.Array
    """int32 (): OUTCOME_NONE, OUTCOME_GOAL, OUTCOME_OBSTACLE or OUTCOME_OFF_GRID."""


MOVES_JAX = jnp.asarray(MOVES)


def env_params(grid: GridMap) -> EnvParams:
    """The JAX form of a map."""
    return EnvParams(
        occupancy=jnp.asarray(grid.occupancy),
        start=jnp.asarray(grid.start, dtype=jnp.int32),
        goal=jnp.asarray(grid.goal, dtype=jnp.int32),
    )


def reset(params: EnvParams) -> EnvState:
    """The agent at the start cell, time zero (the MDP's start is deterministic)."""
    return EnvState(position=params.start.astype(jnp.int32), time=jnp.int32(0))


def in_grid(cells: jax.Array, shape: tuple[int, ...]) -> tuple[jax.Array, jax.Array]:
    """Whether each cell (..., 3) lies inside a grid of ``shape``, and the cells clipped into it
    (safe to index with; only a cell inside is what it says). The one geometry of a move, for
    the step and for the learners' look at all six neighbours."""
    bound = jnp.asarray(shape, dtype=jnp.int32)
    return jnp.all((cells >= 0) & (cells < bound), axis=-1), jnp.clip(cells, 0, bound - 1)


def step(params: EnvParams, state: EnvState, action: jax.Array, cfg: MDPConfig) -> StepResult:
    """One transition of the paper's MDP (see the module docstring for the rules)."""
    move = MOVES_JAX[action]
    target = state.position + move
    inside, clipped = in_grid(target, params.occupancy.shape)
    hit_obstacle = params.occupancy[clipped[0], clipped[1], clipped[2]] & inside
    if cfg.out_of_grid == "obstacle":
        hit_obstacle = hit_obstacle | ~inside
    at_goal = inside & ~hit_obstacle & jnp.all(target == params.goal)

    moved = inside & ~hit_obstacle
    position = jnp.where(moved, target, state.position).astype(jnp.int32)
    reward = jnp.where(
        at_goal,
        cfg.goal_reward,
        jnp.where(hit_obstacle, cfg.obstacle_reward, cfg.step_reward),
    ).astype(jnp.float32)
    terminated = at_goal | (hit_obstacle & cfg.obstacle_terminates)
    time = state.time + 1
    truncated = ~terminated & (time >= cfg.max_steps)
    outcome = jnp.where(
        at_goal,
        OUTCOME_GOAL,
        jnp.where(
            hit_obstacle, OUTCOME_OBSTACLE, jnp.where(inside, OUTCOME_NONE, OUTCOME_OFF_GRID)
        ),
    ).astype(jnp.int32)
    return StepResult(EnvState(position, time), reward, terminated, truncated, outcome)
