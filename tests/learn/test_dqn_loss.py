"""The DQN pipeline's numbers by hand: Bellman targets, the loss with L2, ε, the potential."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.learn.bank import MapBank
from uavnav.learn.config import LearnerConfig
from uavnav.learn.dqn import (
    epsilon_at,
    loss_fn,
    return_bounds,
    shaping_potential,
    step_size_scale,
    td_targets,
)
from uavnav.learn.networks import Dense, apply_mlp, weight_l2
from uavnav.mdp.core import MDPConfig

# A 5×5×5 empty map with the goal at (0, 2, 2).
BANK = MapBank(
    occupancy=jnp.zeros((1, 5, 5, 5), dtype=bool),
    start=jnp.asarray([[4, 2, 2]], jnp.int32),
    goal=jnp.asarray([[0, 2, 2]], jnp.int32),
)


def table_network(rows: list[list[float]]) -> tuple[Dense, ...]:
    """A linear layer whose Q-values for the one-hot observation e_i are ``rows[i]``."""
    return (Dense(w=jnp.asarray(rows, jnp.float32), b=jnp.zeros(6, jnp.float32)),)


def targets_for(q_next, reward, done, next_position, cfg: LearnerConfig, bounds=None) -> np.ndarray:
    n = len(q_next)
    return np.asarray(
        td_targets(
            table_network(q_next),
            jnp.eye(n, dtype=jnp.float32),
            jnp.asarray(reward, jnp.float32),
            jnp.asarray(done),
            jnp.asarray(next_position, jnp.int32),
            jnp.zeros(n, jnp.int32),
            BANK,
            cfg,
            bounds=bounds,
        )
    )


def test_bellman_target_hand_worked() -> None:
    cfg = LearnerConfig(gamma=0.9)
    q_next = [[1.0, 3.0, 2.0, 0.0, 0.0, 0.0], [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]]
    got = targets_for(q_next, [-1.0, 100.0], [False, True], [[2, 2, 2], [1, 2, 2]], cfg)
    # −1 + 0.9·3 = 1.7; a terminal transition does not bootstrap: 100.
    np.testing.assert_allclose(got, [1.7, 100.0], rtol=1e-6)


def test_return_bounds_hand_worked() -> None:
    paper = MDPConfig()
    # −1 per step forever: −1/(1 − 0.99) = −100; the goal pays +100 once.
    assert return_bounds(paper, LearnerConfig(gamma=0.99), (5, 5, 5)) == pytest.approx(
        (-100.0, 100.0)
    )
    # γ = 0.5: looping costs −2, a collision −100 is still the lowest.
    assert return_bounds(paper, LearnerConfig(gamma=0.5), (5, 5, 5)) == pytest.approx(
        (-100.0, 100.0)
    )
    # Obstacles that do not end the episode are a per-step reward: −100/(1 − 0.5) = −200.
    soft = MDPConfig(obstacle_terminates=False)
    assert return_bounds(soft, LearnerConfig(gamma=0.5), (5, 5, 5))[0] == pytest.approx(-200.0)
    # A count bonus of 3 makes the best per-step reward +2: 2/(1 − 0.5) = 4 < 100.
    bonus = LearnerConfig(gamma=0.5, count_bonus=True, count_bonus_scale=3.0)
    assert return_bounds(paper, bonus, (5, 5, 5)) == pytest.approx((-100.0, 100.0))
    bonus = LearnerConfig(gamma=0.99, count_bonus=True, count_bonus_scale=3.0)
    assert return_bounds(paper, bonus, (5, 5, 5))[1] == pytest.approx(200.0)
    # Shaping widens both sides by k times the diagonal: 2·√(4² + 4² + 4²).
    shaped = LearnerConfig(gamma=0.99, reward_shaping=True, shaping_scale=2.0)
    reach = 2.0 * math.sqrt(48.0)
    assert return_bounds(paper, shaped, (5, 5, 5)) == pytest.approx((-100.0 - reach, 100.0 + reach))
    # γ = 1 with a negative step: no lower bound.
    assert return_bounds(paper, LearnerConfig(gamma=1.0), (5, 5, 5)) == (-math.inf, 100.0)


def test_bounded_targets_clip_only_what_no_return_can_reach() -> None:
    cfg = LearnerConfig(gamma=0.9)
    q_next = [[300.0] * 6, [50.0] * 6, [-500.0] * 6]
    reward = [-1.0, -1.0, -1.0]
    done = [False, False, False]
    cells = [[2, 2, 2], [1, 2, 2], [3, 2, 2]]
    free = targets_for(q_next, reward, done, cells, cfg)
    np.testing.assert_allclose(free, [269.0, 44.0, -451.0], rtol=1e-6)
    bounded = targets_for(q_next, reward, done, cells, cfg, bounds=(-100.0, 100.0))
    np.testing.assert_allclose(bounded, [100.0, 44.0, -100.0], rtol=1e-6)


def test_tiebreak_target_uses_the_tiebreak_action_not_the_argmax() -> None:
    # At (2, 2, 2): +row leads to (3, 2, 2), 3 from the goal; −row to (1, 2, 2), 1 from it.
    q_next = [[3.0, 2.5, 0.0, 0.0, 0.0, 0.0]]
    args = ([-1.0], [False], [[2, 2, 2]])
    plain = targets_for(q_next, *args, LearnerConfig(gamma=0.9))
    tied = targets_for(q_next, *args, LearnerConfig(gamma=0.9, tiebreak=True, tiebreak_delta=1.0))
    np.testing.assert_allclose(plain, [-1.0 + 0.9 * 3.0], rtol=1e-6)
    np.testing.assert_allclose(tied, [-1.0 + 0.9 * 2.5], rtol=1e-6)  # 1.25, not 1.7
    narrow = targets_for(q_next, *args, LearnerConfig(gamma=0.9, tiebreak=True, tiebreak_delta=0.4))
    np.testing.assert_allclose(narrow, plain, rtol=1e-6)  # 2.5 is outside δ = 0.4


# One input → two ReLU units → six Q-values, small enough to run by hand:
#   x = 2: hidden relu(2·[1, −1] + [0, 0.5]) = [2, 0];   Q = 2·row0 + b = [2, 2, 3, 4, 5, 6]
#   x = −1: hidden relu([−1, 1.5]) = [0, 1.5];           Q = 1.5·row1 + b = [4, 3, 3, 3, 3, 3]
NET = (
    Dense(w=jnp.asarray([[1.0, -1.0]]), b=jnp.asarray([0.0, 0.5])),
    Dense(
        w=jnp.asarray([[0.5, 1.0, 1.5, 2.0, 2.5, 3.0], [2.0] * 6]),
        b=jnp.asarray([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ),
)
OBS = jnp.asarray([[2.0], [-1.0]])
ACTION = jnp.asarray([2, 0], jnp.int32)
TARGET = jnp.asarray([5.0, 1.0])
WEIGHT = jnp.asarray([0.5, 1.0])


def test_network_forward_pass_hand_worked() -> None:
    np.testing.assert_allclose(
        apply_mlp(NET, OBS), [[2, 2, 3, 4, 5, 6], [4, 3, 3, 3, 3, 3]], rtol=1e-6
    )


def test_loss_is_weighted_td_plus_l2_of_weights_only() -> None:
    # δ = target − Q(s, a) = [5 − 3, 1 − 4] = [2, −3]; weighted mean (0.5·4 + 1·9) / 2 = 5.5.
    # Σ‖W‖² = (1 + 1) + 0.25·(1 + 4 + 9 + 16 + 25 + 36) + 6·4 = 48.75 (the biases would add 1.25).
    assert float(weight_l2(NET)) == pytest.approx(48.75)
    total, info = loss_fn(NET, NET, OBS, ACTION, TARGET, WEIGHT, LearnerConfig(l2=0.01))
    np.testing.assert_allclose(info.td_error, [2.0, -3.0], rtol=1e-6)
    assert float(info.td_loss) == pytest.approx(5.5)
    assert float(total) == pytest.approx(5.5 + 0.01 * 48.75)  # 5.9875, not 6.0
    plain, _ = loss_fn(NET, NET, OBS, ACTION, TARGET, WEIGHT, LearnerConfig(l2=0.0))
    assert float(plain) == pytest.approx(5.5)


def test_l2_gradient_is_two_lambda_w_on_weights_and_zero_on_biases() -> None:
    def grads(l2: float):
        return jax.grad(
            lambda p: loss_fn(p, NET, OBS, ACTION, TARGET, WEIGHT, LearnerConfig(l2=l2))[0]
        )(NET)

    with_l2, without = grads(0.01), grads(0.0)
    for layer, a, b in zip(NET, with_l2, without, strict=True):
        np.testing.assert_allclose(a.w - b.w, 2 * 0.01 * layer.w, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(a.b - b.b, 0.0, atol=1e-7)


def test_loss_gradient_does_not_flow_through_the_target() -> None:
    g = jax.grad(lambda t: loss_fn(NET, NET, OBS, ACTION, t, WEIGHT, LearnerConfig())[0])(TARGET)
    np.testing.assert_array_equal(g, 0.0)


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0, 1.0),
        (200, 0.01 + 0.99 * math.exp(-1.0)),  # 0.374200…
        (1000, 0.01 + 0.99 * math.exp(-5.0)),  # 0.016670…
        (100_000, 0.01),
    ],
)
def test_epsilon_schedule_values(t: int, expected: float) -> None:
    cfg = LearnerConfig(epsilon_start=1.0, epsilon_end=0.01, epsilon_decay=0.005)
    assert float(epsilon_at(jnp.int32(t), cfg)) == pytest.approx(expected, rel=1e-5)


def test_epsilon_schedule_other_endpoints() -> None:
    cfg = LearnerConfig(epsilon_start=0.5, epsilon_end=0.1, epsilon_decay=0.1)
    assert float(epsilon_at(jnp.int32(10), cfg)) == pytest.approx(0.1 + 0.4 * math.exp(-1.0))


def test_step_size_falls_linearly_to_its_final_fraction() -> None:
    cfg = LearnerConfig(final_lr_fraction=0.1)
    got = [float(step_size_scale(jnp.int32(e), 2000, cfg)) for e in (0, 500, 1000, 2000, 2500)]
    # 1 − 0.9·e/2000, held at 0.1 past the last episode
    np.testing.assert_allclose(got, [1.0, 0.775, 0.55, 0.1, 0.1], rtol=1e-6)
    assert float(step_size_scale(jnp.int32(1234), 2000, LearnerConfig())) == 1.0


def test_shaping_potential_hand_worked() -> None:
    # ‖(0, 0, 0) − (3, 4, 0)‖ = 5, so Φ = −2·5.
    phi = shaping_potential(jnp.asarray([0, 0, 0]), jnp.asarray([3, 4, 0]), 2.0)
    assert float(phi) == pytest.approx(-10.0)
    assert float(shaping_potential(jnp.asarray([3, 4, 0]), jnp.asarray([3, 4, 0]), 2.0)) == 0.0
