"""The paper's tie-break among near-optimal actions.

Among the actions whose Q-value is within ``delta`` of the best, drop those whose next cell is an
obstacle or off the grid, and take the one whose next cell is nearest (Euclidean) to the goal.
When no near-optimal action is valid, fall back to the plain argmax. Equal distances resolve to
the lowest action index, so the rule is deterministic.

The same function picks the greedy action, the action whose value forms the TD target, and
hence (through the TD error) the PER priority.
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
    near = q >= jnp.max(q) - delta
    candidates = near & valid
    distance = jnp.linalg.norm((next_cells - goal).astype(jnp.float32), axis=-1)
    best = jnp.argmin(jnp.where(candidates, distance, jnp.inf))
    return jnp.where(jnp.any(candidates), best, jnp.argmax(q)).astype(jnp.int32)
