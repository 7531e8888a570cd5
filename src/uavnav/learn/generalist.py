"""A generalist: one policy trained on a bank of random maps, one map drawn per episode.

The paper trains and tests on one map, with the agent's coordinates as its observation, so its
network memorises that map. A generalist sees the local occupancy patch and the vector to the
goal (``observation.kind = "patch"``) and trains on maps of seeds
``[map_seed_offset, map_seed_offset + train_maps)``, all below
:data:`~uavnav.maps.held_out.HELD_OUT_SEED_BASE`, so an evaluation on held-out maps never meets
a training map. Training it into a run folder is :mod:`uavnav.jobs.train_generalist`'s.
Measurements: docs/generalist.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavnav.config import load_config, merge
from uavnav.config.convert import from_dict, to_dict
from uavnav.errors import ConfigError
from uavnav.learn.config import DEFAULT_VARIANT, TrainConfig, preset
from uavnav.maps.generate import RandomMapConfig
from uavnav.maps.held_out import HELD_OUT_SEED_BASE
from uavnav.mdp.observations import ObservationConfig

#: Observation encodings a policy can carry to a map it was not trained on.
GENERALIST_OBSERVATIONS = ("patch", "belief_patch")


#: Learner values of the generalist that differ from the one-map defaults (assumed; chosen by
#: measurement, docs/generalist.md): the value-iteration network (:mod:`uavnav.learn.planner`)
#: with 80 sweeps (the detours of 20×20×10 maps are up to ~75 moves), updates every second step,
#: a slower ε decay, and the tie-break at δ = 0, only between exactly equal values: at δ = 0.5
#: and 1 it overrode the planner on long corridors (75 % and 71 % success against 100 % at
#: δ 0), where the learned values of neighbouring moves differ by less than one step's cost.
#: The variant's switches lie over them.
GENERALIST_LEARNER: dict[str, Any] = {
    "network": "planner",
    "plan_iterations": 80,
    "train_every": 2,
    "learning_rate": 2e-4,
    "epsilon_decay": 0.0005,
    "learning_starts": 1000,
    "tiebreak_delta": 0.0,
}

#: The training run of a generalist where it differs from a one-map run (assumed; measured in
#: docs/generalist.md): checkpointed less often, on the local patch observation.
GENERALIST_TRAIN: dict[str, Any] = {
    "episodes": 1500,
    "checkpoint_every": 500,
    "observation": {"kind": "patch", "patch_radius": 1},
}

#: Training maps of the generalist (assumed): 20×20×10 at 10 % clutter, half of them built around
#: a detour structure (cups, lids, walls with gaps, corridors; :mod:`uavnav.maps.structures`).
GENERALIST_MAPS: dict[str, Any] = {
    "density": 0.1,
    "structures": ["cup", "lid", "gap1", "gap2", "corridor"],
    "structure_prob": 0.5,
}


def generalist_train(train: dict[str, Any]) -> dict[str, Any]:
    """The TrainConfig fields ``train`` laid over a generalist's own: LearnerConfig's defaults
    ← :data:`GENERALIST_LEARNER` ← the variant's switches ← the values given."""
    if not isinstance(train, dict):
        raise ConfigError(f"train must be a mapping of TrainConfig fields, got {train!r}")
    learner = train.get("learner") or {}
    if not isinstance(learner, dict):
        raise ConfigError(
            f"train.learner must be a mapping of LearnerConfig fields, got {learner!r}"
        )
    switches = preset(train.get("variant", DEFAULT_VARIANT))
    base = {**GENERALIST_TRAIN, "learner": {**GENERALIST_LEARNER, **switches}}
    return merge(base, {**train, "learner": learner})


def _default_train() -> TrainConfig:
    return from_dict(TrainConfig, generalist_train({}), "train")


def _default_maps() -> RandomMapConfig:
    return from_dict(RandomMapConfig, GENERALIST_MAPS, "maps")


@dataclass(frozen=True)
class GeneralistConfig:
    """One policy trained on a bank of random maps of one shape."""

    maps: RandomMapConfig = field(default_factory=_default_maps)
    """How training maps are drawn: RandomMapConfig's defaults with GENERALIST_MAPS over them
    (20×20×10 at 10 % clutter, half built around a detour structure, start and goal drawn at
    least half the grid diagonal apart)."""
    train_maps: int = 256
    """Maps in the training bank; each episode draws one uniformly (assumed; docs/generalist.md
    measures 256)."""
    map_seed_offset: int = 0
    """Training maps use seeds [map_seed_offset, map_seed_offset + train_maps)."""
    train: TrainConfig = field(default_factory=_default_train)
    """Learner, MDP, episodes and seeds: a one-map run's defaults with GENERALIST_TRAIN and
    GENERALIST_LEARNER over them (then the variant's switches); the observation must be
    "patch"."""

    @classmethod
    def resolve_config(cls, data: dict[str, Any]) -> dict[str, Any]:
        """``data`` with its ``maps`` laid over GENERALIST_MAPS and its ``train`` over the
        generalist's (:func:`generalist_train`)."""
        out = dict(data)
        maps = data.get("maps", {})
        if isinstance(maps, dict):
            out["maps"] = merge(GENERALIST_MAPS, maps)
        train = data.get("train", {})
        if not isinstance(train, TrainConfig):
            out["train"] = generalist_train(train)
        return out

    def __post_init__(self) -> None:
        if self.train_maps < 1:
            raise ConfigError(f"train_maps must be ≥ 1, got {self.train_maps}")
        if self.map_seed_offset < 0:
            raise ConfigError(f"map_seed_offset must be ≥ 0, got {self.map_seed_offset}")
        if self.map_seed_offset + self.train_maps > HELD_OUT_SEED_BASE:
            raise ConfigError(
                f"map_seed_offset + train_maps = {self.map_seed_offset + self.train_maps} must "
                f"be ≤ {HELD_OUT_SEED_BASE:,}: seeds from there on are the held-out maps"
            )
        kind = self.train.observation.kind
        if kind not in GENERALIST_OBSERVATIONS:
            raise ConfigError(
                f"train.observation.kind must be 'patch' (or, with a sensor, 'belief_patch') for "
                f"a generalist, got {kind!r}: {kind!r} encodes where the agent is on one map, "
                "or all of it (it cannot carry over to unseen maps); set "
                "train.observation.kind=patch"
            )

    @property
    def map_seeds(self) -> range:
        """Seeds of the training maps."""
        return range(self.map_seed_offset, self.map_seed_offset + self.train_maps)


def generalist_config(
    path: str | Path | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    **fields: Any,
) -> GeneralistConfig:
    """:func:`~uavnav.config.load_config` for a generalist: its defaults ← the variant's
    switches ← YAML file ← ``key=value`` overrides ← ``fields`` (the flags given)."""
    return load_config(GeneralistConfig, path, overrides, fields)


def observation_record(obs: ObservationConfig, shape: tuple[int, int, int]) -> dict[str, Any]:
    return {**to_dict(obs), "size": obs.size(shape)}
