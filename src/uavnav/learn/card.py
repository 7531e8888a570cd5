"""A learner's card: what kind of thing it is, read off its resolved config.

A comparison table sets a 2×64 MLP that must memorise the map beside a value-iteration network
that is handed the six moves and learns nine numbers; the card says which is which. It is a pure
function of the resolved :class:`~uavnav.learn.config.TrainConfig` (and the grid's shape, which
fixes an MLP's input width), never written per preset, so a custom learner (``--set
learner.network=planner``) gets the card of what it is. The parameter count comes from the
parameter pytree itself, built by ``jax.eval_shape`` of the network's init: nothing is computed.
The card is the record :class:`uavnav.records.summary_file.LearnerCard`, as ``summary.json``
holds it.
"""

from __future__ import annotations

import math

import jax

from uavnav.learn.config import LearnerConfig, TrainConfig
from uavnav.learn.memory import network_input_size
from uavnav.learn.q_function import init_network
from uavnav.records.summary_file import LearnerCard

__all__ = ["LearnerCard", "learned_parameters", "learner_card"]


def learned_parameters(config: TrainConfig, grid_shape: tuple[int, int, int]) -> int:
    """Numbers in ``config``'s Q-network on maps of ``grid_shape``, counted from the shapes of
    its parameter pytree (``jax.eval_shape`` of the init, so nothing is computed)."""
    width = network_input_size(config, grid_shape)
    shapes = jax.eval_shape(
        lambda key: init_network(
            key, config.learner, width, config.sensor.kind != "none", config.mdp
        ),
        jax.random.PRNGKey(0),
    )
    return sum(math.prod(leaf.shape) for leaf in jax.tree.leaves(shapes))


def _sensing(config: TrainConfig) -> bool:
    return config.sensor.kind != "none"


def _solver(lcfg: LearnerConfig) -> str:
    """How the planner's value iteration is solved, in words."""
    if lcfg.plan_solver == "converged":
        return (
            "value iteration to its fixed point (directional Gauss–Seidel passes, at most "
            f"{lcfg.plan_iterations} rounds, tolerance {lcfg.plan_tolerance:g} of the largest "
            "reward: every cell valued whatever its distance)"
        )
    return f"{lcfg.plan_iterations} sweeps of value iteration"


def _network(config: TrainConfig, grid_shape: tuple[int, int, int]) -> str:
    lcfg = config.learner
    if lcfg.network == "planner":
        k = lcfg.plan_kernel
        what = (
            "the belief map (unknown cells a channel of their own)"
            if _sensing(config)
            else "the map"
        )
        return (
            f"value-iteration network: a {k}×{k}×{k} convolution of {what} gives each cell a "
            f"reward and a continuation κ, then {_solver(lcfg)}"
        )
    widths = (network_input_size(config, grid_shape), *lcfg.hidden, 6)
    return f"MLP {'→'.join(str(w) for w in widths)} (ReLU)"


def _observation(config: TrainConfig) -> str:
    obs = config.observation
    if config.learner.network == "planner":
        if _sensing(config):
            return "none: the planner reads the whole belief map (the observation is ignored)"
        return "none: the planner reads the whole map (the observation is ignored)"
    if obs.kind == "coords":
        return "coords: the cell's coordinates"
    if obs.kind == "onehot":
        return "onehot: one input per cell"
    side = 2 * obs.patch_radius + 1
    if obs.kind == "patch":
        return f"patch: the {side}³ cells around the agent and the vector to the goal"
    return f"{obs.kind}: the belief map ({side}³ patch or whole grid) and the goal vector"


def _replay(config: TrainConfig) -> str:
    lcfg = config.learner
    if lcfg.replay == "none":
        return "none: each update learns from the latest transition"
    if lcfg.replay == "uniform":
        return f"uniform, {lcfg.buffer_size} transitions, batches of {lcfg.batch_size}"
    return (
        f"prioritized (PER α {lcfg.per_alpha:g}, β {lcfg.per_beta:g} → 1), "
        f"{lcfg.buffer_size} transitions, batches of {lcfg.batch_size}"
    )


def _built_in(config: TrainConfig) -> tuple[str, ...]:
    lcfg, obs = config.learner, config.observation
    out: list[str] = []
    if lcfg.network == "planner" and _sensing(config):
        out += [
            "the belief map: the planner reads every cell's believed occupancy and whether it "
            "was ever seen, the goal cell and the grid's edge (a plan on the belief every step)"
            + (
                "; unknown cells beyond the next move are planned as free"
                if lcfg.plan_unknown == "next_move"
                else ""
            ),
            "transitions: the six moves, as convolutions (where each move leads)",
            f"planning: the Bellman backup max over the six moves, {_solver(lcfg)}",
        ]
    elif lcfg.network == "planner":
        out += [
            "the map: the planner reads every cell's occupancy, the goal cell and the grid's edge",
            "transitions: the six moves, as convolutions (where each move leads)",
            f"planning: the Bellman backup max over the six moves, {_solver(lcfg)}",
        ]
    if lcfg.network == "planner" and lcfg.plan_init == "mdp":
        unknown = " (unknown cells as free ones)" if _sensing(config) else ""
        out.append(f"a start at the MDP's own rewards and endings{unknown}, which it then adjusts")
    if lcfg.network != "planner" and obs.kind in ("coords", "onehot"):
        what = "the cell's coordinates" if obs.kind == "coords" else "which cell it is in"
        out.append(
            f"nothing of the map: the network reads {what} and must memorise where the "
            "obstacles are"
        )
    if lcfg.tiebreak:
        among = (
            f"near-best ones (Q within δ = {lcfg.tiebreak_delta:g} of the best)"
            if lcfg.tiebreak_delta > 0
            else "exactly tied best ones"
        )
        out.append(
            f"actions that hit a known obstacle or leave the grid are dropped among {among}, "
            "and the nearest-to-goal one is taken (the rule)"
        )
    if lcfg.reward_shaping:
        out.append(f"potential −{lcfg.shaping_scale:g}‖s−g‖ added to rewards (γΦ(s′) − Φ(s))")
    if lcfg.exploring_starts:
        out.append(
            f"exploring starts: {100 * lcfg.exploring_start_prob:.0f} % of training episodes "
            "start at a random free cell of the map"
        )
    if lcfg.optimistic_init:
        out.append("Q-values start at the highest return the MDP can pay")
    if lcfg.bounded_targets:
        out.append("TD targets clipped to the returns the MDP can pay")
    return tuple(out)


def _extras(config: TrainConfig) -> tuple[str, ...]:
    lcfg = config.learner
    out = []
    if lcfg.goal_emphasis:
        out.append(f"goal emphasis (PER priority +{lcfg.goal_bonus:g} for goal transitions)")
    if lcfg.double_q:
        out.append("double-DQN targets")
    if lcfg.fourier_features:
        out.append(f"Fourier features of the observation ({lcfg.fourier_octaves} octaves)")
    if lcfg.count_bonus:
        out.append(f"count bonus β/√N(s′), β {lcfg.count_bonus_scale:g}")
    if lcfg.average_policy:
        out.append(f"greedy policy from a weight average (rate {lcfg.average_rate:g})")
    return tuple(out)


def learner_card(config: TrainConfig, grid_shape: tuple[int, int, int]) -> LearnerCard:
    """The card of the learner ``config`` resolves to, on maps of ``grid_shape``."""
    lcfg = config.learner
    return LearnerCard(
        variant=config.variant,
        network=_network(config, grid_shape),
        observation=_observation(config),
        replay=_replay(config),
        l2=float(lcfg.l2),
        tiebreak_delta=float(lcfg.tiebreak_delta) if lcfg.tiebreak else None,
        shaping=f"−{lcfg.shaping_scale:g}‖s−g‖" if lcfg.reward_shaping else None,
        exploring_starts=float(lcfg.exploring_start_prob) if lcfg.exploring_starts else None,
        extras=_extras(config),
        built_in=_built_in(config),
        learned_parameters=learned_parameters(config, grid_shape),
    )
