"""A value-iteration network (VIN, Tamar et al. 2016): a Q-function that plans on the whole map.

An MLP on a local patch cannot see the far side of a cup it is walking into. This network
reads the whole occupancy grid and the goal, and computes its Q-values by planning:

1. a small 3D convolution (``plan_kernel`` cells wide) of three input channels — obstacle,
   goal, outside the grid — gives every cell a learned reward ``r(c)`` for entering it and a
   learned continuation ``κ(c) = σ(·)`` (how much of the value beyond the cell counts: 0 where
   an episode ends);
2. ``plan_iterations`` sweeps of value iteration over the six moves (or, with
   ``plan_solver = "converged"``, value iteration to its fixed point, :mod:`.fixed_point`):
   ``W(c) = r(c) + γ·κ(c)·V(c)`` is the value of entering ``c``, and
   ``Q_a(c) = W(c + a)`` — for a move off the grid ``stay + γ·V(c)`` (``out_of_grid="stay"``:
   the agent stays, ``stay`` a learned reward) or ``stay`` alone (``"obstacle"``: it ends) —
   and ``V(c) = max_a Q_a(c)``;
3. ``Q(s, ·)`` is read at the agent's cell.

What is built in: the six moves and where they lead (the MDP's transition model), and value
iteration. What is learned, by the same DQN updates as every other network: what entering a
cell pays and whether an episode goes on there — nothing in the network says that obstacles
are bad or the goal good until the TD targets teach it. With the MDP's own rewards (−1, −100
and +100; κ 0 at obstacles and the goal) the sweeps give the MDP's optimal Q for every cell
within ``plan_iterations`` moves of the goal.

Training (:func:`uavnav.learn.train.make_train` with ``learner.network = "planner"``): the
planner's value maps V of every training map under the *target* parameters are kept in the
training state and recomputed at every target copy (:func:`value_maps`); between copies a Q-value
is one look-up, ``Q_θ(s, a) = r_θ(s′) + γ·κ_θ(s′)·V̄(s′)`` with ``s′`` the cell the move leads
to, so an update costs about as much as the MLP's and the gradient reaches θ through the cell
entered (the one-step gradient of fixed-point models, instead of back-propagating through every
sweep). Greedy roll-outs plan afresh with the final parameters (:func:`q_map`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from uavnav.learn.fixed_point import solve
from uavnav.mdp.core import MOVES_JAX, in_grid

#: Input channels of the convolution: obstacle, goal, outside the grid.
CHANNELS = 3
#: With a sensor (:mod:`uavnav.learn.belief_planner`) a fourth: the cell is unknown (never seen);
#: the obstacle channel is then the belief's "believed occupied".
BELIEF_CHANNELS = 4

#: Scale of the continuation logit: a kernel weight of 1 moves κ from ½ to σ(10) ≈ 1.
LOGIT_UNIT = 10.0


class PlannerParams(NamedTuple):
    """The learned part of the value-iteration network."""

    kernel: jax.Array
    """(k, k, k, CHANNELS, 2): output channel 0 the reward of entering a cell (in units of
    :attr:`PlanSpec.unit`), 1 the logit of its continuation κ (in units of 1/LOGIT_UNIT)."""
    bias: jax.Array
    """(2,)."""
    stay: jax.Array
    """() reward of a move off the grid (in units of :attr:`PlanSpec.unit`)."""


class PlanSpec(NamedTuple):
    """The fixed (not learned) side of planning, from the learner and MDP configs."""

    gamma: float
    iterations: int
    """Value-iteration sweeps."""
    stays: bool
    """A move off the grid leaves the agent where it is (``out_of_grid="stay"``), else it ends
    the episode."""
    unit: float
    """Reward of a unit kernel output: the largest reward the MDP pays in size, so the learned
    weights are of order 1 whatever the reward scale (Adam moves a weight by about its
    learning rate per update)."""
    solver: str = "sweeps"
    """"sweeps": ``iterations`` Jacobi sweeps from V = 0 (a cell farther than that from the goal
    gets no value); "converged": the fixed point (:mod:`uavnav.learn.fixed_point`), every cell
    valued whatever its distance, ``iterations`` then a cap on its rounds."""
    tolerance: float = 1e-6
    """"converged" stops when no value changed by more than this many units in a round."""


def reward_unit(mdp: Any) -> float:
    """:attr:`PlanSpec.unit` of an MDPConfig: its largest reward in size."""
    return max(abs(mdp.goal_reward), abs(mdp.obstacle_reward), abs(mdp.step_reward), 1e-6)


def plan_spec(learner: Any, mdp: Any) -> PlanSpec:
    """:class:`PlanSpec` of a LearnerConfig and an MDPConfig."""
    return PlanSpec(
        float(learner.gamma),
        int(learner.plan_iterations),
        mdp.out_of_grid == "stay",
        reward_unit(mdp),
        learner.plan_solver,
        float(learner.plan_tolerance),
    )


def init_planner(kernel: int, channels: int = CHANNELS) -> PlannerParams:
    """All zeros: every cell pays 0 and half its value carries on, so every Q-value is 0 and the
    network knows nothing of obstacles or the goal until the TD targets teach it. (A linear
    convolution has no symmetry to break; a random start was measured to plan on random
    rewards of ±140 and take thousands of updates to unlearn them.) ``channels``: CHANNELS, or
    BELIEF_CHANNELS for the planner on a belief map."""
    return PlannerParams(
        jnp.zeros((kernel, kernel, kernel, channels, 2), jnp.float32),
        jnp.zeros((2,), jnp.float32),
        jnp.float32(0.0),
    )


def mdp_params(mdp: Any, kernel: int = 1, channels: int = CHANNELS) -> PlannerParams:
    """The MDP's own rewards and endings in planner units: the parameters with which planning is
    exact shortest-path search (a reference, and ``learner.plan_init=mdp``'s start). With
    BELIEF_CHANNELS the unknown channel weighs nothing: an unknown cell is a free one.

    Entering a free cell pays ``step_reward``, an obstacle ``obstacle_reward``, the goal
    ``goal_reward``, a move off the grid ``step_reward``; the continuation is σ(20) ≈ 1 on free
    cells and σ(−20) ≈ 0 at the goal and, when they end the episode, at obstacles.
    """
    unit = reward_unit(mdp)
    step = mdp.step_reward / unit
    w = jnp.zeros((kernel, kernel, kernel, channels, 2), jnp.float32)
    h = kernel // 2
    obstacle_end = -4.0 if mdp.obstacle_terminates else 0.0
    w = w.at[h, h, h, 0].set(jnp.asarray([mdp.obstacle_reward / unit - step, obstacle_end]))
    w = w.at[h, h, h, 1].set(jnp.asarray([mdp.goal_reward / unit - step, -4.0]))
    return PlannerParams(w, jnp.asarray([step, 2.0], jnp.float32), jnp.float32(step))


def planner_l2(params: PlannerParams) -> jax.Array:
    """Σ‖W‖² of the kernel (biases and ``stay`` are not penalised, as in the MLP)."""
    return jnp.sum(params.kernel**2)


def kernel_terms(
    params: PlannerParams, out: jax.Array, spec: PlanSpec
) -> tuple[jax.Array, jax.Array]:
    """Reward and continuation κ of the convolution's raw output ``out`` (..., 2)."""
    out = out + params.bias
    return spec.unit * out[..., 0], jax.nn.sigmoid(LOGIT_UNIT * out[..., 1])


def cell_terms(
    params: PlannerParams,
    occupancy: jax.Array,
    goal: jax.Array,
    spec: PlanSpec,
    unknown: jax.Array | None = None,
) -> tuple[jax.Array, jax.Array]:
    """Reward r (R, C, A) of entering each cell and its continuation κ (R, C, A) in [0, 1];
    ``unknown`` (R, C, A) is the fourth channel of a planner on a belief map."""
    h = params.kernel.shape[0] // 2
    shape = occupancy.shape
    goal_map = jnp.zeros(shape, jnp.float32).at[goal[0], goal[1], goal[2]].set(1.0)
    channels = [
        jnp.pad(occupancy.astype(jnp.float32), h),
        jnp.pad(goal_map, h),
        jnp.pad(jnp.zeros(shape, jnp.float32), h, constant_values=1.0),
    ]
    if unknown is not None:  # outside the grid counts as seen (it is the outside channel's)
        channels.append(jnp.pad(unknown.astype(jnp.float32), h))
    inputs = jnp.stack(channels, axis=-1)
    out = jax.lax.conv_general_dilated(
        inputs[None],
        params.kernel,
        window_strides=(1, 1, 1),
        padding="VALID",
        dimension_numbers=("NDHWC", "DHWIO", "NDHWC"),
    )[0]
    return kernel_terms(params, out, spec)


def _inside_masks(shape: tuple[int, ...]) -> jax.Array:
    """bool (6, R, C, A): whether each move from each cell stays on the grid."""
    cells = jnp.stack(jnp.meshgrid(*[jnp.arange(n) for n in shape], indexing="ij"), axis=-1)
    target = cells[None] + MOVES_JAX[:, None, None, None, :]
    return jnp.all((target >= 0) & (target < jnp.asarray(shape)), axis=-1)


def _shifted(entry: jax.Array) -> jax.Array:
    """(6, R, C, A): the value of the cell each move leads to (0 where it leaves the grid)."""
    padded = jnp.pad(entry, 1)
    r, c, a = entry.shape
    out = []
    for move in MOVES_JAX.tolist():
        dr, dc, da = (1 + int(m) for m in move)
        out.append(padded[dr : dr + r, dc : dc + c, da : da + a])
    return jnp.stack(out)


def off_grid_q(params: PlannerParams, value: jax.Array, spec: PlanSpec) -> jax.Array:
    """Q of a move off the grid from cells of value ``value``."""
    stay = spec.unit * params.stay
    return stay + spec.gamma * value if spec.stays else jnp.broadcast_to(stay, jnp.shape(value))


def _q_all(
    params: PlannerParams,
    reward: jax.Array,
    carry: jax.Array,
    value: jax.Array,
    inside: jax.Array,
    spec: PlanSpec,
) -> jax.Array:
    """(6, R, C, A) Q of every move from every cell, given V."""
    entry = reward + spec.gamma * carry * value
    return jnp.where(inside, _shifted(entry), off_grid_q(params, value, spec)[None])


def _plan(
    params: PlannerParams,
    occupancy: jax.Array,
    goal: jax.Array,
    spec: PlanSpec,
    unknown: jax.Array | None = None,
) -> tuple[jax.Array, jax.Array]:
    """V (R, C, A) after ``spec.iterations`` sweeps from V = 0 (or at the fixed point, with
    ``spec.solver = "converged"``), and Q (6, R, C, A) one sweep further: the cell terms and
    move masks are computed once for both."""
    reward, carry = cell_terms(params, occupancy, goal, spec, unknown)
    inside = _inside_masks(occupancy.shape)
    if spec.solver == "converged":
        stay = spec.unit * params.stay
        tolerance = spec.tolerance * spec.unit
        value = solve(reward, carry, stay, spec.gamma, spec.stays, tolerance, spec.iterations)[0]
        return value, _q_all(params, reward, carry, value, inside, spec)

    def sweep(value: jax.Array, _: None) -> tuple[jax.Array, None]:
        return jnp.max(_q_all(params, reward, carry, value, inside, spec), axis=0), None

    value, _ = jax.lax.scan(sweep, jnp.zeros(occupancy.shape, jnp.float32), None, spec.iterations)
    return value, _q_all(params, reward, carry, value, inside, spec)


def value_iteration(
    params: PlannerParams,
    occupancy: jax.Array,
    goal: jax.Array,
    spec: PlanSpec,
    unknown: jax.Array | None = None,
) -> jax.Array:
    """V (R, C, A) after ``spec.iterations`` sweeps from V = 0 (or converged, ``spec.solver``)."""
    return _plan(params, occupancy, goal, spec, unknown)[0]


def q_map(
    params: PlannerParams,
    occupancy: jax.Array,
    goal: jax.Array,
    spec: PlanSpec,
    unknown: jax.Array | None = None,
) -> jax.Array:
    """Q (R, C, A, 6) of every cell: the greedy policy of a whole map from one planning pass."""
    return jnp.moveaxis(_plan(params, occupancy, goal, spec, unknown)[1], 0, -1)


def value_maps(
    params: PlannerParams, occupancy: jax.Array, goal: jax.Array, spec: PlanSpec
) -> jax.Array:
    """V (M, R, C, A) of every map of a bank (occupancy (M, R, C, A), goal (M, 3))."""
    return jax.vmap(lambda o, g: value_iteration(params, o, g, spec))(occupancy, goal)


def kernel_offsets(kernel: int) -> jax.Array:
    """(k³, 3) offsets of a k-wide cube of cells around its centre, in the kernel's order."""
    h = kernel // 2
    span = jnp.arange(-h, h + 1)
    return jnp.stack(jnp.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)


def q_lookup(
    params: PlannerParams,
    occupancy: jax.Array,
    goal: jax.Array,
    value: jax.Array,
    position: jax.Array,
    spec: PlanSpec,
) -> jax.Array:
    """Q (6,) at ``position`` with the value map ``value`` (R, C, A) held fixed.

    ``Q_a = r(s′) + γ·κ(s′)·V̄(s′)`` with ``s′ = position + move a`` on the grid, the off-grid
    term otherwise; r and κ come from the convolution around each ``s′`` only, so the cost is
    six small patches, not the whole map.
    """
    target = position[None, :] + MOVES_JAX
    inside, t = in_grid(target, occupancy.shape)
    cells = target[:, None, :] + kernel_offsets(params.kernel.shape[0])[None, :, :]  # (6, k³, 3)
    cells_inside, c = in_grid(cells, occupancy.shape)
    out_of_grid = ~cells_inside
    occupied = occupancy[c[..., 0], c[..., 1], c[..., 2]] & ~out_of_grid
    is_goal = jnp.all(cells == goal, axis=-1) & ~out_of_grid
    features = jnp.stack([occupied, is_goal, out_of_grid], axis=-1).astype(jnp.float32)
    kernel = params.kernel.reshape(-1, CHANNELS, 2)  # offsets in the order of ``offsets``
    reward, carry = kernel_terms(params, jnp.einsum("nof,ofk->nk", features, kernel), spec)
    v_next = value[t[:, 0], t[:, 1], t[:, 2]]
    here = value[position[0], position[1], position[2]]
    return jnp.where(inside, reward + spec.gamma * carry * v_next, off_grid_q(params, here, spec))
