from __future__ import annotations

import pytest

from uavnav.errors import ConfigError
from uavnav.learn.config import VARIANTS, TrainConfig
from uavnav.learn.generalist import GeneralistConfig, generalist_config
from uavnav.maps.held_out import HELD_OUT_SEED_BASE


@pytest.mark.parametrize("kind", ["coords", "onehot"])
def test_refuses_encodings_a_generalist_cannot_carry(kind: str) -> None:
    with pytest.raises(ConfigError, match=f"observation.kind must be 'patch'.*got '{kind}'"):
        generalist_config(overrides=[f"train.observation.kind={kind}"])


def test_refuses_a_raw_train_config_with_coords() -> None:
    with pytest.raises(ConfigError, match="patch"):
        GeneralistConfig(train=TrainConfig())  # TrainConfig's own default is coords


def test_defaults_are_patch_and_the_proposed_switches() -> None:
    cfg = generalist_config()
    assert cfg.train.observation.kind == "patch"
    assert cfg.train.variant == "proposed"
    for key, value in VARIANTS["proposed"].items():
        assert getattr(cfg.train.learner, key) == value
    assert cfg.maps.shape == (20, 20, 10) and cfg.maps.density == 0.1
    assert set(cfg.maps.structures) == {"cup", "lid", "gap1", "gap2", "corridor"}
    assert cfg.maps.structure_prob == 0.5
    assert cfg.map_seeds == range(0, 256)
    # The measured generalist settings sit on top of the preset's switches.
    assert cfg.train.learner.network == "planner"
    assert cfg.train.learner.plan_iterations == 80
    assert cfg.train.learner.tiebreak_delta == 0.0  # exact ties only
    assert cfg.train.episodes == 1500


def test_variant_switches_then_explicit_overrides() -> None:
    cfg = generalist_config(overrides=["train.variant=dqn-er", "train.learner.tiebreak=true"])
    assert cfg.train.learner.replay == "uniform"
    assert cfg.train.learner.tiebreak is True  # explicit value beats the preset's default


def test_training_seeds_stay_below_the_held_out_seeds() -> None:
    generalist_config(overrides=[f"map_seed_offset={HELD_OUT_SEED_BASE - 10}", "train_maps=10"])
    with pytest.raises(ConfigError, match="held-out"):
        generalist_config(overrides=[f"map_seed_offset={HELD_OUT_SEED_BASE - 10}", "train_maps=11"])


def test_unknown_key_is_named() -> None:
    with pytest.raises(ConfigError, match="train_mapz"):
        generalist_config(overrides=["train_mapz=3"])


def test_the_dataclass_and_the_loader_agree_on_every_default() -> None:
    """Defaults stored once: GeneralistConfig() is what `train-generalist` trains by default."""
    from uavnav.config.convert import from_dict

    assert GeneralistConfig() == generalist_config()
    assert GeneralistConfig().train_maps == 256 and GeneralistConfig().train.episodes == 1500
    assert GeneralistConfig().maps.density == 0.1 and GeneralistConfig().maps.structure_prob == 0.5
    built = from_dict(GeneralistConfig, {"train": {"variant": "dqn", "seeds": [0, 1]}})
    assert built == generalist_config(overrides=["train.variant=dqn"], train={"seeds": [0, 1]})
    assert built.train.learner.replay == "none" and built.train.learner.network == "planner"
    partial = from_dict(GeneralistConfig, {"maps": {"density": 0.2}})
    assert partial.maps.density == 0.2 and partial.maps.structure_prob == 0.5


def test_the_variant_switches_lie_over_the_generalist_learner() -> None:
    plus = generalist_config(
        overrides=["train.variant=proposed-plus", "train.learner.network=mlp"]
    ).train.learner
    assert plus.learning_rate == VARIANTS["proposed-plus"]["learning_rate"]  # not 2e-4
    assert plus.exploring_starts is True  # the variant's switch, absent from the generalist's
