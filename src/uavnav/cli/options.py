"""Flags shared by the commands that train."""

from __future__ import annotations

from uavnav.errors import ConfigError


def given_run_size(seeds: int | None, episodes: int | None) -> dict[str, object]:
    """The config fields set by ``--seeds K`` (seeds 0..K-1) and ``--episodes N``, only those
    the user gave: they override ``--config`` and ``--set``, while unset flags mask nothing."""
    given: dict[str, object] = {}
    if seeds is not None:
        if seeds < 1:
            raise ConfigError(f"--seeds must be ≥ 1, got {seeds}")
        given["seeds"] = list(range(seeds))
    if episodes is not None:
        given["episodes"] = episodes
    return given
