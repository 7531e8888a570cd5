"""The learning step by hand: the loss on a one-layer network, and Adam's first step on it."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from uavnav.learn import replay as rb
from uavnav.learn.config import train_config
from uavnav.learn.networks import Dense
from uavnav.learn.state import Stored
from uavnav.learn.update import learn, loss_and_gradients

from .tiny import TINY_OVERRIDES, empty_grid, one_seed

L2, GAMMA, LR = 0.01, 0.9, 1e-3
W = np.arange(24, dtype=np.float32).reshape(4, 6) / 24.0 - 0.5
B = np.linspace(-1.0, 1.0, 6, dtype=np.float32)
W_TARGET, B_TARGET = -0.5 * W, B[::-1].copy()
OBS = np.asarray([1.0, 0.0, 2.0, -1.0], np.float32)
NEXT_OBS = np.asarray([0.0, 1.0, 0.5, 0.0], np.float32)
ACTION, REWARD = 3, -1.0


def _setup():
    """The DQN without replay (its batch is the step's own transition) on a 4-input linear net."""
    overrides = [*TINY_OVERRIDES, f"learner.l2={L2}", f"learner.gamma={GAMMA}"]
    config = train_config("dqn", overrides=[*overrides, f"learner.learning_rate={LR}"])
    seed = one_seed(config, empty_grid())
    online = (Dense(jnp.asarray(W), jnp.asarray(B)),)
    target = (Dense(jnp.asarray(W_TARGET), jnp.asarray(B_TARGET)),)
    ts = seed.state._replace(
        params=online, target_params=target, opt_state=seed.optimizer.init(online)
    )
    item = rb.Transition(
        obs=jnp.asarray(OBS),
        position=jnp.zeros(3, jnp.int32),
        action=jnp.int32(ACTION),
        reward=jnp.float32(REWARD),
        next_obs=jnp.asarray(NEXT_OBS),
        next_position=jnp.asarray([1, 0, 0], jnp.int32),
        done=jnp.bool_(False),
        goal=jnp.bool_(False),
        map_index=jnp.int32(0),
        next_valid=jnp.ones(6, bool),
        next_distance=jnp.zeros(6, jnp.float32),
    )
    return config, seed, ts, Stored(item, None, None)


def _hand_td() -> float:
    target = REWARD + GAMMA * np.max(NEXT_OBS @ W_TARGET + B_TARGET)
    return float(target - (OBS @ W + B)[ACTION])


def test_the_loss_is_the_squared_td_error_plus_l2() -> None:
    config, seed, ts, stored = _setup()
    batch = _batch_of(stored)
    (total, info), _ = loss_and_gradients(
        ts, batch, jnp.ones(1), config.learner, seed.bank, seed.net, None
    )
    td = _hand_td()
    np.testing.assert_allclose(float(info.td_error[0]), td, rtol=1e-6)
    np.testing.assert_allclose(float(info.td_loss), td**2, rtol=1e-6)
    np.testing.assert_allclose(float(total), td**2 + L2 * np.sum(W**2), rtol=1e-6)


def test_one_update_is_adams_first_step_on_that_loss() -> None:
    config, seed, ts, stored = _setup()
    kw = dict(config=config, bank=seed.bank, net=seed.net, optimizer=seed.optimizer)
    # Without replay the step's draws (``acted``) are not read: its transition is the batch.
    learned = learn(ts, None, stored, jnp.bool_(True), True, value_bounds=None, **kw)
    td = _hand_td()
    np.testing.assert_allclose(float(learned.td_loss), td**2, rtol=1e-6)
    # d/dW [(t − (xW + b)_a)² + λ‖W‖²] = −2δ·x e_aᵀ + 2λW; d/db = −2δ·e_a (biases are free).
    grad_w = 2.0 * L2 * W
    grad_w[:, ACTION] -= 2.0 * td * OBS
    grad_b = np.zeros(6, np.float32)
    grad_b[ACTION] = -2.0 * td
    # Adam's first step is −lr·g/(|g| + ε): every weight moves, the bias only at the action.
    want_w = W - LR * grad_w / (np.abs(grad_w) + 1e-8)
    want_b = B - LR * grad_b / (np.abs(grad_b) + 1e-8)
    np.testing.assert_allclose(np.asarray(learned.params[0].w), want_w, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(np.asarray(learned.params[0].b), want_b, rtol=1e-5, atol=1e-7)
    assert int(learned.updates) == 1 and bool(learned.updated)


def test_a_seed_not_due_keeps_its_network() -> None:
    config, seed, ts, stored = _setup()
    kw = dict(config=config, bank=seed.bank, net=seed.net, optimizer=seed.optimizer)
    learned = learn(ts, None, stored, jnp.bool_(False), True, value_bounds=None, **kw)
    np.testing.assert_array_equal(learned.params[0].w, W)
    np.testing.assert_array_equal(learned.params[0].b, B)
    assert int(learned.updates) == 0 and not bool(learned.updated)


def _batch_of(stored: Stored) -> rb.Transition:
    return rb.Transition(*(jnp.asarray(x)[None] for x in stored.item))
