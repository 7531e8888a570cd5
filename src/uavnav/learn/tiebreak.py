"""The paper's tie-break among near-optimal actions.

Among the actions whose Q-value is within ``delta`` of the best, drop those whose next cell is an
obstacle or off the grid, and take the one whose next cell is nearest (Euclidean) to the goal.
When no near-optimal action is valid, fall back to the plain argmax. Equal distances resolve to
the lowest action index, so the rule is deterministic.

The same function picks the greedy action, the action whose value forms the TD target, and
hence (through the TD error) the PER priority.

:func:`tiebreak_with_visits` is an evaluation-time variant (used by held-out evaluation with
``visit_memory``): the same candidates, ranked by visits in the current episode before distance.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def tiebreak_action(
    q: jax.Array,
    next_cells: jax.Array,
    valid: jax.Array,
    goal: jax.Array,
    delta: float | jax.Array,
) -> jax.Array:
    """Action index for Q-values ``q`` (6,), next cells (6, 3), validity (6,) and goal (3,)."""
    return tiebreak_by_distance(q, valid, goal_distances(next_cells, goal), delta)


def goal_distances(next_cells: jax.Array, goal: jax.Array) -> jax.Array:
    """Euclidean distance (..., 6) from each action's next cell (..., 6, 3) to the goal."""
    return jnp.linalg.norm((next_cells - goal[..., None, :]).astype(jnp.float32), axis=-1)


def tiebreak_by_distance(
    q: jax.Array, valid: jax.Array, distance: jax.Array, delta: float | jax.Array
) -> jax.Array:
    """The rule on precomputed geometry: validity (6,) and goal distance (6,) of each action."""
    near = q >= jnp.max(q) - delta
    candidates = near & valid
    best = jnp.argmin(jnp.where(candidates, distance, jnp.inf))
    return jnp.where(jnp.any(candidates), best, jnp.argmax(q)).astype(jnp.int32)


def tiebreak_with_visits(
    q: jax.Array,
    valid: jax.Array,
    distance: jax.Array,
    visits: jax.Array,
    delta: float | jax.Array,
) -> jax.Array:
    """The rule with a per-episode visit memory: among the valid near-optimal actions, take the
    one whose next cell was visited least often in this episode, then the one nearest the goal.

    A memoryless greedy policy that walks into a dead end steps out and back in forever; counting
    visits makes the way it came look worse than a fresh cell, so it tries another. Keys are
    compared exactly (visit counts first, then distances), full ties go to the lowest action
    index, and with no valid near-optimal action it falls back to the plain argmax, as
    :func:`tiebreak_by_distance` does. ``visits`` (6,) counts the next cells' visits; entries of
    invalid actions are ignored.
    """
    candidates = (q >= jnp.max(q) - delta) & valid
    counts = jnp.where(candidates, visits, jnp.iinfo(jnp.int32).max).astype(jnp.int32)
    fewest = candidates & (counts == jnp.min(counts))  # empty exactly when candidates is
    return tiebreak_by_distance(q, fewest, distance, delta)
