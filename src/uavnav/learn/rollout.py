"""Greedy roll-outs of many networks on many maps in one compiled scan, and of the rule alone.

One roll-out serves every evaluation: a run's own map (eval.json, the learning-vs-rule probes),
held-out maps and compare's references. An episode is one ``lax.scan`` of ``max_steps`` steps
under ``vmap`` over seeds (the leading axis of the parameters) and maps. Each tie-break policy
can be judged plain and with a per-episode *visit memory* (the tie-break prefers the
least-visited candidate); :func:`rule_rollouts` is the reference that involves no learning, the
valid neighbour nearest the goal (δ = ∞). ``rule_agreements`` counts the moves in which a policy
did what the rule alone would have done.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.errors import ConfigError
from uavnav.learn.bank import MapBank, env_params
from uavnav.learn.config import LearnerConfig, TrainConfig
from uavnav.learn.dqn import neighbours
from uavnav.learn.networks import QParams, q_values
from uavnav.learn.planner import plan_spec, q_map
from uavnav.learn.tiebreak import goal_distances, tiebreak_by_distance, tiebreak_with_visits
from uavnav.mdp import core
from uavnav.mdp.core import MDPConfig
from uavnav.mdp.observations import ObservationConfig, observe


class RolloutBatch:
    """Greedy episodes of S networks on M maps: arrays of shape (S, M) (paths (S, M, T+1, 3))."""

    def __init__(
        self,
        outcome: np.ndarray,
        steps: np.ndarray,
        paths: np.ndarray,
        rule_agreements: np.ndarray,
    ) -> None:
        self.outcome = outcome
        """int: how each episode ended, :data:`~uavnav.mdp.core.OUTCOME_GOAL`, ``_OBSTACLE``
        (leaving the grid counts as one) or ``_TIMEOUT``; names in ``core.OUTCOME_NAMES``."""
        self.steps = steps
        """int: moves made until termination, or max_steps."""
        self.paths = paths
        """int: visited cells from the start; after the end the last cell repeats."""
        self.rule_agreements = rule_agreements
        """int: moves whose action is the one the rule alone (:func:`rule_action`, same visit
        memory) picks in that state; equal to ``steps`` when the learned Q never decided."""


def _tiebreak(
    q: jax.Array,
    valid: jax.Array,
    distance: jax.Array,
    visits: jax.Array | None,
    delta: float | jax.Array,
) -> jax.Array:
    """The paper's tie-break, ranked by visits first when ``visits`` is given."""
    if visits is None:
        return tiebreak_by_distance(q, valid, distance, delta)
    return tiebreak_with_visits(q, valid, distance, visits, delta)


def rule_action(valid: jax.Array, distance: jax.Array, visits: jax.Array | None) -> jax.Array:
    """The tie-break with δ = ∞, i.e. no learning: the valid neighbour nearest the goal (fewest
    visits first when ``visits`` is given); action 0 when no neighbour is valid."""
    return _tiebreak(jnp.zeros(6, jnp.float32), valid, distance, visits, jnp.inf)


def check_delta(delta: float | None) -> None:
    if delta is not None and not (delta >= 0):  # also refuses NaN
        raise ConfigError(f"delta (the tie-break's δ) must be ≥ 0 or inf, got {delta}")


class _Carry(NamedTuple):
    """What the rollout scan carries through one episode."""

    state: core.EnvState
    done: jax.Array
    outcome: jax.Array
    steps: jax.Array
    agreements: jax.Array
    visits: jax.Array
    """int32 (R, C, A) visit counts of this episode ((1, 1, 1) and unused without memory)."""


class _Rollout(NamedTuple):
    """What a compiled roll-out is built for: the arguments of :func:`_compiled_rollouts`."""

    learner: LearnerConfig | None
    observation: ObservationConfig
    mdp: MDPConfig
    visit_memory: bool
    tables: bool


def _choose(
    kind: _Rollout,
    q: jax.Array,
    valid: jax.Array,
    distance: jax.Array,
    visits: jax.Array | None,
    delta: jax.Array,
) -> jax.Array:
    """The greedy action: the argmax, or the tie-break (visits first with the memory)."""
    # The rule alone (learner None) is the tie-break on zero Q-values with δ = ∞.
    if kind.tables or (kind.learner is not None and not kind.learner.tiebreak):
        return jnp.argmax(q).astype(jnp.int32)
    return _tiebreak(q, valid, distance, visits, delta)


def _q_here(
    kind: _Rollout,
    p: Any,
    envp: core.EnvParams,
    planned: jax.Array | None,
    position: jax.Array,
) -> jax.Array:
    """Q (6,) at ``position``: from the planned (or given) Q-table, zeros for the rule alone,
    else the network on the observation."""
    if planned is not None:
        return planned[position[0], position[1], position[2]]
    if kind.learner is None:
        return jnp.zeros(6, jnp.float32)
    obs = observe(envp, position, kind.observation)
    return q_values(p, obs, kind.learner.input_octaves)


def _rollout_step(
    kind: _Rollout,
    p: Any,
    bank: MapBank,
    m: jax.Array,
    envp: core.EnvParams,
    planned: jax.Array | None,
    delta: jax.Array,
    c: _Carry,
) -> tuple[_Carry, jax.Array]:
    """One greedy step of an episode on map ``m`` (``envp``; frozen once it has ended), and the
    cell it is in after."""
    cells, valid = neighbours(bank, m, c.state.position)
    distance = goal_distances(cells, bank.goal[m])
    visits = None
    if kind.visit_memory:
        _, seen = core.in_grid(cells, bank.occupancy.shape[1:])
        visits = c.visits[seen[:, 0], seen[:, 1], seen[:, 2]]
    q = _q_here(kind, p, envp, planned, c.state.position)
    action = _choose(kind, q, valid, distance, visits, delta)
    agrees = action == rule_action(valid, distance, visits)
    res = core.step(envp, c.state, action, kind.mdp)
    live = ~c.done
    new_state = jax.tree.map(lambda a, b: jnp.where(live, a, b), res.state, c.state)
    pos = new_state.position
    visits_after = c.visits
    if kind.visit_memory:
        visits_after = c.visits.at[pos[0], pos[1], pos[2]].add(live.astype(jnp.int32))
    carry = _Carry(
        state=new_state,
        done=c.done | res.terminated,
        # an episode terminates at the goal or at an obstacle (off grid: one too)
        outcome=jnp.where(live & res.terminated, res.outcome, c.outcome),
        steps=c.steps + live.astype(jnp.int32),
        agreements=c.agreements + (live & agrees).astype(jnp.int32),
        visits=visits_after,
    )
    return carry, pos


def _episode(
    kind: _Rollout, p: Any, bank: MapBank, m: jax.Array, delta: jax.Array
) -> tuple[jax.Array, ...]:
    """One greedy episode of network ``p`` on map ``m``: outcome, steps, path, agreements."""
    envp = env_params(bank, m)
    grid_shape = bank.occupancy.shape[1:]
    planned = None
    if kind.tables:
        planned = p[m]
    elif kind.learner is not None and kind.learner.network == "planner":
        # one plan per map and seed
        planned = q_map(p, envp.occupancy, envp.goal, plan_spec(kind.learner, kind.mdp))
    start = envp.start.astype(jnp.int32)
    visits0 = jnp.zeros(grid_shape if kind.visit_memory else (1, 1, 1), jnp.int32)
    if kind.visit_memory:
        visits0 = visits0.at[start[0], start[1], start[2]].set(1)
    init = _Carry(
        core.reset(envp),
        jnp.bool_(False),
        jnp.int32(core.OUTCOME_TIMEOUT),
        jnp.int32(0),
        jnp.int32(0),
        visits0,
    )

    def body(c: _Carry, _: None) -> tuple[_Carry, jax.Array]:
        return _rollout_step(kind, p, bank, m, envp, planned, delta, c)

    last, positions = jax.lax.scan(body, init, None, kind.mdp.max_steps)
    path = jnp.concatenate([start[None], positions], axis=0)
    return last.outcome, last.steps, path, last.agreements


@functools.lru_cache(maxsize=16)
def _compiled_rollouts(
    learner: LearnerConfig | None,
    observation: ObservationConfig,
    mdp: MDPConfig,
    visit_memory: bool,
    tables: bool = False,
) -> Callable[[Any, MapBank, jax.Array], tuple[jax.Array, ...]]:
    """``run(params, bank, delta)``: one compiled scan of ``mdp.max_steps`` steps under vmap
    over params (leading axis) and maps. ``learner`` None: the rule alone (no network), or with
    ``tables`` the argmax of given Q-tables (params (S, M, R, C, A, 6)). Cached, so evaluating
    several policies or runs with one config compiles once."""
    kind = _Rollout(learner, observation, mdp, visit_memory, tables)

    def run(params: Any, bank: MapBank, delta: jax.Array) -> tuple[jax.Array, ...]:
        maps = jnp.arange(bank.occupancy.shape[0])
        return jax.vmap(lambda p: jax.vmap(lambda m: _episode(kind, p, bank, m, delta))(maps))(
            params
        )

    return jax.jit(run)


def _rollouts(
    learner: LearnerConfig | None,
    observation: ObservationConfig,
    mdp: MDPConfig,
    params: Any,
    bank: MapBank,
    delta: float,
    visit_memory: bool,
    tables: bool = False,
) -> RolloutBatch:
    run = _compiled_rollouts(learner, observation, mdp, visit_memory, tables)
    result = jax.device_get(run(params, bank, jnp.float32(delta)))
    outcome, steps, paths, agreements = (np.asarray(x) for x in result)
    return RolloutBatch(outcome, steps, paths, agreements)


def greedy_rollouts(
    params: QParams,
    bank: MapBank,
    config: TrainConfig,
    *,
    visit_memory: bool = False,
    delta: float | None = None,
) -> RolloutBatch:
    """Every seed's greedy episode on every map of ``bank``, in one compiled scan.

    Same rules as :func:`uavnav.learn.evaluate.greedy_rollout` (tie-break where the learner uses
    it; an episode ends at the goal, at an obstacle when that terminates, or after max_steps).

    ``delta`` replaces the learner's tie-break δ (``inf``: the rule alone decides among the valid
    actions). ``visit_memory`` ranks the tie-break's candidates by
    :func:`~uavnav.learn.tiebreak.tiebreak_with_visits`: each episode counts the visits of every
    cell, the start once at reset, then the cell the agent is in after each move, so a move that
    leaves it in place (off the grid with ``out_of_grid="stay"``, or into an obstacle that does
    not terminate) counts its cell again. (Such a move only happens as the tie-break's argmax
    fallback, which then repeats until max_steps, so those counts never change a decision.)
    The memory acts only where the tie-break does: a learner without it (``learner.tiebreak``
    false) takes the argmax either way.
    """
    check_delta(delta)
    lcfg = config.learner
    d = lcfg.tiebreak_delta if delta is None else delta
    memory = visit_memory and lcfg.tiebreak
    return _rollouts(lcfg, config.observation, config.mdp, params, bank, d, memory)


def rule_rollouts(bank: MapBank, mdp: MDPConfig, *, visit_memory: bool = False) -> RolloutBatch:
    """The reference that involves no learning: :func:`rule_action` at every step, on every map
    (arrays of shape (1, M)); ``visit_memory`` as in :func:`greedy_rollouts`."""
    dummy = jnp.zeros(1)  # one "seed", no network
    return _rollouts(None, ObservationConfig(), mdp, dummy, bank, math.inf, visit_memory)


def table_rollouts(q: np.ndarray, bank: MapBank, mdp: MDPConfig) -> RolloutBatch:
    """Greedy roll-outs of fixed Q-tables ``q`` (M, R, C, A, 6), one per map of ``bank``: the
    argmax at every step, ties to the lower action index, no tie-break (arrays of shape (1, M)).
    For references that plan instead of learning (:mod:`uavnav.learn.mdp_planning`)."""
    tables = jnp.asarray(q, jnp.float32)[None]
    return _rollouts(None, ObservationConfig(), mdp, tables, bank, 0.0, False, tables=True)
