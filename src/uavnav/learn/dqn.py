"""One DQN loss/target/acting pipeline; the four learners differ only in its switches.

- target: r + γ·(1 − done)·Q_target(s′, a*) with a* = argmax Q_target(s′, ·), or the tie-break
  action of Q_target(s′, ·) when the tie-break is on (the TD error, and hence the PER priority,
  then uses the same rule); with double-DQN targets a* is chosen on the online network's
  Q(s′, ·) instead;
- bounded targets (a switch): the target clipped to the range of returns the MDP can pay;
- loss: mean of w_i·δ_i² (w = importance weights, ones without PER) + λ·Σ‖W‖²;
- acting: ε-greedy around the greedy action (argmax or tie-break of the online network);
- optimiser: Adam, optionally after global-norm clipping, its step optionally decaying.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from uavnav.learn.bank import MapBank
from uavnav.learn.config import LearnerConfig
from uavnav.learn.fixed_order import pairwise_sum
from uavnav.learn.networks import QParams, apply_mlp, weight_l2
from uavnav.learn.tiebreak import goal_distances, tiebreak_by_distance
from uavnav.mdp.core import MOVES_JAX, MDPConfig, in_grid


def neighbours(
    bank: MapBank, map_index: jax.Array, position: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """Next cells (6, 3) of the six actions and whether each is inside the grid and free."""
    target = position[None, :] + MOVES_JAX
    inside, c = in_grid(target, bank.occupancy.shape[1:])
    blocked = bank.occupancy[map_index, c[:, 0], c[:, 1], c[:, 2]]
    return target, inside & ~blocked


def neighbour_geometry(
    bank: MapBank, map_index: jax.Array, position: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """What the tie-break needs at ``position``: validity (6,) and goal distance (6,)."""
    cells, valid = neighbours(bank, map_index, position)
    return valid, goal_distances(cells, bank.goal[map_index])


def greedy_from_geometry(
    q: jax.Array, valid: jax.Array, distance: jax.Array, cfg: LearnerConfig
) -> jax.Array:
    """Argmax, or the tie-break on precomputed geometry when the learner uses it."""
    if not cfg.tiebreak:
        return jnp.argmax(q).astype(jnp.int32)
    return tiebreak_by_distance(q, valid, distance, cfg.tiebreak_delta)


def greedy_action(
    q: jax.Array, bank: MapBank, map_index: jax.Array, position: jax.Array, cfg: LearnerConfig
) -> jax.Array:
    """The learner's greedy choice for Q-values ``q`` (6,) at ``position``."""
    if not cfg.tiebreak:
        return jnp.argmax(q).astype(jnp.int32)
    valid, distance = neighbour_geometry(bank, map_index, position)
    return greedy_from_geometry(q, valid, distance, cfg)


def shaping_potential(position: jax.Array, goal: jax.Array, scale: float) -> jax.Array:
    """Φ(s) = −k·‖s − goal‖ (Euclidean, in cells)."""
    return -scale * jnp.linalg.norm((position - goal).astype(jnp.float32))


class LossInfo(NamedTuple):
    """What an update reports."""

    td_error: jax.Array
    """(B,) target − Q(s, a)."""
    td_loss: jax.Array
    """() weighted mean squared TD error (without the L2 term)."""


def return_bounds(
    mdp: MDPConfig, cfg: LearnerConfig, grid_shape: tuple[int, int, int]
) -> tuple[float, float]:
    """Lowest and highest discounted return of any state-action pair, with the learning reward.

    A return is k per-step rewards then (maybe) one terminal reward: Σ_{t<k} γ^t s + γ^k T, a
    convex combination of s/(1 − γ) and T, so it lies between the extremes of the terminal
    rewards T and of s/(1 − γ) over the per-step rewards s (an obstacle that does not end the
    episode is a per-step reward). The count bonus adds up to β per step; potential-based
    shaping adds γ^k Φ_k − Φ_0 ∈ [−k·D, k·D], D the grid's diagonal. γ = 1 leaves a side
    unbounded when a per-step reward of that sign exists.
    """
    terminal = [mdp.goal_reward] + ([mdp.obstacle_reward] if mdp.obstacle_terminates else [])
    per_step = [mdp.step_reward] + ([] if mdp.obstacle_terminates else [mdp.obstacle_reward])
    low, high = min(per_step), max(per_step)
    if cfg.count_bonus:
        high += cfg.count_bonus_scale

    def forever(s: float) -> float:
        if cfg.gamma < 1.0:
            return s / (1.0 - cfg.gamma)
        return 0.0 if s == 0 else float("inf") * s

    lo = min(*terminal, forever(low))
    hi = max(*terminal, forever(high))
    if cfg.reward_shaping:
        reach = cfg.shaping_scale * float(sum((n - 1) ** 2 for n in grid_shape)) ** 0.5
        lo, hi = lo - reach, hi + reach
    return lo, hi


def td_targets(
    target_params: QParams,
    next_obs: jax.Array,
    reward: jax.Array,
    done: jax.Array,
    next_position: jax.Array,
    map_index: jax.Array,
    bank: MapBank,
    cfg: LearnerConfig,
    next_geometry: tuple[jax.Array, jax.Array] | None = None,
    online_params: QParams | None = None,
    bounds: tuple[float, float] | None = None,
    q_fn: Callable[[Any, jax.Array], jax.Array] = apply_mlp,
) -> jax.Array:
    """Bellman targets (B,) with the next action chosen by argmax or by the tie-break.

    Observations are what the network sees (Fourier features already applied, when on).
    ``next_geometry`` (validity (B, 6), goal distance (B, 6)) of the next states, when stored
    with the transitions, saves looking them up in the map bank. With ``cfg.double_q`` the next
    action is chosen on ``online_params``' Q-values and valued on the target network's.
    ``bounds`` (low, high), when given, clip the targets (:func:`return_bounds`). ``q_fn``
    maps parameters and next observations to Q-values (B, 6): the MLP, or the planner's
    look-up at the next cells.
    """
    q_next = q_fn(target_params, next_obs)  # (B, 6)
    q_choose = q_fn(online_params, next_obs) if cfg.double_q else q_next
    if next_geometry is None:
        act = jax.vmap(lambda q, m, p: greedy_action(q, bank, m, p, cfg))(
            q_choose, map_index, next_position
        )
    else:
        act = jax.vmap(lambda q, v, d: greedy_from_geometry(q, v, d, cfg))(q_choose, *next_geometry)
    v_next = jnp.take_along_axis(q_next, act[:, None], axis=1)[:, 0]
    target = reward + cfg.gamma * (1.0 - done.astype(jnp.float32)) * v_next
    return target if bounds is None else jnp.clip(target, bounds[0], bounds[1])


def loss_fn(
    params: QParams,
    target_params: QParams,
    batch_obs: jax.Array,
    batch_action: jax.Array,
    targets: jax.Array,
    weight: jax.Array,
    cfg: LearnerConfig,
    q_fn: Callable[[Any, jax.Array], jax.Array] = apply_mlp,
    l2_fn: Callable[[Any], jax.Array] = weight_l2,
) -> tuple[jax.Array, LossInfo]:
    """Importance-weighted MSE on the TD error plus λ·Σ‖W‖² (``l2_fn``), Q from ``q_fn``."""
    q = q_fn(params, batch_obs)
    q_sa = jnp.take_along_axis(q, batch_action[:, None], axis=1)[:, 0]
    td = jax.lax.stop_gradient(targets) - q_sa
    td_loss = pairwise_sum(weight * td**2) / td.shape[0]
    total = td_loss + cfg.l2 * l2_fn(params) if cfg.l2 > 0 else td_loss
    return total, LossInfo(td_error=td, td_loss=td_loss)


def epsilon_at(t: jax.Array, cfg: LearnerConfig) -> jax.Array:
    """ε = ε_min + (ε0 − ε_min)·e^(−λt)."""
    return cfg.epsilon_end + (cfg.epsilon_start - cfg.epsilon_end) * jnp.exp(
        -cfg.epsilon_decay * t.astype(jnp.float32)
    )


def step_size_scale(episode: jax.Array, episodes: int, cfg: LearnerConfig) -> jax.Array:
    """Factor on Adam's step at ``episode``: 1 at the first episode, falling linearly to
    ``cfg.final_lr_fraction`` at the last (Adam's step is linear in its step size)."""
    done_share = jnp.minimum(episode.astype(jnp.float32) / episodes, 1.0)
    return 1.0 - (1.0 - cfg.final_lr_fraction) * done_share


def make_optimizer(cfg: LearnerConfig) -> optax.GradientTransformation:
    """Adam, optionally after global-norm clipping. L2 is in the loss, not the optimiser."""
    adam = optax.adam(cfg.learning_rate)
    return (
        optax.chain(optax.clip_by_global_norm(cfg.max_grad_norm), adam)
        if cfg.max_grad_norm
        else adam
    )
