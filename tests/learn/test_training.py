"""The compiled trainer: determinism, seed independence, chunking, retraces, learning."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.learn.bank import map_bank
from uavnav.learn.config import TrainConfig, train_config
from uavnav.learn.dqn import epsilon_at
from uavnav.learn.evaluate import greedy_rollout
from uavnav.learn.initial_state import seed_keys
from uavnav.learn.state import TrainState
from uavnav.learn.train import make_train
from uavnav.learn.trainer import Trainer
from uavnav.plan.astar import astar

from .tiny import MAX_STEPS, TINY_OVERRIDES, assert_unshaped_returns, empty_grid

#: Trains or runs whole commands: `make test-slow` (and .ci/run) runs these.
pytestmark = pytest.mark.slow

EPISODES = 200  # the metric arrays' length; most tests only run the first CHUNK episodes
CHUNK = 20
HALF = CHUNK // 2  # alone-vs-batch runs this far: float noise diverges paths by episode ~23
SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def config() -> TrainConfig:
    # One-hot observations: on this 48-cell map they make the network a table, which learns
    # the optimal path reliably in a few hundred episodes.
    return train_config(
        "proposed",
        overrides=[*TINY_OVERRIDES, "observation.kind=onehot"],
        episodes=EPISODES,
        seeds=list(SEEDS),
    )


@pytest.fixture(scope="module")
def trainer(config: TrainConfig) -> Trainer:
    return make_train(config, map_bank(empty_grid()))


@pytest.fixture(scope="module")
def first_chunk(trainer: Trainer) -> TrainState:
    state = trainer.run_until(trainer.init(seed_keys(SEEDS)), jnp.int32(CHUNK))
    return jax.block_until_ready(state)


def assert_trees_equal(a: object, b: object) -> None:
    for i, (x, y) in enumerate(zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)):
        np.testing.assert_array_equal(x, y, err_msg=f"leaf {i}")


def metrics_of(state: TrainState, seed_index: int) -> dict[str, np.ndarray]:
    return {k: np.asarray(v[seed_index]) for k, v in state.metrics._asdict().items()}


def test_same_seed_gives_the_same_run(trainer: Trainer, first_chunk: TrainState) -> None:
    again = trainer.run_until(trainer.init(seed_keys(SEEDS)), jnp.int32(CHUNK))
    assert_trees_equal(again, first_chunk)
    # Every seed finished exactly CHUNK episodes and recorded them; the rest stay empty.
    np.testing.assert_array_equal(first_chunk.episode, CHUNK)
    steps = np.asarray(first_chunk.metrics.steps)
    assert np.all(steps[:, :CHUNK] >= 1) and np.all(np.isnan(steps[:, CHUNK:]))
    np.testing.assert_array_equal(first_chunk.total_steps, steps[:, :CHUNK].sum(axis=1))


def test_different_seeds_give_different_networks_and_runs(
    trainer: Trainer, first_chunk: TrainState
) -> None:
    start = trainer.init(seed_keys(SEEDS))
    w = np.asarray(start.params[0].w)
    for i in range(len(SEEDS)):
        for j in range(i):
            assert not np.array_equal(w[i], w[j]), f"seeds {SEEDS[i]} and {SEEDS[j]} share a net"
    steps = np.asarray(first_chunk.metrics.steps)[:, :CHUNK]
    assert len({tuple(row) for row in steps}) == len(SEEDS)
    # Target network starts as a copy of the online one.
    assert_trees_equal(start.target_params, start.params)


@pytest.fixture(scope="module")
def half_chunk(trainer: Trainer) -> TrainState:
    return trainer.run_until(trainer.init(seed_keys(SEEDS)), jnp.int32(HALF))


@pytest.fixture(scope="module")
def alone(trainer: Trainer) -> TrainState:
    """Seed 1 trained on its own (a batch of one: the same program at another vmap width)."""
    return trainer.run_until(trainer.init(seed_keys([SEEDS[1]])), jnp.int32(HALF))


def test_a_seed_alone_equals_the_same_seed_in_a_batch_exactly(
    half_chunk: TrainState, alone: TrainState
) -> None:
    batch, solo = metrics_of(half_chunk, 1), metrics_of(alone, 0)
    for name in batch:
        np.testing.assert_array_equal(solo[name], batch[name], err_msg=f"metric {name}")
    for a, b in zip(jax.tree.leaves(alone.params), jax.tree.leaves(half_chunk.params), strict=True):
        np.testing.assert_array_equal(a[0], b[1])


def test_alone_and_batched_stay_identical_over_many_episodes(trainer: Trainer) -> None:
    # With XLA:CPU's default YNNPACK fusions (see SEED_EXACT_COMPILER_OPTIONS) this seed's
    # proposed run left the batched one at its first update.
    alone = trainer.run_until(trainer.init(seed_keys([SEEDS[1]])), jnp.int32(60))
    batch = trainer.run_until(trainer.init(seed_keys(SEEDS)), jnp.int32(60))
    solo, batched = metrics_of(alone, 0), metrics_of(batch, 1)
    for name in batched:
        np.testing.assert_array_equal(solo[name], batched[name], err_msg=f"metric {name}")
    assert int(alone.episode[0]) == 60 and alone.episode.shape == (1,)


def test_run_until_in_two_chunks_equals_one_call_without_recompiling(
    trainer: Trainer, first_chunk: TrainState, half_chunk: TrainState
) -> None:
    compiled = trainer.run_until._cache_size()
    halves = trainer.run_until(half_chunk, jnp.int32(CHUNK))
    trainer.run_until(half_chunk, jnp.int32(15))  # a target never used before
    assert trainer.run_until._cache_size() == compiled, "a new episode target recompiled"
    assert_trees_equal(halves, first_chunk)
    # A target below where the seeds are is a no-op.
    assert_trees_equal(trainer.run_until(first_chunk, jnp.int32(5)), first_chunk)


def test_recorded_epsilon_follows_the_schedule(
    config: TrainConfig, first_chunk: TrainState
) -> None:
    expected = epsilon_at(jnp.arange(CHUNK), config.learner)
    for i in range(len(SEEDS)):
        np.testing.assert_allclose(first_chunk.metrics.epsilon[i, :CHUNK], expected, rtol=1e-6)


def test_recorded_rewards_are_the_mdp_returns(first_chunk: TrainState) -> None:
    m = jax.tree.map(np.asarray, first_chunk.metrics)
    reward, steps, success = m.reward[:, :CHUNK], m.steps[:, :CHUNK], m.success[:, :CHUNK]
    assert_unshaped_returns(reward, steps, success, MAX_STEPS)
    # No obstacles on this map: an episode without the goal is a truncation at max_steps.
    np.testing.assert_array_equal(reward[success == 0], -MAX_STEPS)
    # Loss is NaN exactly while no update has happened (learning_starts = 64 steps).
    before = np.cumsum(steps, axis=1) - steps < 64
    assert np.all(np.isnan(m.loss[:, 0])) and np.all(np.isfinite(m.loss[:, :CHUNK][~before]))


def test_learner_finds_the_optimal_path_on_a_tiny_map(
    config: TrainConfig, trainer: Trainer, first_chunk: TrainState
) -> None:
    grid = empty_grid()
    optimal = astar(grid).steps
    assert optimal == 8
    done = trainer.run_until(first_chunk, jnp.int32(EPISODES))
    assert np.asarray(done.metrics.success)[:, -50:].mean() > 0.8  # ε ≈ 0.03 by then
    for i, seed in enumerate(SEEDS):
        roll = greedy_rollout(jax.tree.map(lambda x, i=i: x[i], done.params), grid, config)
        assert roll.outcome == "goal", f"seed {seed}: {roll.outcome} after {roll.steps} steps"
        assert roll.steps == optimal, f"seed {seed}: {roll.steps} steps, A* needs {optimal}"
        assert np.all(np.abs(np.diff(roll.path, axis=0)).sum(axis=1) == 1)


def test_shaping_is_in_the_learning_signal_only(first_chunk: TrainState) -> None:
    cfg = train_config("dqn-rs", overrides=list(TINY_OVERRIDES), episodes=8, seeds=[0])
    state = make_train(cfg, map_bank(empty_grid())).train(seed_keys(cfg.seeds))
    m = jax.tree.map(np.asarray, state.metrics)
    # metrics.csv's reward: integers of the MDP, matching each episode's length and outcome.
    assert_unshaped_returns(m.reward, m.steps, m.success, MAX_STEPS)
    # Episode 1 is pure exploration (ε = 1) on seed 0's keys, for any learner: the same walk
    # and the same return as the unshaped proposed learner's seed 0.
    assert m.steps[0, 0] == first_chunk.metrics.steps[0, 0]
    assert m.reward[0, 0] == first_chunk.metrics.reward[0, 0]
    # The replay buffer holds r + γΦ(s′) − Φ(s), Φ = −k‖s − goal‖, Φ = 0 after termination.
    data = jax.tree.map(lambda x: np.asarray(x[0]), state.replay.data)
    n = int(state.replay.size[0])
    goal, k, gamma = np.array(empty_grid().goal), cfg.learner.shaping_scale, cfg.learner.gamma
    phi = -k * np.linalg.norm(data.position[:n] - goal, axis=1)
    phi_next = np.where(
        data.done[:n], 0.0, -k * np.linalg.norm(data.next_position[:n] - goal, axis=1)
    )
    env_reward = np.where(data.goal[:n], 100.0, -1.0)  # no obstacles on this map
    np.testing.assert_allclose(data.reward[:n], env_reward + gamma * phi_next - phi, atol=1e-4)
    assert np.any(np.abs(data.reward[:n] - np.round(data.reward[:n])) > 0.01)


def test_learning_every_second_step_is_exact_alone_batched_and_chunked() -> None:
    # train_every > 1 puts the update under a batch-level cond (skipped, unmasked or masked
    # by which seeds update): every path must give each seed the same bits.
    cfg = train_config(
        "proposed",
        overrides=[*TINY_OVERRIDES, "observation.kind=onehot", "learner.train_every=2"],
        episodes=40,
        seeds=list(SEEDS),
    )
    trainer = make_train(cfg, map_bank(empty_grid()))
    batch = trainer.run_until(trainer.init(seed_keys(SEEDS)), jnp.int32(40))
    alone = trainer.run_until(trainer.init(seed_keys([SEEDS[1]])), jnp.int32(40))
    solo, batched = metrics_of(alone, 0), metrics_of(batch, 1)
    for name in batched:
        np.testing.assert_array_equal(solo[name], batched[name], err_msg=f"metric {name}")
    assert np.all(np.isfinite(batched["loss"][-10:]))  # it did learn
    # Chunks whose ends freeze different seeds at different times (the masked branch).
    chunked = trainer.run_until(trainer.init(seed_keys(SEEDS)), jnp.int32(13))
    chunked = trainer.run_until(chunked, jnp.int32(40))
    assert_trees_equal(chunked, batch)
