"""Per-episode metrics of a training run: the running sums of the current episode, and the
fixed (episodes,) arrays each finished episode is written into.

The arrays are sized for the whole run when it starts and written inside the compiled loop (a
seed whose episode has not finished writes nothing), so the metrics come back stacked (seeds,
episodes) with no host round trip, and a resumed run carries on writing the same arrays.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavnav.mdp import core


class EpisodeTotals(NamedTuple):
    """Running sums of the current episode."""

    reward: jax.Array
    steps: jax.Array
    loss_sum: jax.Array
    loss_count: jax.Array
    q_sum: jax.Array


class EpisodeMetrics(NamedTuple):
    """Per-episode results, each (episodes,) per seed."""

    reward: jax.Array
    """Unshaped return."""
    steps: jax.Array
    loss: jax.Array
    """Mean TD loss over the episode's updates (NaN when none)."""
    epsilon: jax.Array
    success: jax.Array
    mean_q: jax.Array
    """Mean over the episode's states of max_a Q(s, a)."""


def zero_totals() -> EpisodeTotals:
    """The sums of an episode that has not taken a step yet."""
    z = jnp.float32(0.0)
    return EpisodeTotals(z, jnp.int32(0), z, jnp.int32(0), z)


def empty_metrics(episodes: int) -> EpisodeMetrics:
    """Arrays for ``episodes`` episodes, NaN until an episode is written."""
    nan = jnp.full((episodes,), jnp.nan, jnp.float32)
    return EpisodeMetrics(nan, nan, nan, nan, nan, nan)


def totals_after_step(
    totals: EpisodeTotals,
    reward: jax.Array,
    td_loss: jax.Array,
    updated: jax.Array,
    q: jax.Array,
) -> EpisodeTotals:
    """The sums with one more step: its (unshaped) reward, its TD loss when it ``updated`` the
    network, and the best of its Q-values ``q`` (6,)."""
    t = totals
    return EpisodeTotals(
        reward=t.reward + reward,
        steps=t.steps + 1,
        loss_sum=t.loss_sum + jnp.where(updated, td_loss, 0.0),
        loss_count=t.loss_count + updated.astype(jnp.int32),
        q_sum=t.q_sum + jnp.max(q),
    )


def write_episode(
    metrics: EpisodeMetrics,
    row: jax.Array,
    finish: jax.Array,
    totals: EpisodeTotals,
    epsilon: jax.Array,
    outcome: jax.Array,
) -> EpisodeMetrics:
    """``metrics`` with row ``row`` set from the episode's ``totals``, its ε and how its last
    step ended (``outcome``), where ``finish``; elsewhere unchanged."""
    values = EpisodeMetrics(
        reward=totals.reward,
        steps=totals.steps.astype(jnp.float32),
        loss=jnp.where(
            totals.loss_count > 0, totals.loss_sum / jnp.maximum(totals.loss_count, 1), jnp.nan
        ),
        epsilon=epsilon,
        success=(outcome == core.OUTCOME_GOAL).astype(jnp.float32),
        mean_q=totals.q_sum / totals.steps,
    )
    return jax.tree.map(
        lambda arr, v: arr.at[row].set(jnp.where(finish, v, arr[row])), metrics, values
    )
