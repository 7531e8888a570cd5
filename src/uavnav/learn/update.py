"""Learning, the third step of a training-loop iteration: one gradient update on a replayed
batch, the new priorities of its transitions and the target network's follow-up.

The loss, targets and schedules themselves are :mod:`uavnav.learn.dqn`; this module applies
them to a seed's state. A seed learns after ``learning_starts`` steps, every ``train_every``
steps (:func:`update_due`); :func:`learn_batch` runs :func:`learn` for every seed at once,
masking the writes of the seeds that do not learn at this step.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from uavnav.learn import replay as rb
from uavnav.learn.act import replay_draws
from uavnav.learn.bank import MapBank
from uavnav.learn.config import LearnerConfig, TrainConfig
from uavnav.learn.dqn import LossInfo, loss_fn, step_size_scale, td_targets
from uavnav.learn.networks import QParams
from uavnav.learn.q_function import QFunction
from uavnav.learn.state import Acted, Learned, Stored, TrainState, tree_where


def update_due(total_steps: jax.Array, active: jax.Array, learner: LearnerConfig) -> jax.Array:
    """Whether a seed that has taken ``total_steps`` steps before this one learns at it."""
    steps_done = total_steps + 1
    return (
        active & (steps_done >= learner.learning_starts) & (steps_done % learner.train_every == 0)
    )


def per_beta(episode: jax.Array, episodes: int, learner: LearnerConfig) -> jax.Array:
    """PER's importance exponent β, annealed linearly from ``per_beta`` to 1 over the run."""
    return learner.per_beta + (1.0 - learner.per_beta) * jnp.minimum(
        episode.astype(jnp.float32) / episodes, 1.0
    )


def replayed_batch(
    ts: TrainState, acted: Acted, stored: Stored, learner: LearnerConfig, episodes: int
) -> tuple[rb.Transition, jax.Array, jax.Array | None]:
    """The transitions an update learns from, their importance weights and their slots: a
    batch drawn by the step's replay draws, or, without replay, this step's transition alone."""
    if learner.replay == "none":
        data = jax.tree.map(lambda x: x[None], stored.item)
        return data, jnp.ones((1,), jnp.float32), None
    draws = replay_draws(acted.u, learner)
    if learner.replay == "uniform":
        batch = rb.sample_uniform_from(stored.replay, draws)
    else:
        batch = rb.sample_prioritized_from(
            stored.replay, draws, per_beta(ts.episode, episodes, learner)
        )
    return batch.data, batch.weight, batch.index


def loss_and_gradients(
    ts: TrainState,
    data: rb.Transition,
    weight: jax.Array,
    learner: LearnerConfig,
    bank: MapBank,
    net: QFunction,
    value_bounds: tuple[float, float] | None,
) -> tuple[tuple[jax.Array, LossInfo], QParams]:
    """The batch's loss (weighted MSE on the TD error plus the L2 term), what it reports, and
    its gradient with respect to the online parameters."""
    targets = td_targets(
        ts.target_params,
        data.next_obs,
        data.reward,
        data.done,
        data.next_position,
        data.map_index,
        bank,
        learner,
        (data.next_valid, data.next_distance),
        ts.params,
        value_bounds,
        net.of_batch(ts.value_maps, data.map_index, data.next_position),
    )
    return jax.value_and_grad(loss_fn, has_aux=True)(
        ts.params,
        ts.target_params,
        data.obs,
        data.action,
        targets,
        weight,
        learner,
        net.of_batch(ts.value_maps, data.map_index, data.position),
        net.l2,
    )


def apply_gradients(
    ts: TrainState,
    grads: QParams,
    optimizer: optax.GradientTransformation,
    learner: LearnerConfig,
    episodes: int,
) -> tuple[QParams, optax.OptState]:
    """The optimiser's step, scaled down over the run when ``final_lr_fraction`` < 1."""
    deltas, opt_state = optimizer.update(grads, ts.opt_state, ts.params)
    if learner.final_lr_fraction < 1.0:
        scale = step_size_scale(ts.episode, episodes, learner)
        deltas = jax.tree.map(lambda d: d * scale, deltas)
    return optax.apply_updates(ts.params, deltas), opt_state


def soft_target(
    ts: TrainState, params: QParams, due: jax.Array, masked: bool, learner: LearnerConfig
) -> QParams:
    """The target network after an update: moved a share τ towards the online one when τ < 1
    (with τ = 1 it is copied whole every ``target_update`` updates, in :func:`hard_sync`)."""
    if learner.tau >= 1.0:
        return ts.target_params
    tau = learner.tau
    mixed = jax.tree.map(lambda p, t: tau * p + (1.0 - tau) * t, params, ts.target_params)
    return tree_where(due, mixed, ts.target_params) if masked else mixed


def learn(
    ts: TrainState,
    acted: Acted,
    stored: Stored,
    due: jax.Array,
    masked: bool,
    *,
    config: TrainConfig,
    bank: MapBank,
    net: QFunction,
    optimizer: optax.GradientTransformation,
    value_bounds: tuple[float, float] | None,
) -> Learned:
    """One seed's update; with ``masked``, a no-op (old values kept) where ``due`` is off."""
    learner, episodes = config.learner, config.episodes
    data, weight, index = replayed_batch(ts, acted, stored, learner, episodes)
    (_, info), grads = loss_and_gradients(ts, data, weight, learner, bank, net, value_bounds)
    params, opt_state = apply_gradients(ts, grads, optimizer, learner, episodes)
    if masked:
        params = tree_where(due, params, ts.params)
        opt_state = tree_where(due, opt_state, ts.opt_state)
    replay = stored.replay
    if learner.replay == "prioritized":
        bonus = learner.goal_bonus * data.goal.astype(jnp.float32) if learner.goal_emphasis else 0.0
        replay = rb.update_priorities(
            replay,
            index,
            info.td_error,
            learner.per_alpha,
            learner.per_eps,
            bonus,
            due if masked else True,
        )
    updates = ts.updates + (due.astype(jnp.int32) if masked else 1)
    target_params = soft_target(ts, params, due, masked, learner)
    return Learned(
        params, target_params, opt_state, replay, updates, info.td_loss, due, ts.value_maps
    )


def skip_learning(ts: TrainState, stored: Stored, due: jax.Array) -> Learned:
    """What :func:`learn` gives when no update is due: nothing changes."""
    return Learned(
        ts.params,
        ts.target_params,
        ts.opt_state,
        stored.replay,
        ts.updates,
        jnp.float32(0.0),
        due,
        ts.value_maps,
    )


def hard_sync(learned: Learned, due: jax.Array, net: QFunction, learner: LearnerConfig) -> Learned:
    """With τ = 1, every seed's target copied from its online network every ``target_update``
    updates; the planner's value maps follow the target parameters, planned only on a copy."""
    if learner.tau < 1.0:
        return learned
    sync = due & (learned.updates % learner.target_update == 0)
    learned = learned._replace(
        target_params=jax.vmap(tree_where)(sync, learned.params, learned.target_params)
    )
    if not net.planner:
        return learned
    return learned._replace(
        value_maps=jax.lax.cond(
            jnp.any(sync),
            lambda p, old: jax.vmap(tree_where)(sync, jax.vmap(net.plan_values)(p), old),
            lambda p, old: old,
            learned.target_params,
            learned.value_maps,
        )
    )


def learn_batch(
    ts: TrainState,
    acted: Acted,
    stored: Stored,
    active: jax.Array,
    *,
    config: TrainConfig,
    bank: MapBank,
    net: QFunction,
    optimizer: optax.GradientTransformation,
    value_bounds: tuple[float, float] | None,
) -> Learned:
    """:func:`learn` for every seed (``active`` (S,): which seeds still run). With
    ``train_every`` > 1 most steps do not learn, so the update sits under a batch-level
    ``lax.cond``: skipped when no seed updates, unmasked when all do. With ``train_every`` = 1
    (the paper's setting) it runs masked: there the cond's copies were measured to cost more
    than the masks they save."""
    learner = config.learner
    due = update_due(ts.total_steps, active, learner)
    statics = dict(
        config=config, bank=bank, net=net, optimizer=optimizer, value_bounds=value_bounds
    )
    masked = jax.vmap(lambda t, a, s, d: learn(t, a, s, d, masked=True, **statics))
    if learner.train_every == 1:
        learned = masked(ts, acted, stored, due)
    else:
        unmasked = jax.vmap(lambda t, a, s, d: learn(t, a, s, d, masked=False, **statics))
        learned = jax.lax.cond(
            jnp.all(due),
            unmasked,
            lambda *args: jax.lax.cond(
                jnp.any(due), masked, jax.vmap(lambda t, a, s, d: skip_learning(t, s, d)), *args
            ),
            ts,
            acted,
            stored,
            due,
        )
    return hard_sync(learned, due, net, learner)
