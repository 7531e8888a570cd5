"""Bad learner and training configs raise ConfigError naming the field."""

from __future__ import annotations

from dataclasses import replace

import pytest

from uavnav.errors import ConfigError
from uavnav.learn.config import VARIANTS, LearnerConfig, TrainConfig, train_config


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"per_alpha": 1.5}, "learner.per_alpha"),
        ({"per_beta": -0.1}, "learner.per_beta"),
        ({"tiebreak_delta": -1.0}, "learner.tiebreak_delta"),
        ({"buffer_size": 1000}, "learner.buffer_size"),  # blocks of 32: 1000 is no multiple
        ({"gamma": 1.2}, "learner.gamma"),
        ({"batch_size": 0}, "learner.batch_size"),
        ({"batch_size": 512, "buffer_size": 256}, "learner.batch_size"),
        ({"replay": "rank"}, "learner.replay"),
        ({"hidden": ()}, "learner.hidden"),
        ({"epsilon_end": 0.5, "epsilon_start": 0.2}, "epsilon_end"),
        ({"tau": 0.0}, "learner.tau"),
        ({"average_rate": 0.0}, "learner.average_rate"),
        ({"average_rate": 1.5}, "learner.average_rate"),
        ({"final_lr_fraction": 0.0}, "learner.final_lr_fraction"),
        ({"final_lr_fraction": 1.5}, "learner.final_lr_fraction"),
    ],
)
def test_bad_learner_config_raises(fields: dict, name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        LearnerConfig(**fields)


def test_buffer_size_multiple_of_its_block_is_accepted() -> None:
    assert LearnerConfig(buffer_size=1024).buffer_size == 1024  # blocks of 32
    assert LearnerConfig(buffer_size=256).buffer_size == 256  # blocks of 16


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"variant": "dqn-xl"}, "unknown variant"),
        ({"seeds": ()}, "seeds"),
        ({"seeds": (1, 1)}, "distinct"),
        ({"episodes": 0}, "episodes"),
    ],
)
def test_bad_train_config_raises(fields: dict, name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        TrainConfig(**fields)


def test_train_config_routes_errors_and_overrides() -> None:
    with pytest.raises(ConfigError, match="unknown variant"):
        train_config("dqn-xl")
    with pytest.raises(ConfigError, match="per_alpha"):
        train_config("proposed", overrides=["learner.per_alpha=1.5"])
    with pytest.raises(ConfigError, match="unknown config key"):
        train_config("proposed", overrides=["learner.alpha=0.5"])
    with pytest.raises(ConfigError, match="seeds"):
        train_config("proposed", seeds=[])
    # Explicit settings win over the preset; the preset's other switches stay.
    cfg = train_config("proposed", overrides=["learner.l2=0"])
    assert cfg.learner.l2 == 0.0 and cfg.learner.replay == "prioritized" and cfg.learner.tiebreak


def test_presets_differ_only_in_their_switches() -> None:
    base = LearnerConfig()
    for name, switches in VARIANTS.items():
        cfg = train_config(name).learner
        changed = {k for k in vars(base) if getattr(cfg, k) != getattr(base, k)}
        assert changed <= set(switches), name


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_train_config_holds_the_switches_its_name_says(variant: str) -> None:
    """No second truth: TrainConfig(variant=v) trains v's switches, however it is built."""
    from uavnav.config.convert import from_dict

    built = TrainConfig(variant=variant)
    assert built.learner == train_config(variant).learner
    for name, value in VARIANTS[variant].items():
        assert getattr(built.learner, name) == value, name
    partial = from_dict(TrainConfig, {"variant": variant, "learner": {"gamma": 0.9}})
    assert partial.learner == replace(built.learner, gamma=0.9)


def test_the_default_train_config_is_the_proposed_learner() -> None:
    cfg = TrainConfig()
    assert cfg.variant == "proposed"
    assert cfg.learner.replay == "prioritized" and cfg.learner.tiebreak and cfg.learner.l2 == 1e-4
