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

A loop iteration reads top to bottom: ``act`` (ε-greedy step, store the transition), ``learn``
(one gradient update on a replayed batch), ``record`` (episode bookkeeping). What is not the
loop lives beside it: the seeds' starting state (:mod:`uavnav.learn.initial_state`), the map
bank (:mod:`uavnav.learn.bank`), the network's observations and Q-values
(:mod:`uavnav.learn.q_function`), the per-episode metrics, written into fixed arrays inside the
loop so they come back stacked (seeds, episodes) with no host round trip
(:mod:`uavnav.learn.episode_metrics`), and the loss, targets and schedules
(:mod:`uavnav.learn.dqn`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from uavnav.learn import replay as rb
from uavnav.learn.bank import MapBank, env_params, free_starts
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import (
    epsilon_at,
    greedy_from_geometry,
    loss_fn,
    make_optimizer,
    return_bounds,
    shaping_potential,
    step_size_scale,
    td_targets,
)
from uavnav.learn.episode_metrics import totals_after_step, write_episode, zero_totals
from uavnav.learn.initial_state import initial_state
from uavnav.learn.memory import check_training_memory, network_input_size
from uavnav.learn.networks import q_values
from uavnav.learn.q_function import q_function
from uavnav.learn.sensing import learner_world, with_start
from uavnav.learn.state import Acted, Learned, TrainState
from uavnav.learn.trainer import SEED_EXACT_COMPILER_OPTIONS, Trainer
from uavnav.mdp import core


def _where(cond: jax.Array, new: object, old: object) -> object:
    return jax.tree.map(lambda a, b: jnp.where(cond, a, b), new, old)


def make_train(
    config: TrainConfig, bank: MapBank, cell_size: tuple[float, float, float] = (1.0, 1.0, 1.0)
) -> Trainer:
    """Build the jitted ``init``/``run_until`` for a config and a bank of maps (``cell_size``:
    the maps' cells in metres, which a sensor's ranges are measured in).

    Refuses (ConfigError) a config whose estimated memory exceeds the machine's limit
    (:func:`uavnav.learn.memory.check_training_memory`) before anything is compiled.
    """
    lcfg, mcfg = config.learner, config.mdp
    n_maps = bank.occupancy.shape[0]
    grid_shape = tuple(int(s) for s in bank.occupancy.shape[1:])
    # What the network sees: the observation, through Fourier features when they are on.
    obs_size = network_input_size(config, grid_shape)
    value_bounds = (
        return_bounds(mcfg, lcfg, grid_shape) if lcfg.bounded_targets else None  # type: ignore[arg-type]
    )
    check_training_memory(
        config,
        obs_size,
        n_maps=n_maps,
        grid_shape=grid_shape,  # type: ignore[arg-type]
        evaluation=False,  # the loop's own memory; a run's caller counts its evaluation
    )
    episodes = config.episodes
    optimizer = make_optimizer(lcfg)
    batch_size = lcfg.effective_batch
    # Uniforms of a step, by position: exploration, random action, next map, then (exploring
    # starts only) start-or-not and which free cell, then the replay draws.
    n_draws = 5 if lcfg.exploring_starts else 3
    if lcfg.exploring_starts:
        start_cells, start_counts = free_starts(bank)

    net = q_function(config, bank)
    world = learner_world(config, bank, net, cell_size)

    def init_one(key: jax.Array) -> TrainState:
        reset = world.reset if world.sensing else None
        return initial_state(key, config, bank, obs_size, optimizer, net.plan_values, reset)

    # A loop iteration is three vmapped phases: ``act`` (ε-greedy step, store the transition),
    # ``learn`` (one gradient update on a replayed batch, see ``learn_batch``) and ``record``
    # (episode bookkeeping).

    def act(ts: TrainState, active: jax.Array) -> Acted:
        # One random draw per step: exploration, random action, next map, replay sampling.
        key, k_step = jax.random.split(ts.key)
        u = jax.random.uniform(k_step, (n_draws + batch_size,))
        m = ts.map_index
        envp = env_params(bank, m)
        position = world.cell(ts.env)
        obs = world.observe(m, ts.env, ts.target_params)
        q = net.of_state(ts.params, ts.value_maps, m, position, obs)
        clock = ts.episode if lcfg.epsilon_unit == "episode" else ts.total_steps
        eps = epsilon_at(clock, lcfg)
        explore = u[0] < eps
        action = jnp.where(
            explore,
            jnp.minimum((u[1] * 6).astype(jnp.int32), 5),
            greedy_from_geometry(q, *world.geometry(m, ts.env), lcfg),
        ).astype(jnp.int32)

        res = world.step(envp, ts.env, action)
        next_position = world.cell(res.state)
        learn_reward = res.reward
        if lcfg.reward_shaping:
            goal = bank.goal[m]
            phi = shaping_potential(position, goal, lcfg.shaping_scale)
            phi_next = jnp.where(
                res.terminated, 0.0, shaping_potential(next_position, goal, lcfg.shaping_scale)
            )
            learn_reward = learn_reward + lcfg.gamma * phi_next - phi
        visits = ts.visits
        if lcfg.count_bonus:
            cell = (m, next_position[0], next_position[1], next_position[2])
            visits = visits.at[cell].add(active.astype(jnp.int32))
            count = jnp.maximum(visits[cell], 1).astype(jnp.float32)
            learn_reward = learn_reward + lcfg.count_bonus_scale / jnp.sqrt(count)
        next_valid, next_distance = world.geometry(m, res.state)
        item = rb.Transition(
            obs=obs,
            position=position,
            action=action,
            reward=learn_reward,
            next_obs=world.observe(m, res.state, ts.target_params),
            next_position=next_position,
            done=res.terminated,
            goal=res.outcome == core.OUTCOME_GOAL,
            map_index=m,
            next_valid=next_valid,
            next_distance=next_distance,
        )
        steps_done = ts.total_steps + 1
        do_update = (
            active & (steps_done >= lcfg.learning_starts) & (steps_done % lcfg.train_every == 0)
        )
        replay = ts.replay if lcfg.replay == "none" else rb.insert(ts.replay, item, active)
        return Acted(key, u, q, eps, res, item, replay, visits, do_update)

    def learn(ts: TrainState, acted: Acted, masked: bool) -> Learned:
        """One update; with ``masked``, a no-op (old values kept) where ``do_update`` is off."""
        replay = acted.replay
        if lcfg.replay == "none":
            data = jax.tree.map(lambda x: x[None], acted.item)
            weight = jnp.ones((1,), jnp.float32)
            index = None
        else:
            if lcfg.replay == "uniform":
                batch = rb.sample_uniform_from(replay, acted.u[n_draws:])
            else:
                beta = lcfg.per_beta + (1.0 - lcfg.per_beta) * jnp.minimum(
                    ts.episode.astype(jnp.float32) / episodes, 1.0
                )
                batch = rb.sample_prioritized_from(replay, acted.u[n_draws:], beta)
            data, weight, index = batch.data, batch.weight, batch.index
        targets = td_targets(
            ts.target_params,
            data.next_obs,
            data.reward,
            data.done,
            data.next_position,
            data.map_index,
            bank,
            lcfg,
            (data.next_valid, data.next_distance),
            ts.params,
            value_bounds,
            net.of_batch(ts.value_maps, data.map_index, data.next_position),
        )
        (_, info), grads = jax.value_and_grad(loss_fn, has_aux=True)(
            ts.params,
            ts.target_params,
            data.obs,
            data.action,
            targets,
            weight,
            lcfg,
            net.of_batch(ts.value_maps, data.map_index, data.position),
            net.l2,
        )
        deltas, opt_state = optimizer.update(grads, ts.opt_state, ts.params)
        if lcfg.final_lr_fraction < 1.0:
            scale = step_size_scale(ts.episode, episodes, lcfg)
            deltas = jax.tree.map(lambda d: d * scale, deltas)
        params = optax.apply_updates(ts.params, deltas)
        do_update = acted.do_update
        if masked:
            params = _where(do_update, params, ts.params)
            opt_state = _where(do_update, opt_state, ts.opt_state)
        if lcfg.replay == "prioritized":
            bonus = lcfg.goal_bonus * data.goal.astype(jnp.float32) if lcfg.goal_emphasis else 0.0
            replay = rb.update_priorities(
                replay,
                index,
                info.td_error,
                lcfg.per_alpha,
                lcfg.per_eps,
                bonus,
                do_update if masked else True,
            )
        updates = ts.updates + (do_update.astype(jnp.int32) if masked else 1)
        if lcfg.tau < 1.0:
            mixed = jax.tree.map(
                lambda p, t: lcfg.tau * p + (1.0 - lcfg.tau) * t, params, ts.target_params
            )
            target_params = _where(do_update, mixed, ts.target_params) if masked else mixed
        else:
            target_params = ts.target_params  # hard copies: in ``learn_batch``
        return Learned(
            params, target_params, opt_state, replay, updates, info.td_loss, ts.value_maps
        )

    def skip_learning(ts: TrainState, acted: Acted) -> Learned:
        return Learned(
            ts.params,
            ts.target_params,
            ts.opt_state,
            acted.replay,
            ts.updates,
            jnp.float32(0.0),
            ts.value_maps,
        )

    def learn_batch(ts: TrainState, acted: Acted) -> Learned:
        """``learn`` for every seed. With ``train_every`` > 1 most steps do not learn, so the
        update sits under a batch-level ``lax.cond``: skipped when no seed updates, unmasked
        when all do. With ``train_every`` = 1 (the paper's setting) it runs masked: there the
        cond's copies were measured to cost more than the masks they save."""
        do = acted.do_update
        masked = jax.vmap(lambda t, a: learn(t, a, masked=True))
        if lcfg.train_every == 1:
            learned = masked(ts, acted)
        else:
            unmasked = jax.vmap(lambda t, a: learn(t, a, masked=False))
            learned = jax.lax.cond(
                jnp.all(do),
                unmasked,
                lambda t, a: jax.lax.cond(jnp.any(do), masked, jax.vmap(skip_learning), t, a),
                ts,
                acted,
            )
        if lcfg.tau >= 1.0:  # hard copy every ``target_update`` updates
            sync = do & (learned.updates % lcfg.target_update == 0)
            learned = learned._replace(
                target_params=jax.vmap(_where)(sync, learned.params, learned.target_params)
            )
            if net.planner:  # the value maps follow the target parameters; planned only on a copy
                learned = learned._replace(
                    value_maps=jax.lax.cond(
                        jnp.any(sync),
                        lambda p, old: jax.vmap(_where)(sync, jax.vmap(net.plan_values)(p), old),
                        lambda p, old: old,
                        learned.target_params,
                        learned.value_maps,
                    )
                )
        return learned

    def record(ts: TrainState, acted: Acted, learned: Learned, active: jax.Array) -> TrainState:
        res, do_update = acted.res, acted.do_update
        totals = totals_after_step(ts.totals, res.reward, learned.td_loss, do_update, acted.q)
        done = res.terminated | res.truncated
        finish = active & done
        row = jnp.minimum(ts.episode, episodes - 1)
        metrics = write_episode(ts.metrics, row, finish, totals, acted.eps, res.outcome)
        m = ts.map_index
        u = acted.u
        next_map = jnp.minimum((u[2] * n_maps).astype(jnp.int32), n_maps - 1) if n_maps > 1 else m
        if world.sensing:  # the next episode's first scan: in step_all, only when one is due
            env = res.state
        else:
            fresh = core.reset(env_params(bank, next_map))
            if lcfg.exploring_starts:  # a random free cell instead of the map's start
                anywhere, use = exploring_start(u, next_map)
                fresh = fresh._replace(position=jnp.where(use, anywhere, fresh.position))
            env = _where(done, fresh, res.state)
        average = ts.average_params
        if average is not None:
            rate = lcfg.average_rate
            mixed = jax.tree.map(lambda a, p: (1.0 - rate) * a + rate * p, average, learned.params)
            average = _where(do_update, mixed, average)
        return TrainState(
            params=learned.params,
            target_params=learned.target_params,
            opt_state=learned.opt_state,
            replay=learned.replay,
            visits=acted.visits,
            env=_where(active, env, ts.env),
            map_index=jnp.where(active & done, next_map, m),
            key=jnp.where(active, acted.key, ts.key),
            total_steps=ts.total_steps + active.astype(jnp.int32),
            updates=learned.updates,
            episode=ts.episode + finish.astype(jnp.int32),
            totals=_where(active, _where(done, zero_totals(), totals), ts.totals),
            metrics=metrics,
            average_params=average,
            value_maps=learned.value_maps,
        )

    def exploring_start(u: jax.Array, next_map: jax.Array) -> tuple[jax.Array, jax.Array]:
        """The free cell an exploring start would begin on, and whether this episode does."""
        pick = jnp.minimum(
            (u[4] * start_counts[next_map]).astype(jnp.int32), start_counts[next_map] - 1
        )
        return start_cells[next_map, pick], u[3] < lcfg.exploring_start_prob

    def sensed_reset(ts: TrainState, acted: Acted, after: TrainState) -> object:
        """With a sensor: the next episode's state, its first scan taken from where it starts
        (``after.map_index`` is the next map of a seed whose episode ended), noise of its own."""
        fresh_map = env_params(bank, after.map_index)
        if lcfg.exploring_starts:
            anywhere, use = exploring_start(acted.u, after.map_index)
            fresh_map = with_start(fresh_map, jnp.where(use, anywhere, fresh_map.start))
        return world.reset(fresh_map, jax.random.fold_in(acted.key, ts.episode))

    def step_all(ts: TrainState, active: jax.Array) -> TrainState:
        """One loop iteration of every seed (``active`` (S,): which seeds still run)."""
        acted = jax.vmap(act)(ts, active)
        learned = learn_batch(ts, acted)
        after = jax.vmap(record)(ts, acted, learned, active)
        if not world.sensing:
            return after
        # A new episode's first scan costs a scan; under vmap a per-seed branch would take it
        # for every seed at every step, so it is taken batch-wide, only when one is due.
        due = active & (acted.res.terminated | acted.res.truncated)

        def begin(after: TrainState) -> TrainState:
            fresh = jax.vmap(sensed_reset)(ts, acted, after)
            return after._replace(env=jax.vmap(_where)(due, fresh, after.env))

        return jax.lax.cond(jnp.any(due), begin, lambda after: after, after)

    def run_until(state: TrainState, target: jax.Array) -> TrainState:
        target = jnp.minimum(target, episodes)

        def body(ts: TrainState) -> TrainState:
            return step_all(ts, ts.episode < target)

        return jax.lax.while_loop(lambda ts: jnp.any(ts.episode < target), body, state)

    def advance(state: TrainState, iterations: jax.Array) -> TrainState:
        def body(carry: tuple[jax.Array, TrainState]) -> tuple[jax.Array, TrainState]:
            i, ts = carry
            return i + 1, step_all(ts, ts.episode < episodes)

        def cond(carry: tuple[jax.Array, TrainState]) -> jax.Array:
            i, ts = carry
            return (i < iterations) & jnp.any(ts.episode < episodes)

        return jax.lax.while_loop(cond, body, (jnp.int32(0), state))[1]

    def greedy_q(state: TrainState, obs: jax.Array) -> jax.Array:
        return jax.vmap(lambda p: q_values(p, obs, lcfg.input_octaves))(state.params)

    return Trainer(
        config=config,
        init=jax.jit(jax.vmap(init_one)),
        run_until=jax.jit(run_until, compiler_options=SEED_EXACT_COMPILER_OPTIONS),
        advance=jax.jit(advance, compiler_options=SEED_EXACT_COMPILER_OPTIONS),
        greedy_q=jax.jit(greedy_q),
    )
