"""Learner and training configuration, and the four presets of the paper.

The paper's Table 1 (hyperparameters) is not available to us. Every default below that is our
choice is marked *assumed*; values from the literature name their source. All four learners share
every value except the switches that define them (see :data:`VARIANTS`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar, Literal

from uavnav.errors import ConfigError
from uavnav.learn.replay import group_size
from uavnav.mdp.belief import BeliefConfig
from uavnav.mdp.core import MDPConfig
from uavnav.mdp.observations import ObservationConfig
from uavnav.mdp.sensor import SensorConfig


@dataclass(frozen=True)
class LearnerConfig:
    """One DQN whose parts are switches; the presets in VARIANTS set the switches."""

    replay: Literal["none", "uniform", "prioritized"] = "uniform"
    """Experience source: "none" (learn from the latest transition), "uniform" or "prioritized"."""
    reward_shaping: bool = False
    """Potential-based shaping F = γΦ(s′) − Φ(s), Φ = −k·‖s − goal‖ (Ng et al. 1999)."""
    shaping_scale: float = 1.0
    """k of the shaping potential (assumed)."""
    l2: float = 0.0
    """λ of the explicit penalty λ·Σ‖W‖² on the weights (biases excluded) in the loss."""
    tiebreak: bool = False
    """The paper's tie-break for greedy actions, TD targets and hence PER priorities."""
    tiebreak_delta: float = 1.0
    """δ: actions with Q ≥ max Q − δ count as near-optimal. The paper's δ is "a small positive
    threshold" that only separates near-identical Q-values; 1 is one step's cost |step_reward|
    (assumed). At δ = 20 the distance rule made ~99 % of the moves (docs/sweep-proposed-delta1.md
    measures the paper preset at δ = 1)."""
    goal_emphasis: bool = False
    """High-reward emphasis: goal-reaching transitions get a priority bonus (PER only)."""
    goal_bonus: float = 10.0
    """Added to |δ| before the α power for goal-reaching transitions (assumed)."""
    gamma: float = 0.99
    """Discount factor (assumed)."""
    learning_rate: float = 1e-4
    """Adam step size (assumed; 1e-3 and 3e-4 made greedy policies collapse into 2-cycles)."""
    final_lr_fraction: float = 1.0
    """The Adam step size falls linearly from learning_rate at the first episode to this
    fraction of it at the last; 1 keeps it constant (assumed)."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the ReLU MLP (assumed)."""
    batch_size: int = 64
    """Transitions per update (1 when replay is "none")."""
    buffer_size: int = 16384
    """Replay capacity; a multiple of its priority group (block², block = 2^⌈log₂N / 3⌉);
    assumed."""
    learning_starts: int = 256
    """Environment steps before the first update (assumed)."""
    train_every: int = 1
    """Environment steps per gradient update."""
    target_update: int = 1000
    """Updates between hard target-network copies (used when tau = 1) (assumed)."""
    tau: float = 1.0
    """1 = hard copy every target_update updates; < 1 = Polyak averaging every update."""
    max_grad_norm: float = 0.0
    """Global gradient-norm clip; 0 disables it (the paper uses plain MSE)."""
    epsilon_start: float = 1.0
    """ε0 of ε = ε_min + (ε0 − ε_min)·e^(−λt)."""
    epsilon_end: float = 0.01
    """ε_min (assumed)."""
    epsilon_decay: float = 0.005
    """λ of the ε schedule, per unit of epsilon_unit (assumed)."""
    epsilon_unit: Literal["episode", "step"] = "episode"
    """What t counts in the ε schedule."""
    per_alpha: float = 0.6
    """PER priority exponent α (Schaul et al. 2016)."""
    per_beta: float = 0.4
    """PER initial importance exponent β, annealed linearly to 1 over the run (Schaul et al.)."""
    per_eps: float = 1e-3
    """PER ε added to |δ| so no transition has zero probability (assumed)."""
    exploring_starts: bool = False
    """Training episodes start at a random free cell (never the goal) with probability
    exploring_start_prob, so a learner meets the far side of a detour without first having to
    find its way there; greedy evaluation always starts at the map's start (assumed)."""
    exploring_start_prob: float = 0.5
    """Probability that a training episode starts at a random free cell (assumed)."""
    count_bonus: bool = False
    """Intrinsic reward β/√N(s′) added to the learning reward, N = this seed's visits to the
    next cell over the whole run (count-based exploration, Strehl & Littman 2008) (assumed)."""
    count_bonus_scale: float = 1.0
    """β of the count bonus (assumed)."""
    fourier_features: bool = False
    """Feed the network sines and cosines of the observation at fourier_octaves frequencies
    (see :func:`uavnav.learn.networks.fourier_features`), so it can resolve values that jump
    across a wall (assumed; meant for "coords" observations)."""
    fourier_octaves: int = 4
    """Frequencies 2^k·π, k < fourier_octaves, of the Fourier features (assumed)."""
    double_q: bool = False
    """Double-DQN targets: the online network picks the next action (argmax or tie-break), the
    target network values it (van Hasselt et al. 2016)."""
    average_policy: bool = False
    """Keep an exponential moving average of the weights, a ← (1 − r)·a + r·w after each
    update (r = average_rate); the greedy policy (evaluation, paths, policy field) uses the
    average, acting in training the online weights (Polyak averaging of the iterates)."""
    average_rate: float = 0.005
    """r of the weight average (assumed)."""
    optimistic_init: bool = False
    """Start the output layer's biases at the highest return the MDP can pay, so every untried
    action looks as good as reaching the goal until experience lowers it (optimism in the face
    of uncertainty; with bounded targets the values then only come down) (assumed)."""
    bounded_targets: bool = False
    """Clip TD targets to the discounted returns the MDP can pay (see
    :func:`uavnav.learn.dqn.return_bounds`: [−100, 100] with the paper's rewards and γ = 0.99),
    so an overestimate cannot feed on itself through bootstrapping (assumed)."""
    network: Literal["mlp", "planner"] = "mlp"
    """The Q-network: "mlp" (a ReLU MLP on the observation, the paper's) or "planner" (a
    value-iteration network on the whole map, :mod:`uavnav.learn.planner`; it ignores the
    observation and ``hidden``)."""
    plan_iterations: int = 64
    """Value-iteration sweeps of the planner: cells farther than this many moves from the goal
    get no value from it (assumed; 64 covers every detour-family map, whose paths are at most 30
    moves; the generalist uses 80 for the detours of 20×20×10 maps, up to ~75 moves)."""
    plan_solver: Literal["sweeps", "converged"] = "sweeps"
    """How the planner solves value iteration: "sweeps" (``plan_iterations`` synchronous sweeps
    from V = 0) or "converged" (to the fixed point by directional Gauss–Seidel passes,
    :mod:`uavnav.learn.fixed_point`: every cell gets its value whatever its distance, in rounds
    that grow with the turns of the paths, not their length; ``plan_iterations`` is then a cap
    on the rounds) (assumed)."""
    plan_tolerance: float = 1e-6
    """"converged" stops when no value changes by more than this in a round, in units of the
    MDP's largest reward (1e-6: 1e-4 with rewards of ±100, near float32's resolution there)."""
    plan_kernel: int = 1
    """Width of the planner's convolution, in cells (odd; 1: each cell's reward and
    continuation from its own contents) (assumed)."""
    plan_unknown: Literal["everywhere", "next_move"] = "everywhere"
    """With a sensor, where the planner's unknown channel is read: "everywhere" (every cell of
    the plan: an unknown cell costs what it learned wherever it lies) or "next_move" (only the
    cells the six moves enter now; beyond them the plan takes unknown cells as free, as D* Lite
    does, since the drone will have seen them before it gets there)."""
    plan_init: Literal["zeros", "mdp"] = "zeros"
    """Where the planner's parameters start: "zeros" (every cell pays 0: it knows nothing of
    obstacles or the goal) or "mdp" (the MDP's own rewards and endings,
    :func:`uavnav.learn.planner.mdp_params`; on a belief, unknown cells start as free cells:
    D* Lite's assumption, which the updates may then change)."""

    def __post_init__(self) -> None:
        self._check_finite()
        self._check_training()
        self._check_network()

    def _bad(self, name: str, expected: str) -> ConfigError:
        """The error for field ``name``, which must be ``expected``."""
        return ConfigError(f"learner.{name} must be {expected}, got {getattr(self, name)!r}")

    def _check_finite(self) -> None:
        """Refuse NaN and infinities: NaN passes every range check below."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise self._bad(f.name, "a finite number")

    def _check_training(self) -> None:
        """The replay, schedule, optimiser and exploration settings: choices, ranges, and the
        switches that need one another."""
        if self.replay not in ("none", "uniform", "prioritized"):
            raise self._bad("replay", "none, uniform or prioritized")
        if self.epsilon_unit not in ("episode", "step"):
            raise self._bad("epsilon_unit", "episode or step")
        for name in ("batch_size", "buffer_size", "train_every", "target_update"):
            if getattr(self, name) < 1:
                raise self._bad(name, "≥ 1")
        if self.fourier_octaves < 1:
            raise self._bad("fourier_octaves", "≥ 1")
        if self.learning_starts < 0:
            raise self._bad("learning_starts", "≥ 0")
        if not self.hidden or any(h < 1 for h in self.hidden):
            raise self._bad("hidden", "one or more positive layer widths")
        if self.tiebreak_delta < 0:
            raise self._bad("tiebreak_delta", "≥ 0")
        for name in ("per_alpha", "per_beta", "gamma"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise self._bad(name, "in [0, 1]")
        if not 0.0 < self.average_rate <= 1.0:
            raise self._bad("average_rate", "in (0, 1]")
        if not 0.0 < self.tau <= 1.0:
            raise self._bad("tau", "in (0, 1]")
        for name in (
            "l2",
            "shaping_scale",
            "goal_bonus",
            "max_grad_norm",
            "epsilon_decay",
            "count_bonus_scale",
        ):
            if getattr(self, name) < 0:
                raise self._bad(name, "≥ 0")
        if self.per_eps <= 0:
            raise self._bad("per_eps", "> 0")
        if self.learning_rate <= 0:
            raise self._bad("learning_rate", "> 0")
        if not 0.0 < self.final_lr_fraction <= 1.0:
            raise self._bad("final_lr_fraction", "in (0, 1]")
        if not 0.0 <= self.epsilon_end <= self.epsilon_start <= 1.0:
            raise ConfigError(
                "learner.epsilon_end ≤ learner.epsilon_start must both lie in [0, 1], got "
                f"{self.epsilon_end} and {self.epsilon_start}"
            )
        if not 0.0 <= self.exploring_start_prob <= 1.0:
            raise self._bad("exploring_start_prob", "in [0, 1]")
        if self.goal_emphasis and self.replay != "prioritized":
            raise ConfigError(
                "learner.goal_emphasis raises PER priorities, so it needs "
                f"learner.replay = prioritized, got learner.replay = {self.replay!r}"
            )
        if self.buffer_size % group_size(self.buffer_size):
            raise self._bad(
                "buffer_size", f"a multiple of {group_size(self.buffer_size)}, e.g. 16384"
            )
        if self.replay != "none" and self.batch_size > self.buffer_size:
            raise self._bad("batch_size", f"≤ buffer_size ({self.buffer_size})")

    def _check_network(self) -> None:
        """The network's choice and the planner's settings, and what the planner cannot use."""
        if self.network not in ("mlp", "planner"):
            raise self._bad("network", "mlp or planner")
        if self.plan_iterations < 1:
            raise self._bad("plan_iterations", "≥ 1")
        if self.plan_solver not in ("sweeps", "converged"):
            raise self._bad("plan_solver", "sweeps or converged")
        if self.plan_tolerance <= 0:
            raise self._bad("plan_tolerance", "> 0")
        if self.plan_kernel < 1 or self.plan_kernel % 2 == 0:
            raise self._bad("plan_kernel", "an odd number ≥ 1")
        if self.plan_init not in ("zeros", "mdp"):
            raise self._bad("plan_init", "zeros or mdp")
        if self.plan_unknown not in ("everywhere", "next_move"):
            raise self._bad("plan_unknown", "everywhere or next_move")
        if self.network == "planner":
            for name, why in (
                ("tau", "its value maps are recomputed at hard target copies (tau = 1)"),
                ("optimistic_init", "it has no output layer to start high"),
                ("reward_shaping", "a cell's reward cannot depend on the cell left"),
                ("fourier_features", "it does not read the observation"),
            ):
                if getattr(self, name) != LearnerConfig.__dataclass_fields__[name].default:
                    raise ConfigError(
                        f"learner.{name} = {getattr(self, name)!r} does not work with "
                        f"learner.network = planner: {why}"
                    )

    @property
    def input_octaves(self) -> int:
        """Octaves of Fourier features the network sees (0: the observation as it is)."""
        return self.fourier_octaves if self.fourier_features else 0

    @property
    def effective_batch(self) -> int:
        """Transitions per update: 1 without replay."""
        return 1 if self.replay == "none" else self.batch_size


#: The paper's four learners (and the ablations of the proposed one), as switch settings.
VARIANTS: dict[str, dict[str, object]] = {
    "dqn": {"replay": "none"},
    "dqn-er": {"replay": "uniform"},
    "dqn-rs": {"replay": "uniform", "reward_shaping": True},
    "proposed": {"replay": "prioritized", "l2": 1e-4, "tiebreak": True, "goal_emphasis": True},
    "proposed-no-per": {"replay": "uniform", "l2": 1e-4, "tiebreak": True},
    "proposed-no-l2": {"replay": "prioritized", "tiebreak": True, "goal_emphasis": True},
    "proposed-no-tiebreak": {"replay": "prioritized", "l2": 1e-4, "goal_emphasis": True},
}

#: proposed-plus: the proposed learner plus what it took to find and learn detours (chosen by
#: measurement on detour maps, see docs/proposed-plus.md). Since v4 its Q-network is the
#: value-iteration network (``network = "planner"``, :mod:`uavnav.learn.planner`), trained by the
#: same updates, and exploring starts let it meet the goal; δ 0 so the Q-values, not the
#: distance rule, decide. v3's other switches (Fourier features, double-DQN, bounded targets,
#: optimistic values, the weight average) made no difference with it and are off. Its own
#: values beyond the switches are ours (assumed).
PROPOSED_PLUS: dict[str, object] = {
    **VARIANTS["proposed"],
    "tiebreak_delta": 0.0,
    "learning_rate": 3e-4,
    "network": "planner",
    "exploring_starts": True,
    "exploring_start_prob": 0.5,
}
#: The on/off switches proposed-plus adds to proposed; each has a ``proposed-plus-no-<switch>``
#: preset. The network has its own: ``proposed-plus-no-planner`` (the MLP on the observation).
PLUS_SWITCHES = ("exploring_starts",)
#: Switches of the learner that every preset leaves off (v3 of proposed-plus used them; they stay
#: for configs that set them).
OFF_SWITCHES = (
    "fourier_features",
    "double_q",
    "bounded_targets",
    "optimistic_init",
    "average_policy",
    "count_bonus",
)
VARIANTS["proposed-plus"] = PROPOSED_PLUS
for _switch in PLUS_SWITCHES:
    VARIANTS[f"proposed-plus-no-{_switch.replace('_', '-')}"] = {**PROPOSED_PLUS, _switch: False}
VARIANTS["proposed-plus-no-planner"] = {**PROPOSED_PLUS, "network": "mlp"}

PAPER_VARIANTS = ("dqn", "dqn-er", "dqn-rs", "proposed")
#: What ``uavnav compare`` runs by default: the paper's four and proposed-plus beside them.
COMPARED_VARIANTS = (*PAPER_VARIANTS, "proposed-plus")
ABLATIONS = (
    "proposed-no-per",
    "proposed-no-l2",
    "proposed-no-tiebreak",
    *(f"proposed-plus-no-{s.replace('_', '-')}" for s in PLUS_SWITCHES),
    "proposed-plus-no-planner",
)


#: The learner ``uavnav train`` trains when no variant is named.
DEFAULT_VARIANT = "proposed"

#: The switches of the learners: every LearnerConfig field a preset sets, then those every
#: preset leaves off. A run records their values beside its variant (manifest.json, eval.json).
SWITCHES: tuple[str, ...] = tuple(
    dict.fromkeys([*(key for switches in VARIANTS.values() for key in switches), *OFF_SWITCHES])
)


def learner_switches(learner: LearnerConfig) -> dict[str, object]:
    """``learner``'s values of :data:`SWITCHES`: what made it the learner it is, recorded in a
    run's manifest.json and eval.json so that they can be read against its config.yaml."""
    from uavnav.config.convert import to_dict

    return {name: to_dict(getattr(learner, name)) for name in SWITCHES}


def preset(variant: str) -> dict[str, object]:
    """The LearnerConfig values that define ``variant`` (its switches, see :data:`VARIANTS`)."""
    if not isinstance(variant, str) or variant not in VARIANTS:
        raise ConfigError(f"unknown variant {variant!r}; available: {sorted(VARIANTS)}")
    return dict(VARIANTS[variant])


def variant_learner(variant: str, base: LearnerConfig | None = None) -> LearnerConfig:
    """``base`` (default: LearnerConfig's defaults) with ``variant``'s switches laid over it."""
    return replace(base or LearnerConfig(), **preset(variant))  # type: ignore[arg-type]


@dataclass(frozen=True)
class TrainConfig:
    """Everything one training run needs besides the map."""

    variant: str = DEFAULT_VARIANT
    """Preset name (dqn, dqn-er, dqn-rs, proposed, or an ablation)."""
    episodes: int = 1500
    """Training episodes per seed (the paper reports 1500 and 2000)."""
    seeds: tuple[int, ...] = (0,)
    """Seeds trained together under vmap."""
    checkpoint_every: int = 250
    """Episodes (of the slowest seed) between checkpoints."""
    mdp: MDPConfig = field(default_factory=MDPConfig)
    """Rewards and rules of the grid world."""
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    """State encoding seen by the network."""
    sensor: SensorConfig = field(default_factory=SensorConfig)
    """The range sensor: "none" (default) gives the learner the whole map; "lidar" or "depth"
    makes the map unknown, seen only through it (observation.kind belief_patch or belief_grid)."""
    belief: BeliefConfig = field(default_factory=BeliefConfig)
    """OctoMap's sensor model of the belief map (with a sensor only)."""
    learner: LearnerConfig | None = None
    """The learner trained: LearnerConfig's defaults ← the variant's switches ← the values
    given (--config, --set learner.KEY=V); left out, the variant's switches alone."""

    #: Fields that follow from others unless given: ``learner`` from ``variant``.
    derived_fields: ClassVar[tuple[str, ...]] = ("learner",)

    @classmethod
    def resolve_config(cls, data: dict[str, Any]) -> dict[str, Any]:
        """``data`` with its variant's switches laid under the learner values it gives."""
        learner = data.get("learner")
        if not isinstance(learner, dict):
            return data  # None: filled in below; anything else is refused by the coercion
        switches = preset(data.get("variant", DEFAULT_VARIANT))
        return {**data, "learner": {**switches, **learner}}

    def __post_init__(self) -> None:
        preset(self.variant)  # refuses an unknown variant
        if self.learner is None:
            object.__setattr__(self, "learner", variant_learner(self.variant))
        if self.episodes < 1:
            raise ConfigError(f"episodes must be ≥ 1, got {self.episodes}")
        if not self.seeds:
            raise ConfigError("seeds must list at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"seeds must be distinct, got {list(self.seeds)}")
        if any(s < 0 for s in self.seeds):
            raise ConfigError(f"seeds must be ≥ 0, got {list(self.seeds)}")
        if self.checkpoint_every < 1:
            raise ConfigError(f"checkpoint_every must be ≥ 1, got {self.checkpoint_every}")
        self._check_sensing()

    def _check_sensing(self) -> None:
        """A sensor needs a belief observation (the planner plans on the belief map itself,
        :mod:`uavnav.learn.belief_planner`); a belief observation needs a sensor."""
        kind, obs = self.sensor.kind, self.observation.kind
        if kind == "none":
            if self.observation.reads_belief:
                raise ConfigError(
                    f"observation.kind {obs!r} reads a belief map: set a sensor "
                    "(--set sensor.kind=lidar or depth), or use coords, onehot or patch"
                )
            return
        if not self.observation.reads_belief:
            raise ConfigError(
                f"with sensor.kind {kind!r} the map is unknown, so observation.kind {obs!r} (which "
                "reads the true map) would leak it: set observation.kind=belief_patch or "
                "belief_grid"
            )


def replace_file_variant(
    file_data: dict[str, Any], variant: object, file: str, flag: str
) -> tuple[dict[str, Any], str | None]:
    """The ``--config`` layer ``file_data`` made to train ``variant``, which a later layer
    (``flag``: ``--variant proposed``) names over the file's own variant, and one line saying so
    (None when the file names no variant, or this one).

    A file's learner block (a run's config.yaml holds all of it) carries its variant's switches;
    laid over ``variant``'s, they would train the file's learner under the new name. So of the
    switches that tell the two presets apart, those the block holds at the file's variant's
    values give way to ``variant``'s; those it sets otherwise stay, as a value given always wins
    over a preset. The run then trains what its labels say.
    """
    old = file_data.get("variant")
    if not isinstance(old, str) or not isinstance(variant, str) or old == variant:
        return file_data, None
    line = f"{flag} replaces {file}'s variant {old}"
    learner = file_data.get("learner")
    if old not in VARIANTS or variant not in VARIANTS or not isinstance(learner, dict):
        return file_data, line
    from uavnav.config.convert import to_dict

    before, after = to_dict(variant_learner(old)), to_dict(variant_learner(variant))
    apart = [key for key in before if before[key] != after[key] and key in learner]
    replaced = [key for key in apart if learner[key] == before[key]]
    kept = [key for key in apart if learner[key] != before[key]]

    def listed(keys: list[str], values: dict[str, Any]) -> str:
        return ", ".join(f"{key}={json.dumps(values[key])}" for key in keys)

    if replaced:
        line += (
            f": its learner block's {old} switches ({listed(replaced, learner)}) give way to "
            f"{variant}'s ({listed(replaced, after)})"
        )
    if kept:
        line += f"; kept as the file sets them: {listed(kept, learner)}"
    if not apart:
        line += f": its learner block sets none of the switches that tell {old} from {variant}"
    data = {**file_data, "learner": {k: v for k, v in learner.items() if k not in replaced}}
    return data, line


def train_config(
    variant: str | None = None,
    path: str | None = None,
    overrides: tuple[str, ...] | list[str] = (),
    note: Callable[[str], object] | None = None,
    **fields: object,
) -> TrainConfig:
    """:func:`~uavnav.config.load_config` for a training run: defaults ← the variant's switches
    ← YAML file ← ``key=value`` overrides ← ``fields`` ← ``variant`` (the ``--variant`` flag).

    The variant is whichever layer names it last ("proposed" when none does), and its switches
    lie under everything given, so the config records the learner that trains.
    ``train_config("proposed", overrides=["learner.l2=0"])`` is the no-L2 ablation: explicit
    settings always win over the preset. A later layer that names another variant than the
    file's also replaces the file's variant's switches in its learner block
    (:func:`replace_file_variant`), and ``note`` gets the line that says which.
    """
    from uavnav.config import load_config, merge, parse_overrides
    from uavnav.config.user_files import read_yaml

    given: dict[str, Any] = dict(fields)
    if variant is not None:
        given["variant"] = variant
    file_data = read_yaml(path) if path is not None else {}
    later = merge(parse_overrides(list(overrides)), given).get("variant")
    line = None
    if path is not None and later is not None:
        flag = f"--variant {later}" if variant is not None else f"--set variant={later}"
        if variant is None and "variant" in fields:
            flag = f"variant {later}"
        file_data, line = replace_file_variant(file_data, later, str(path), flag)
    config = load_config(TrainConfig, None, overrides, given, base=file_data)
    if line is not None and note is not None:
        note(line)
    return config
