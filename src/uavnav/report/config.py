"""Settings of ``uavnav report``: statistics, smoothing and animation size."""

from __future__ import annotations

from dataclasses import dataclass

from uavnav.errors import ConfigError


@dataclass(frozen=True)
class ReportConfig:
    """How the report aggregates seeds and how large its pictures are."""

    success_window: int = 100
    """Episodes in the rolling window of 'final success rate' and 'first 100 % success'
    (clamped to the run's episode count when the run is shorter)."""
    smoothing_window: int = 20
    """Trailing moving-average window (episodes) applied per seed to reward, steps, loss and
    mean Q before averaging over seeds; epsilon and success rate are drawn unsmoothed."""
    confidence: float = 0.95
    """Coverage of every confidence interval and training-curve band."""
    resamples: int = 2000
    """Bootstrap resamples per interval."""
    bootstrap_seed: int = 0
    """Seed of the numpy Generator behind every bootstrap (each interval starts afresh from it)."""
    animation_frames: int = 150
    """Frames of the flight animation (at most)."""
    animation_fps: int = 15
    """Frames per second of the GIF/MP4."""
    max_policy_arrows: int = 400
    """Most greedy-action arrows drawn per policy view; beyond it only cells near the path."""

    def __post_init__(self) -> None:
        for name in ("success_window", "smoothing_window", "resamples", "animation_fps"):
            if getattr(self, name) < 1:
                raise ConfigError(f"report.{name} must be >= 1, got {getattr(self, name)}")
        if self.animation_frames < 2:
            raise ConfigError(f"report.animation_frames must be >= 2, got {self.animation_frames}")
        if self.max_policy_arrows < 1:
            raise ConfigError(
                f"report.max_policy_arrows must be >= 1, got {self.max_policy_arrows}"
            )
        if not 0 < self.confidence < 1:
            raise ConfigError(f"report.confidence must be in (0, 1), got {self.confidence}")
