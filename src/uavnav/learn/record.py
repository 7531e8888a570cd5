"""Recording, the last step of a training-loop iteration: the episode's bookkeeping, and where
the next episode starts when this one ended.

A step adds to its episode's running totals; the step that ends an episode writes them into
its row of the metrics (:mod:`uavnav.learn.episode_metrics`) and begins the next episode on a
map drawn from the bank, at its start or, with exploring starts, sometimes on a random free
cell. A seed that is not ``active`` (done with its episodes) keeps its state: every write it
would make is masked.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from uavnav.learn.act import NEXT_MAP, START_ANYWHERE, START_CELL
from uavnav.learn.bank import MapBank, env_params
from uavnav.learn.config import LearnerConfig, TrainConfig
from uavnav.learn.episode_metrics import totals_after_step, write_episode, zero_totals
from uavnav.learn.networks import QParams
from uavnav.learn.sensing import LearnerWorld, with_start
from uavnav.learn.state import Acted, Learned, Stored, TrainState, tree_where
from uavnav.mdp import core

#: Where exploring starts may begin (:func:`uavnav.learn.bank.free_starts`): free cells
#: (M, K, 3) and how many each map has (M,).
Starts = tuple[jax.Array, jax.Array]


def next_map(u: jax.Array, m: jax.Array, n_maps: int) -> jax.Array:
    """The map the seed's next episode is on: drawn uniformly from the bank (``m`` for one)."""
    if n_maps == 1:
        return m
    return jnp.minimum((u[NEXT_MAP] * n_maps).astype(jnp.int32), n_maps - 1)


def exploring_start(
    u: jax.Array, m: jax.Array, starts: Starts, learner: LearnerConfig
) -> tuple[jax.Array, jax.Array]:
    """The free cell of map ``m`` an exploring start would begin on, and whether this episode
    does."""
    cells, counts = starts
    pick = jnp.minimum((u[START_CELL] * counts[m]).astype(jnp.int32), counts[m] - 1)
    return cells[m, pick], u[START_ANYWHERE] < learner.exploring_start_prob


def known_map_start(
    u: jax.Array, m: jax.Array, bank: MapBank, starts: Starts | None, learner: LearnerConfig
) -> core.EnvState:
    """The first state of an episode on map ``m`` of the known-map MDP."""
    fresh = core.reset(env_params(bank, m))
    if learner.exploring_starts:  # a random free cell instead of the map's start
        anywhere, use = exploring_start(u, m, starts, learner)  # type: ignore[arg-type]
        fresh = fresh._replace(position=jnp.where(use, anywhere, fresh.position))
    return fresh


def sensed_start(
    ts: TrainState,
    acted: Acted,
    m: jax.Array,
    bank: MapBank,
    world: LearnerWorld,
    starts: Starts | None,
    learner: LearnerConfig,
) -> Any:
    """With a sensor: the state of a new episode on map ``m``, its first scan taken from where
    it starts, noise of its own."""
    fresh_map = env_params(bank, m)
    if learner.exploring_starts:
        anywhere, use = exploring_start(acted.u, m, starts, learner)  # type: ignore[arg-type]
        fresh_map = with_start(fresh_map, jnp.where(use, anywhere, fresh_map.start))
    return world.reset(fresh_map, jax.random.fold_in(acted.key, ts.episode))


def averaged(
    average: QParams | None, params: QParams, updated: jax.Array, learner: LearnerConfig
) -> QParams | None:
    """The running average of the online weights (``average_policy`` only), moved after an
    update."""
    if average is None:
        return None
    rate = learner.average_rate
    mixed = jax.tree.map(lambda a, p: (1.0 - rate) * a + rate * p, average, params)
    return tree_where(updated, mixed, average)


def record(
    ts: TrainState,
    acted: Acted,
    stored: Stored,
    learned: Learned,
    active: jax.Array,
    *,
    config: TrainConfig,
    bank: MapBank,
    world: LearnerWorld,
    starts: Starts | None,
) -> TrainState:
    """One seed's state after the step: totals and metrics, and the next episode begun where
    this one ended (with a sensor its first scan is :func:`sensed_start`, taken batch-wide
    by the loop only when one is due)."""
    learner, res = config.learner, acted.res
    totals = totals_after_step(ts.totals, res.reward, learned.td_loss, learned.updated, acted.q)
    done = res.terminated | res.truncated
    finish = active & done
    row = jnp.minimum(ts.episode, config.episodes - 1)
    metrics = write_episode(ts.metrics, row, finish, totals, acted.eps, res.outcome)
    m = ts.map_index
    following = next_map(acted.u, m, bank.occupancy.shape[0])
    if world.sensing:
        env = res.state
    else:
        env = tree_where(
            done, known_map_start(acted.u, following, bank, starts, learner), res.state
        )
    return TrainState(
        params=learned.params,
        target_params=learned.target_params,
        opt_state=learned.opt_state,
        replay=learned.replay,
        visits=stored.visits,
        env=tree_where(active, env, ts.env),
        map_index=jnp.where(active & done, following, m),
        key=jnp.where(active, acted.key, ts.key),
        total_steps=ts.total_steps + active.astype(jnp.int32),
        updates=learned.updates,
        episode=ts.episode + finish.astype(jnp.int32),
        totals=tree_where(active, tree_where(done, zero_totals(), totals), ts.totals),
        metrics=metrics,
        average_params=averaged(ts.average_params, learned.params, learned.updated, learner),
        value_maps=learned.value_maps,
    )


def begin_sensed_episodes(
    ts: TrainState,
    acted: Acted,
    after: TrainState,
    active: jax.Array,
    *,
    bank: MapBank,
    world: LearnerWorld,
    starts: Starts | None,
    learner: LearnerConfig,
) -> TrainState:
    """Every seed's state with a sensor, the seeds whose episode ended at this step begun anew
    (``after.map_index`` is their next map). A first scan costs a scan; under vmap a per-seed
    branch would take it for every seed at every step, so it is taken batch-wide, only when
    one is due."""
    due = active & (acted.res.terminated | acted.res.truncated)

    def begin(after: TrainState) -> TrainState:
        fresh = jax.vmap(lambda t, a, m: sensed_start(t, a, m, bank, world, starts, learner))(
            ts, acted, after.map_index
        )
        return after._replace(env=jax.vmap(tree_where)(due, fresh, after.env))

    return jax.lax.cond(jnp.any(due), begin, lambda after: after, after)
