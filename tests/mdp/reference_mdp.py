"""The paper's MDP written again in plain Python from core.py's docstring, one step at a time.

It shares no code with :mod:`uavnav.mdp.core` (not even the move table), so stepping both with
the same actions checks the JAX rules against their specification.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavnav.maps.grid import GridMap

Cell = tuple[int, int, int]

#: Action order of the docstring: +row, −row, +col, −col, +altitude, −altitude.
REFERENCE_MOVES: tuple[Cell, ...] = (
    (1, 0, 0),
    (-1, 0, 0),
    (0, 1, 0),
    (0, -1, 0),
    (0, 0, 1),
    (0, 0, -1),
)


@dataclass
class ReferenceStep:
    """What one reference step gives."""

    position: Cell
    reward: float
    terminated: bool
    truncated: bool
    outcome: str
    """"none", "goal", "obstacle" or "off_grid"."""


class ReferenceGridWorld:
    """One environment of the paper's grid world, stepped by explicit if/else."""

    def __init__(
        self,
        grid: GridMap,
        *,
        goal_reward: float = 100.0,
        obstacle_reward: float = -100.0,
        step_reward: float = -1.0,
        obstacle_terminates: bool = True,
        out_of_grid: str = "stay",
        max_steps: int = 100,
    ) -> None:
        self.occupancy = np.asarray(grid.occupancy)
        self.start = tuple(int(v) for v in grid.start)
        self.goal = tuple(int(v) for v in grid.goal)
        self.goal_reward = goal_reward
        self.obstacle_reward = obstacle_reward
        self.step_reward = step_reward
        self.obstacle_terminates = obstacle_terminates
        self.out_of_grid = out_of_grid
        self.max_steps = max_steps
        self.reset()

    def reset(self) -> Cell:
        self.position: Cell = self.start
        self.time = 0
        return self.position

    def step(self, action: int) -> ReferenceStep:
        dr, dc, da = REFERENCE_MOVES[action]
        r, c, a = self.position
        target = (r + dr, c + dc, a + da)
        rows, cols, alts = self.occupancy.shape
        inside = 0 <= target[0] < rows and 0 <= target[1] < cols and 0 <= target[2] < alts
        self.time += 1

        if not inside and self.out_of_grid == "stay":
            reward, terminated, outcome = self.step_reward, False, "off_grid"
        elif not inside or self.occupancy[target]:
            # An obstacle, or leaving the grid when that counts as an obstacle.
            reward, outcome = self.obstacle_reward, "obstacle"
            terminated = self.obstacle_terminates
        elif target == self.goal:
            self.position = target
            reward, terminated, outcome = self.goal_reward, True, "goal"
        else:
            self.position = target
            reward, terminated, outcome = self.step_reward, False, "none"

        truncated = not terminated and self.time >= self.max_steps
        return ReferenceStep(self.position, reward, terminated, truncated, outcome)


def random_grid(
    rng: np.random.Generator, shape: tuple[int, int, int] = (5, 4, 3), density: float = 0.3
) -> GridMap:
    """A random voxel map with free, distinct start and goal (reachability not needed)."""
    occupancy = rng.random(shape) < density
    free = np.argwhere(~occupancy)
    start, goal = free[rng.choice(len(free), size=2, replace=False)]
    return GridMap(occupancy, start=tuple(start), goal=tuple(goal), name="random")


def goal_seeking_actions(
    rng: np.random.Generator, world: ReferenceGridWorld, n: int, greed: float = 0.5
) -> list[int]:
    """Actions that step toward the goal with probability ``greed``, else at random.

    Pure random walks on a small map rarely reach the goal; mixing in goal-ward moves makes the
    sequences visit every outcome (goal, obstacle, off-grid, truncation). The sequence is made by
    stepping a private copy of ``world``, which is left untouched.
    """
    shadow = ReferenceGridWorld.__new__(ReferenceGridWorld)
    shadow.__dict__.update(world.__dict__)
    shadow.reset()
    actions = []
    for _ in range(n):
        delta = np.subtract(shadow.goal, shadow.position)
        if rng.random() < greed and np.any(delta):
            axis = int(rng.choice(np.flatnonzero(delta)))
            action = 2 * axis + (0 if delta[axis] > 0 else 1)
        else:
            action = int(rng.integers(6))
        actions.append(action)
        result = shadow.step(action)
        if result.terminated or result.truncated:
            shadow.reset()
    return actions
