"""The world as the training loop meets it: the known map, or the map seen through a sensor.

The loop asks the same five questions of either (:class:`LearnerWorld`): a fresh episode's
state, one step, the cell the learner believes it is in, what the network reads there, and the
geometry the tie-break needs (which moves are valid, how far each lands from the goal). On the
known map these are today's functions, unchanged (``sensor.kind: none``, bit for bit). With a
sensor the state is :class:`~uavnav.mdp.unknown.UnknownState`: the TRUE map judges each step,
the cell is the ESTIMATED one, the network reads the belief (``belief_patch`` /
``belief_grid``), and the tie-break drops the moves the BELIEF calls blocked, never the ones
only the true map knows of.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from uavnav.learn.bank import MapBank
from uavnav.learn.belief_planner import belief_q, plan_inputs, q_from_inputs
from uavnav.learn.config import TrainConfig
from uavnav.learn.dqn import neighbour_geometry
from uavnav.learn.networks import apply_mlp, fourier_features
from uavnav.learn.planner import plan_spec
from uavnav.learn.q_function import QFunction
from uavnav.learn.tiebreak import goal_distances
from uavnav.mdp import core, unknown
from uavnav.mdp.belief import occupied
from uavnav.mdp.observations import belief_features
from uavnav.mdp.sensor import Sensor


class LearnerWorld(NamedTuple):
    """What the loop asks of the world (see the module docstring)."""

    sensing: bool
    """Whether the map is seen through a sensor (else it is known)."""
    reset: Callable[[core.EnvParams, jax.Array], Any]
    """(map, key) → the state at the map's start (the key draws sensor noise)."""
    step: Callable[[core.EnvParams, Any, jax.Array], core.StepResult]
    """(map, state, action) → the step's result, whose ``state`` is the world's next state."""
    cell: Callable[[Any], jax.Array]
    """state → the cell the learner believes it is in (int32 (3,))."""
    observe: Callable[[jax.Array, Any, Any], jax.Array]
    """(map index, state, target parameters) → what the network reads (the planner on a belief
    plans it with the target parameters; every other network ignores them)."""
    geometry: Callable[[jax.Array, Any], tuple[jax.Array, jax.Array]]
    """(map index, state) → validity (6,) and goal distance (6,) of the six moves."""


def believed_geometry(
    believed: jax.Array, cell: jax.Array, goal: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """The tie-break's geometry on the belief: a move is valid when it stays in the grid and its
    cell is not believed occupied (unknown cells count as free)."""
    target = cell[None, :] + core.MOVES_JAX
    inside, clipped = core.in_grid(target, believed.shape)
    blocked = believed[clipped[:, 0], clipped[:, 1], clipped[:, 2]]
    return inside & ~blocked, goal_distances(target, goal)


def learner_world(
    config: TrainConfig,
    bank: MapBank,
    net: QFunction,
    cell_size: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> LearnerWorld:
    """The world of ``config`` on ``bank`` (``cell_size``: the maps' cells, for the sensor)."""
    mcfg = config.mdp
    if config.sensor.kind == "none":
        return LearnerWorld(
            sensing=False,
            reset=lambda params, key: core.reset(params),
            step=lambda params, state, action: core.step(params, state, action, mcfg),
            cell=lambda state: state.position,
            observe=lambda m, state, params: net.observe(m, state.position),
            geometry=lambda m, state: neighbour_geometry(bank, m, state.position),
        )
    world = unknown.UnknownWorld(Sensor(config.sensor, cell_size), config.belief, mcfg)
    ocfg, octaves = config.observation, config.learner.input_octaves

    def step(params: core.EnvParams, state: Any, action: jax.Array) -> core.StepResult:
        after, result = unknown.step(world, params, state, action)
        return result._replace(state=after)

    def cell(state: Any) -> jax.Array:
        return unknown.estimated_cell(state, world)

    planner = config.learner.network == "planner"
    spec = plan_spec(config.learner, mcfg)
    beyond = config.learner.plan_unknown == "everywhere"

    def observe(m: jax.Array, state: Any, params: Any) -> jax.Array:
        believed = occupied(state.belief, world.belief)
        if planner:
            known = state.belief.known
            goal = bank.goal[m]
            return plan_inputs(params, believed, known, goal, cell(state), spec, beyond)
        obs = belief_features(believed, state.belief.known, cell(state), bank.goal[m], ocfg)
        return fourier_features(obs, octaves)

    def geometry(m: jax.Array, state: Any) -> tuple[jax.Array, jax.Array]:
        return believed_geometry(occupied(state.belief, world.belief), cell(state), bank.goal[m])

    return LearnerWorld(
        sensing=True,
        reset=lambda params, key: unknown.reset(world, params, key),
        step=step,
        cell=cell,
        observe=observe,
        geometry=geometry,
    )


def network_q(params: Any, obs: jax.Array, config: TrainConfig) -> jax.Array:
    """Q (6,) of what :attr:`LearnerWorld.observe` gave: the MLP's, or the planner's."""
    if config.learner.network == "planner":
        return q_from_inputs(params, obs, plan_spec(config.learner, config.mdp))
    return apply_mlp(params, obs)


def with_start(params: core.EnvParams, start: jax.Array) -> core.EnvParams:
    """The map with another start cell (exploring starts in the world with a sensor)."""
    return params._replace(start=start.astype(jnp.int32))


class SensingRollouts(NamedTuple):
    """Greedy episodes of each seed's network in the world with a sensor (leading axis S)."""

    steps: jax.Array
    """int32 (S,): moves made (``max_steps`` on a timeout)."""
    outcome: jax.Array
    """int32 (S,): an outcome code of :mod:`uavnav.mdp.core` (timeout when none ended it)."""
    paths: jax.Array
    """int32 (S, max_steps + 1, 3): the TRUE cells visited (the last repeated after the end)."""


def sensing_rollouts(
    params: Any,
    grid_params: core.EnvParams,
    config: TrainConfig,
    keys: jax.Array,
    cell_size: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> SensingRollouts:
    """Each seed's network (params stacked on axis 0) flies the map once from its start, greedy
    (the tie-break where the learner used it, on the belief), with the sensor noise of its key.
    The bank is the one map ``grid_params``; the network reads the belief alone."""
    from uavnav.learn.dqn import greedy_from_geometry

    bank = MapBank(grid_params.occupancy[None], grid_params.start[None], grid_params.goal[None])
    lcfg, limit = config.learner, config.mdp.max_steps
    world = learner_world(config, bank, None, cell_size)  # type: ignore[arg-type]
    zero = jnp.int32(0)

    def one(p: Any, key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        def body(carry: tuple, _: None) -> tuple[tuple, jax.Array]:
            state, done, steps, outcome = carry
            q = network_q(p, world.observe(zero, state, p), config)  # observe: the features
            action = greedy_from_geometry(q, *world.geometry(zero, state), lcfg)
            result = world.step(grid_params, state, action)
            ended = result.terminated | result.truncated
            state = jax.tree.map(lambda a, b: jnp.where(done, a, b), state, result.state)
            steps = steps + (~done).astype(jnp.int32)
            code = jnp.where(result.terminated, result.outcome, core.OUTCOME_TIMEOUT)
            outcome = jnp.where(done | ~ended, outcome, code)
            return (state, done | ended, steps, outcome), state.env.position

        start = world.reset(grid_params, key)
        init = (start, jnp.bool_(False), jnp.int32(0), jnp.int32(core.OUTCOME_TIMEOUT))
        (_, _, steps, outcome), cells = jax.lax.scan(body, init, None, length=limit)
        return steps, outcome, jnp.concatenate([grid_params.start[None], cells])

    steps, outcome, paths = jax.jit(jax.vmap(one))(params, keys)
    return SensingRollouts(steps, outcome, paths)


class LearnedNavigator:
    """A network trained with a sensor, deciding from a navigator's view of the belief (the
    ``uavnav navigate --policy RUN`` navigator): greedy, the tie-break where it trained with
    one, on the belief."""

    def __init__(self, params: Any, config: TrainConfig, label: str) -> None:
        from uavnav.learn.dqn import greedy_from_geometry
        from uavnav.learn.networks import q_values

        self.name = label
        lcfg, ocfg = config.learner, config.observation
        spec = plan_spec(lcfg, config.mdp)

        def act(
            blocked: jax.Array, known: jax.Array, cell: jax.Array, goal: jax.Array
        ) -> jax.Array:
            if lcfg.network == "planner":
                beyond = lcfg.plan_unknown == "everywhere"
                q = belief_q(params, blocked, known, goal, cell, spec, beyond)
            else:
                obs = belief_features(blocked, known, cell, goal, ocfg)
                q = q_values(params, obs, lcfg.input_octaves)
            return greedy_from_geometry(q, *believed_geometry(blocked, cell, goal), lcfg)

        self._act = jax.jit(act)

    def reset(self, shape: tuple[int, int, int], goal: tuple[int, int, int]) -> None:
        self._goal = jnp.asarray(goal, jnp.int32)
        # compile now, so that the first decision's time is the decision's, not XLA's
        empty = jnp.zeros(shape, bool)
        self._act(empty, empty, jnp.zeros(3, jnp.int32), self._goal).block_until_ready()

    def decide(self, view: Any) -> Any:
        """The network's move (shaped as :class:`~uavnav.plan.navigators.Decision`)."""
        action = int(self._act(view.blocked, view.known, jnp.asarray(view.cell), self._goal))
        return LearnedDecision(action, False, 0)


class LearnedDecision(NamedTuple):
    """A network's move: no search, so never a replan and no expansions."""

    action: int
    replanned: bool
    expansions: int
