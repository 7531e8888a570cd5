"""Compiled training: ``make_train(config, bank)`` → a :class:`~uavnav.learn.trainer.Trainer`
with ``init``, ``run_until``, ``advance`` and ``train``. This module is the loop itself.

A whole run is one ``lax.while_loop`` over environment steps, with the seeds under ``vmap``.
Each seed carries its own episode counter; a seed that has reached the requested episode is
frozen (every write it would make is masked), so a seed's run is the same, bit for bit, whether
it trains alone, in a batch, or in chunks between checkpoints (for the bits, see
:data:`~uavnav.learn.trainer.SEED_EXACT_COMPILER_OPTIONS`). ``run_until(state, E)`` advances
every seed to exactly E episodes; ``train(keys)`` is ``run_until(init(keys), episodes)``. Long
runs use ``advance(state, n)`` instead: n loop iterations in which every seed runs at its own
pace, so a seed with short episodes never idles while another finishes its chunk.

A loop iteration reads top to bottom, one module per step: :mod:`~uavnav.learn.act` (the
ε-greedy move), :mod:`~uavnav.learn.store` (the transition into the replay buffer),
:mod:`~uavnav.learn.update` (one gradient update on a replayed batch, the new priorities, the
target network) and :mod:`~uavnav.learn.record` (episode bookkeeping, the next episode's start).
Each takes what it needs as arguments; ``make_train`` builds the static parts (the Q-function,
the world, the optimiser) and wires the steps under ``vmap``. What is not the loop lives beside
it: the seeds' starting state (:mod:`uavnav.learn.initial_state`), the map bank
(:mod:`uavnav.learn.bank`), the network's observations and Q-values
(:mod:`uavnav.learn.q_function`), the per-episode metrics, written into fixed arrays inside the
loop so they come back stacked (seeds, episodes) with no host round trip
(:mod:`uavnav.learn.episode_metrics`), and the loss, targets and schedules
(:mod:`uavnav.learn.dqn`).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from uavnav.learn.act import act
from uavnav.learn.bank import MapBank, free_starts
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import make_optimizer, return_bounds
from uavnav.learn.initial_state import initial_state
from uavnav.learn.memory import check_training_memory, network_input_size
from uavnav.learn.networks import q_values
from uavnav.learn.q_function import q_function
from uavnav.learn.record import begin_sensed_episodes, record
from uavnav.learn.sensing import learner_world
from uavnav.learn.state import TrainState
from uavnav.learn.store import store
from uavnav.learn.trainer import SEED_EXACT_COMPILER_OPTIONS, Trainer
from uavnav.learn.update import learn_batch

#: One loop iteration of every seed: (state, which seeds still run (S,)) → state.
StepAll = Callable[[TrainState, jax.Array], TrainState]


def make_train(
    config: TrainConfig, bank: MapBank, cell_size: tuple[float, float, float] = (1.0, 1.0, 1.0)
) -> Trainer:
    """Build the jitted ``init``/``run_until`` for a config and a bank of maps (``cell_size``:
    the maps' cells in metres, which a sensor's ranges are measured in).

    Refuses (ConfigError) a config whose estimated memory exceeds the machine's limit
    (:func:`uavnav.learn.memory.check_training_memory`) before anything is compiled.
    """
    lcfg = config.learner
    grid_shape = tuple(int(s) for s in bank.occupancy.shape[1:])
    # What the network sees: the observation, through Fourier features when they are on.
    obs_size = network_input_size(config, grid_shape)
    check_training_memory(
        config,
        obs_size,
        n_maps=bank.occupancy.shape[0],
        grid_shape=grid_shape,  # type: ignore[arg-type]
        evaluation=False,  # the loop's own memory; a run's caller counts its evaluation
    )
    value_bounds = (
        return_bounds(config.mdp, lcfg, grid_shape) if lcfg.bounded_targets else None  # type: ignore[arg-type]
    )
    optimizer = make_optimizer(lcfg)
    starts = free_starts(bank) if lcfg.exploring_starts else None
    net = q_function(config, bank)
    world = learner_world(config, bank, net, cell_size)

    def init_one(key: jax.Array) -> TrainState:
        reset = world.reset if world.sensing else None
        return initial_state(key, config, bank, obs_size, optimizer, net.plan_values, reset)

    def step_all(ts: TrainState, active: jax.Array) -> TrainState:
        """One loop iteration of every seed (``active`` (S,): which seeds still run)."""
        acted = jax.vmap(lambda t: act(t, lcfg, bank, net, world))(ts)
        stored = jax.vmap(lambda t, a, on: store(t, a, on, lcfg, bank, world))(ts, acted, active)
        learned = learn_batch(
            ts,
            acted,
            stored,
            active,
            config=config,
            bank=bank,
            net=net,
            optimizer=optimizer,
            value_bounds=value_bounds,
        )
        after = jax.vmap(
            lambda *a: record(*a, config=config, bank=bank, world=world, starts=starts)
        )(ts, acted, stored, learned, active)
        if not world.sensing:
            return after
        return begin_sensed_episodes(
            ts, acted, after, active, bank=bank, world=world, starts=starts, learner=lcfg
        )

    def greedy_q(state: TrainState, obs: jax.Array) -> jax.Array:
        return jax.vmap(lambda p: q_values(p, obs, lcfg.input_octaves))(state.params)

    return Trainer(
        config=config,
        init=jax.jit(jax.vmap(init_one)),
        run_until=jax.jit(
            running_until(step_all, config.episodes), compiler_options=SEED_EXACT_COMPILER_OPTIONS
        ),
        advance=jax.jit(
            advancing(step_all, config.episodes), compiler_options=SEED_EXACT_COMPILER_OPTIONS
        ),
        greedy_q=jax.jit(greedy_q),
    )


def running_until(
    step_all: StepAll, episodes: int
) -> Callable[[TrainState, jax.Array], TrainState]:
    """``run_until(state, E)``: loop until every seed has done E episodes (at most all)."""

    def run_until(state: TrainState, target: jax.Array) -> TrainState:
        target = jnp.minimum(target, episodes)

        def body(ts: TrainState) -> TrainState:
            return step_all(ts, ts.episode < target)

        return jax.lax.while_loop(lambda ts: jnp.any(ts.episode < target), body, state)

    return run_until


def advancing(step_all: StepAll, episodes: int) -> Callable[[TrainState, jax.Array], TrainState]:
    """``advance(state, n)``: n loop iterations, each seed at its own pace until it has done
    all its episodes."""

    def advance(state: TrainState, iterations: jax.Array) -> TrainState:
        def body(carry: tuple[jax.Array, TrainState]) -> tuple[jax.Array, TrainState]:
            i, ts = carry
            return i + 1, step_all(ts, ts.episode < episodes)

        def cond(carry: tuple[jax.Array, TrainState]) -> jax.Array:
            i, ts = carry
            return (i < iterations) & jnp.any(ts.episode < episodes)

        return jax.lax.while_loop(cond, body, (jnp.int32(0), state))[1]

    return advance
