"""The tie-break among near-optimal actions, on hand-built Q-values."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.learn.tiebreak import (
    goal_distances,
    tiebreak_action,
    tiebreak_by_distance,
    tiebreak_with_visits,
)
from uavnav.maps.grid import MOVES

# Agent at (2, 2, 2), goal at (4, 2, 2): the six next cells are at distances
# +row 1, −row 3, +col √5, −col √5, +alt √5, −alt √5 from the goal.
POSITION = np.array([2, 2, 2])
GOAL = jnp.asarray([4, 2, 2], jnp.int32)
CELLS = jnp.asarray(POSITION + MOVES, jnp.int32)
ALL_VALID = jnp.ones(6, dtype=bool)

choose = jax.jit(tiebreak_action)


def pick(q, valid=ALL_VALID, delta=1.0, goal=GOAL) -> int:
    return int(choose(jnp.asarray(q, jnp.float32), CELLS, jnp.asarray(valid), goal, delta))


def test_exact_tie_goes_to_the_action_nearer_the_goal() -> None:
    assert pick([2.0, 5.0, 5.0, 5.0, 1.0, 1.0], delta=0.0) == 2  # √5 beats 3 (action 1)
    assert pick([5.0, 5.0, 0.0, 0.0, 0.0, 0.0], delta=0.0) == 0  # 1 beats 3


def test_near_tie_within_delta_prefers_the_goal_side() -> None:
    q = [9.2, 10.0, 3.0, 3.0, 3.0, 3.0]  # action 0 is 0.8 below the best, within δ = 1
    assert pick(q, delta=1.0) == 0
    assert pick(q, delta=0.5) == 1  # outside a smaller δ: plain best


def test_no_tie_keeps_the_argmax_even_if_another_action_is_nearer() -> None:
    assert pick([7.0, 10.0, 0.0, 0.0, 0.0, 0.0], delta=1.0) == 1


def test_invalid_near_optimal_actions_are_dropped() -> None:
    valid = np.ones(6, dtype=bool)
    valid[0] = False  # the goal-ward cell is an obstacle
    assert pick([9.5, 9.0, 10.0, 0.0, 0.0, 0.0], valid=valid, delta=1.0) == 2  # √5 beats 3


def test_all_near_optimal_invalid_falls_back_to_argmax() -> None:
    valid = np.array([False, False, True, True, True, True])
    assert pick([9.5, 10.0, 0.0, 0.0, 0.0, 0.0], valid=valid, delta=1.0) == 1


def test_equal_distances_resolve_to_the_lowest_index() -> None:
    # Actions 2..5 are all √5 from the goal.
    assert pick([0.0, 0.0, 4.0, 4.0, 4.0, 4.0], delta=0.0) == 2
    assert pick([0.0, 0.0, 3.5, 4.0, 4.0, 3.9], delta=1.0) == 2
    assert pick([0.0, 0.0, 1.0, 4.0, 4.0, 3.9], delta=1.0) == 3


def test_delta_zero_is_argmax_when_the_argmax_is_valid() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.normal(size=6)
        goal = jnp.asarray(rng.integers(0, 5, size=3), jnp.int32)
        assert pick(q, delta=0.0, goal=goal) == int(np.argmax(q))


@pytest.mark.parametrize("delta", [0.0, 0.5, 2.0])
def test_random_cases_match_a_brute_force_rule(delta: float) -> None:
    """The docstring's rule, spelled out with a sort, on random Q-values and validity."""
    rng = np.random.default_rng(int(delta * 10))
    # Quarter steps are exact in float32 and float64, so "within δ" has no rounding edge.
    for _ in range(200):
        q = rng.integers(-8, 8, size=6) / 4.0  # exact ties are common
        valid = rng.random(6) < 0.7
        goal = rng.integers(0, 5, size=3)
        near = [a for a in range(6) if q[a] >= q.max() - delta and valid[a]]
        dist = {a: float(np.linalg.norm(POSITION + MOVES[a] - goal)) for a in near}
        expected = min(near, key=lambda a: (dist[a], a)) if near else int(np.argmax(q))
        assert pick(q, valid=valid, delta=delta, goal=jnp.asarray(goal, jnp.int32)) == expected


# -- the rule with a per-episode visit memory ----------------------------------------------------

DIST = goal_distances(CELLS, GOAL)  # [1, 3, √5, √5, √5, √5]
choose_visits = jax.jit(tiebreak_with_visits)


def pick_visits(q, visits, valid=ALL_VALID, delta=1.0) -> int:
    return int(
        choose_visits(
            jnp.asarray(q, jnp.float32),
            jnp.asarray(valid),
            DIST,
            jnp.asarray(visits, jnp.int32),
            delta,
        )
    )


def test_a_visited_nearer_cell_loses_to_an_unvisited_farther_one() -> None:
    q = [5.0, 5.0, 5.0, 0.0, 0.0, 0.0]  # 0 (distance 1), 1 (3), 2 (√5) tie exactly
    assert pick_visits(q, [0, 0, 0, 0, 0, 0], delta=0.0) == 0
    assert pick_visits(q, [1, 0, 0, 0, 0, 0], delta=0.0) == 2  # √5 < 3 among the unvisited
    assert pick_visits(q, [1, 0, 1, 0, 0, 0], delta=0.0) == 1  # the farthest, but fresh
    assert pick_visits(q, [3, 2, 2, 0, 0, 0], delta=0.0) == 2  # fewest visits, then nearest


def test_equal_visits_fall_back_to_the_nearest_then_the_lowest_index() -> None:
    q = [4.0, 4.0, 4.0, 4.0, 4.0, 4.0]
    assert pick_visits(q, [2, 2, 2, 2, 2, 2], delta=0.0) == 0
    assert pick_visits(q, [5, 2, 1, 1, 1, 1], delta=0.0) == 2  # 2..5 tie at √5 and 1 visit
    assert pick_visits(q, [5, 2, 1, 3, 1, 1], delta=0.0) == 2


def test_visits_outside_the_near_optimal_set_do_not_matter() -> None:
    q = [10.0, 9.5, 0.0, 0.0, 0.0, 0.0]  # δ = 1: candidates are 0 and 1 only
    assert pick_visits(q, [1, 0, 0, 0, 0, 0]) == 1
    assert pick_visits(q, [1, 1, 0, 0, 0, 0]) == 0  # fresh cells 2..5 are not candidates
    assert pick_visits([10.0, 0.0, 0.0, 0.0, 0.0, 0.0], [9, 0, 0, 0, 0, 0]) == 0  # no tie


def test_invalid_actions_are_dropped_and_all_invalid_falls_back_to_argmax() -> None:
    q = [9.5, 10.0, 9.8, 0.0, 0.0, 0.0]
    valid = np.array([True, True, False, True, True, True])
    assert pick_visits(q, [1, 1, 0, 0, 0, 0], valid=valid) == 0  # unvisited 2 is blocked
    none_near = np.array([False, False, False, True, True, True])
    assert pick_visits(q, [0, 0, 0, 0, 0, 0], valid=none_near) == 1


def test_without_visits_it_is_the_plain_rule() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.integers(-8, 8, size=6) / 4.0
        valid = jnp.asarray(rng.random(6) < 0.7)
        expected = int(jax.jit(tiebreak_by_distance)(jnp.asarray(q, jnp.float32), valid, DIST, 1.0))
        assert pick_visits(q, [0] * 6, valid=valid) == expected


@pytest.mark.parametrize("delta", [0.0, 0.75, float("inf")])
def test_random_cases_match_a_sorted_visit_then_distance_key(delta: float) -> None:
    rng = np.random.default_rng(int(np.isinf(delta)) + int(4 * min(delta, 1.0)))
    dist = np.asarray(DIST)
    for _ in range(200):
        q = rng.integers(-8, 8, size=6) / 4.0
        valid = rng.random(6) < 0.7
        visits = rng.integers(0, 3, size=6)
        near = [a for a in range(6) if q[a] >= q.max() - delta and valid[a]]
        key = {a: (visits[a], dist[a], a) for a in near}
        expected = min(near, key=key.__getitem__) if near else int(np.argmax(q))
        assert pick_visits(q, visits, valid=valid, delta=delta) == expected
