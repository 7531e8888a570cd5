"""The converged solver's passes run on V laid out with the pass's axis leading
(:func:`uavnav.learn.fixed_point.pass_order`): the same arithmetic per cell as a pass that moves
every array's axis to the front and back again, so the same values bit for bit."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.learn.fixed_point import (
    NO_MOVE,
    _neighbour,
    _off_grid,
    border_mask,
    lower_bound,
    pass_order,
    relayout,
    solve,
)
from uavnav.learn.planner import PlannerParams, PlanSpec, cell_terms


def _reference_pass(value, reward, gain, off, axis: int, step: int) -> jax.Array:
    """The pass as first written: along ``axis`` of the grid's own layout, every array's axis
    moved to the front for the scan and back."""
    entry = reward + gain * value
    others = off
    for ax in range(value.ndim):
        for s in (1, -1):
            if ax == axis and s == -step:
                continue
            others = jnp.maximum(others, _neighbour(entry, ax, s, NO_MOVE))
    best_entry = reward + gain * others
    planes = tuple(jnp.moveaxis(x, axis, 0) for x in (best_entry, reward, gain, others))

    def plane(before, x):
        best_entry, r, g, others = x
        return jnp.maximum(best_entry, r + g * before), jnp.maximum(others, before)

    first = jnp.full(planes[0].shape[1:], NO_MOVE, jnp.float32)
    _, new = jax.lax.scan(plane, first, planes, reverse=step < 0)
    return jnp.moveaxis(new, 0, axis)


def _reference_solve(reward, carry, stay, gamma, stays, tolerance, max_rounds):
    """:func:`solve` with :func:`_reference_pass`."""
    reward = reward.astype(jnp.float32)
    gain = (gamma * carry).astype(jnp.float32)
    border = border_mask(reward.shape)

    def body(state):
        value, rounds, _ = state
        new = value
        for axis in range(value.ndim):
            for step in (1, -1):
                off = jnp.where(border, _off_grid(stay, gamma, stays, new), NO_MOVE)
                new = _reference_pass(new, reward, gain, off, axis, step)
        return new, rounds + 1, jnp.max(jnp.abs(new - value))

    def go_on(state):
        return (state[1] < max_rounds) & (state[2] > tolerance)

    start = lower_bound(reward, gain, stay, gamma, stays)
    state = (start, jnp.int32(0), jnp.float32(jnp.inf))
    return jax.lax.while_loop(go_on, body, state)


@pytest.mark.parametrize(
    ("seed", "shape", "stays"),
    [(0, (9, 7, 5), True), (1, (6, 11, 4), False), (2, (5, 5, 13), True), (3, (8, 3, 6), False)],
)
def test_leading_axis_passes_equal_the_moved_axis_reference_bit_for_bit(seed, shape, stays):
    """Random rewards with obstacles (−115 and κ 0.3) and a goal, uneven grid sides, off-grid
    moves staying or ending: the solved values, the rounds and the last change are equal."""
    rng = np.random.default_rng(seed)
    wall = rng.random(shape) < 0.2
    reward = np.where(wall, -115.0, rng.normal(1.2, 0.3, shape)).astype(np.float32)
    carry = np.where(wall, 0.3, rng.uniform(0.9, 0.98, shape)).astype(np.float32)
    goal = tuple(int(rng.integers(n)) for n in shape)
    reward[goal], carry[goal] = 60.0, 0.43
    args = (jnp.asarray(reward), jnp.asarray(carry), jnp.float32(-1.0), 0.99, stays, 1e-4, 64)
    got = jax.jit(solve, static_argnums=(3, 4, 5, 6))(*args)
    want = jax.jit(_reference_solve, static_argnums=(3, 4, 5, 6))(*args)
    assert int(got.rounds) == int(want[1]) > 1
    assert bool(jnp.array_equal(got.value, want[0]))
    assert bool(jnp.array_equal(got.change, want[2]))


def test_pass_order_puts_the_pass_axis_first_and_the_longest_other_axis_innermost() -> None:
    assert pass_order(0, (487, 187, 39)) == (0, 2, 1)
    assert pass_order(1, (487, 187, 39)) == (1, 2, 0)
    assert pass_order(2, (487, 187, 39)) == (2, 1, 0)
    assert pass_order(2, (60, 60, 30)) == (2, 0, 1)  # ties in grid order
    for order in (pass_order(a, (5, 9, 7)) for a in range(3)):
        for to in (pass_order(a, (5, 9, 7)) for a in range(3)):
            x = jnp.transpose(jnp.zeros((5, 9, 7)), order)
            want = tuple((5, 9, 7)[a] for a in to)
            assert jnp.transpose(x, relayout(order, to)).shape == want


def _same(reward, carry, stays: bool, tolerance: float = 1e-4) -> jax.Array:
    """Solve with :func:`solve` and :func:`_reference_solve`; assert the same bits; V."""
    args = (jnp.asarray(reward), jnp.asarray(carry), jnp.float32(-1.0), 0.99, stays, tolerance)
    got = jax.jit(solve, static_argnums=(3, 4, 5, 6))(*args, 500)
    want = jax.jit(_reference_solve, static_argnums=(3, 4, 5, 6))(*args, 500)
    assert int(got.rounds) == int(want[1]) < 500
    assert bool(jnp.array_equal(got.value, want[0]))
    assert bool(jnp.array_equal(got.change, want[2]))
    return got.value


@pytest.mark.slow
def test_with_a_pocket_and_the_unknown_channel_the_values_equal_the_reference() -> None:
    """A 3³-kernel planner's terms (random weights) of a random belief map (the unknown
    channel) with a walled pocket the goal is outside of, moves off the grid ending the
    episode: the same values, rounds and last change, bit for bit, as the reference solve, and
    every value finite."""
    stays = False
    rng = np.random.default_rng(0)
    shape = (12, 10, 6)
    occ = rng.random(shape) < 0.15
    occ[5:10, 4:9, 1:5] = True
    occ[6:9, 5:8, 2:4] = False  # the pocket
    goal = (0, 0, 0)
    occ[goal] = False
    params = PlannerParams(
        jnp.asarray(rng.normal(0.0, 0.4, (3, 3, 3, 4, 2)), jnp.float32),
        jnp.asarray([-0.01, 0.3], jnp.float32),
        jnp.float32(-0.01),
    )
    spec = PlanSpec(gamma=0.99, iterations=500, stays=stays, unit=100.0, solver="converged")
    unknown = jnp.asarray(rng.random(shape) < 0.3)
    reward, carry = cell_terms(params, jnp.asarray(occ), jnp.asarray(goal), spec, unknown)
    value = _same(reward, carry, stays)
    assert np.isfinite(np.asarray(value)).all()


@pytest.mark.slow
def test_the_far_end_of_a_serpentine_gets_its_value_bit_for_bit() -> None:
    """A corridor winding through 8 walls (each turn another round): the same bits as the
    reference, and the far end's value is the goal's discounted return, far above its lower
    bound."""
    shape = (17, 9, 2)
    wall = np.zeros(shape, bool)
    for row in range(1, 17, 2):
        wall[row] = True
        wall[row, 8 if row % 4 == 1 else 0] = False  # the gap, at alternate ends
    reward = np.where(wall, -115.0, -1.0).astype(np.float32)
    carry = np.where(wall, 0.3, 1.0).astype(np.float32)
    reward[0, 0, 0], carry[0, 0, 0] = 100.0, 0.0
    value = _same(reward, carry, True, 1e-3)
    moves = 9 * 8 + 16  # (16, 8, 0) to the goal: along 9 rows, 16 moves up
    want = -(1 - 0.99 ** (moves - 1)) / 0.01 + 0.99 ** (moves - 1) * 100.0
    assert float(value[16, 8, 0]) == pytest.approx(want, abs=0.05)
    assert want > -50.0  # the lower bound there is −100: bouncing between free cells
