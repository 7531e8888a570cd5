"""Tiny maps and budgets that keep the training tests to seconds."""

from __future__ import annotations

import numpy as np

from uavnav.maps.grid import GridMap

MAX_STEPS = 30

#: Small buffer, early learning, fast ε decay, short episodes.
TINY_OVERRIDES = (
    "learner.buffer_size=256",
    "learner.batch_size=32",
    "learner.learning_starts=64",
    "learner.target_update=50",
    "learner.epsilon_decay=0.02",
    f"mdp.max_steps={MAX_STEPS}",
)


def empty_grid() -> GridMap:
    """4×4×3, no obstacles, start and goal at opposite corners (A*: 3 + 3 + 2 = 8 steps)."""
    return GridMap(np.zeros((4, 4, 3), dtype=bool), start=(0, 0, 0), goal=(3, 3, 2), name="tiny")


def pillar_grid() -> GridMap:
    """4×4×3 with a full-height pillar at (1, 1) and a block at (2, 2, 1): obstacles to hit."""
    occ = np.zeros((4, 4, 3), dtype=bool)
    occ[1, 1, :] = True
    occ[2, 2, 1] = True
    return GridMap(occ, start=(0, 0, 0), goal=(3, 3, 2), name="pillar")


def assert_unshaped_returns(
    reward: np.ndarray, steps: np.ndarray, success: np.ndarray, max_steps: int
) -> None:
    """Each episode's return is the MDP's, given its length and outcome (obstacles terminate).

    Every step but the last pays −1; the last pays +100 at the goal, −100 on an obstacle and
    −1 when truncated. An episode without success that ended before ``max_steps`` hit an
    obstacle; one that lasted ``max_steps`` either hit one on its last step or was truncated.
    """
    reward, steps = np.asarray(reward, float), np.asarray(steps, float)
    success = np.asarray(success, bool)
    before_last = -(steps - 1.0)
    obstacle = before_last - 100.0
    expected = np.where(success, before_last + 100.0, obstacle)
    truncated = before_last - 1.0
    ok = (reward == expected) | (~success & (steps == max_steps) & (reward == truncated))
    assert np.all(ok), f"episodes {np.flatnonzero(~ok) + 1}: returns {reward[~ok]}"
