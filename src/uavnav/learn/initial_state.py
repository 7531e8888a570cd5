"""The state a training run starts from: each seed's networks, optimiser, buffer, map and keys.

``make_train``'s ``init`` is :func:`initial_state` under ``vmap``, one call per seed key. Every
random draw of a seed is split from its own key (:func:`seed_keys`), so a seed starts the same
whether it trains alone or in a batch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import optax

from uavnav.learn import replay as rb
from uavnav.learn.bank import MapBank, env_params
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import return_bounds
from uavnav.learn.episode_metrics import empty_metrics, zero_totals
from uavnav.learn.networks import QParams
from uavnav.learn.q_function import init_network
from uavnav.learn.state import TrainState
from uavnav.mdp import core


def seed_keys(seeds: tuple[int, ...] | list[int]) -> jax.Array:
    """One independent key per seed (``PRNGKey(seed)``; never shared, only split)."""
    return jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])


def empty_transition(obs_size: int) -> rb.Transition:
    """A transition of zeros: the shapes and dtypes the replay buffer is allocated for."""
    return rb.Transition(
        obs=jnp.zeros((obs_size,), jnp.float32),
        position=jnp.zeros((3,), jnp.int32),
        action=jnp.int32(0),
        reward=jnp.float32(0.0),
        next_obs=jnp.zeros((obs_size,), jnp.float32),
        next_position=jnp.zeros((3,), jnp.int32),
        done=jnp.bool_(False),
        goal=jnp.bool_(False),
        map_index=jnp.int32(0),
        next_valid=jnp.zeros((6,), jnp.bool_),
        next_distance=jnp.zeros((6,), jnp.float32),
    )


def initial_state(
    key: jax.Array,
    config: TrainConfig,
    bank: MapBank,
    obs_size: int,
    optimizer: optax.GradientTransformation,
    plan_values: Callable[[QParams], jax.Array],
    reset: Callable[[core.EnvParams, jax.Array], Any] | None = None,
) -> TrainState:
    """One seed's state before its first step: fresh networks (the target a copy of the online
    one), an empty buffer, a random map of the bank at its start, empty metrics.

    ``obs_size`` is what the MLP reads (:func:`uavnav.learn.memory.network_input_size`);
    ``plan_values`` gives the planner's value maps of the bank (planner only); ``reset`` the
    world's first state at a map's start (the known map's :func:`~uavnav.mdp.core.reset` when
    left out; with a sensor it takes a key of its own, folded from the run's)."""
    lcfg, mcfg = config.learner, config.mdp
    n_maps = bank.occupancy.shape[0]
    grid_shape = tuple(int(s) for s in bank.occupancy.shape[1:])
    sensing = config.sensor.kind != "none"
    planner = lcfg.network == "planner" and not sensing  # on a belief it keeps no value maps
    k_net, k_map, k_run = jax.random.split(key, 3)
    params = init_network(k_net, lcfg, obs_size, sensing, mcfg)
    if lcfg.optimistic_init:  # every Q starts near the best return the MDP can pay
        last = params[-1]
        high = jnp.float32(return_bounds(mcfg, lcfg, grid_shape)[1])  # type: ignore[arg-type]
        params = (*params[:-1], last._replace(b=jnp.full_like(last.b, high)))
    m = jax.random.randint(k_map, (), 0, n_maps)
    if reset is None:
        env = core.reset(env_params(bank, m))
    else:
        env = reset(env_params(bank, m), jax.random.fold_in(k_run, 0x5E4))
    example = empty_transition(obs_size)
    replay = None if lcfg.replay == "none" else rb.init(example, lcfg.buffer_size)
    visits = jnp.zeros((n_maps, *grid_shape), jnp.int32) if lcfg.count_bonus else None
    metrics = empty_metrics(config.episodes)
    return TrainState(
        params=params,
        target_params=params,
        opt_state=optimizer.init(params),
        replay=replay,
        visits=visits,
        env=env,
        map_index=m,
        key=k_run,
        total_steps=jnp.int32(0),
        updates=jnp.int32(0),
        episode=jnp.int32(0),
        totals=zero_totals(),
        metrics=metrics,
        average_params=params if lcfg.average_policy else None,
        value_maps=plan_values(params) if planner else None,
    )
