"""Aggregate statistics over seeds, as rliable (Agarwal et al., NeurIPS 2021) defines them.

- IQM is the 25 % trimmed mean over all runs (``scipy.stats.trim_mean(x, 0.25)``: ``int(0.25 n)``
  values cut from each end), rliable's ``aggregate_iqm``.
- Confidence intervals are percentile intervals of a stratified bootstrap: the runs of each task
  (column) are resampled with replacement, independently per task; ``resamples`` draws from a
  seeded :class:`numpy.random.Generator`. With one task (one map) this is the plain bootstrap
  over seeds.
- Probability of improvement P(X > Y) counts ties as ½ (the Mann–Whitney U statistic divided by
  n·m), averaged over tasks; its interval resamples X and Y independently.
- Training-curve bands are the mean over seeds ± t·sem (Student t with n−1 degrees of freedom),
  the usual 95 % confidence band of the mean curve.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import stats as sps

from uavnav.records.summary_file import Interval

Aggregate = Literal["iqm", "mean"]


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its bootstrap confidence interval."""

    value: float
    low: float
    high: float
    n: int
    """Number of runs (seeds) behind the estimate; 0 means no data (all fields NaN)."""

    def as_interval(self) -> Interval:
        """The estimate as summary.json's record (NaN as None)."""

        def clean(v: float) -> float | None:
            return None if np.isnan(v) else float(v)

        return Interval(clean(self.value), clean(self.low), clean(self.high), self.n)

    def as_dict(self) -> dict[str, float | int | None]:
        """:meth:`as_interval` as JSON-ready data."""
        return self.as_interval().to_json()


def format_estimate(est: Interval, digits: int = 2, scale: float = 1.0) -> str:
    """An interval as ``value [low, high]`` times ``scale``, ``n/a`` without data: the one way
    the report's tables and claim sentences write an estimate."""
    if est.value is None or est.low is None or est.high is None:
        return "n/a"
    v, lo, hi = (scale * x for x in (est.value, est.low, est.high))
    return f"{v:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _as_runs_by_tasks(scores: np.ndarray | list[float]) -> np.ndarray:
    arr = np.asarray(scores, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"scores must be (runs,) or (runs, tasks), got shape {arr.shape}")
    return arr


def _trimmed_mean_last(x: np.ndarray) -> np.ndarray:
    """25 % trimmed mean over the last axis (sorted copy; cuts int(0.25 n) from each end)."""
    n = x.shape[-1]
    k = int(0.25 * n)
    return np.sort(x, axis=-1)[..., k : n - k].mean(axis=-1)


def _aggregate(samples: np.ndarray, how: Aggregate) -> np.ndarray:
    """Aggregate (..., runs, tasks) to (...): IQM over all runs and tasks, or mean of means."""
    if how == "iqm":
        return _trimmed_mean_last(samples.reshape(*samples.shape[:-2], -1))
    if how == "mean":
        return samples.mean(axis=-2).mean(axis=-1)
    raise ValueError(f"aggregate must be 'iqm' or 'mean', got {how!r}")


def iqm(scores: np.ndarray | list[float]) -> float:
    """Interquartile mean of all runs (and tasks)."""
    arr = _as_runs_by_tasks(scores)
    if arr.size == 0:
        return float("nan")
    return float(_aggregate(arr, "iqm"))


def _rng(seed: int | np.random.Generator) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def _percentile_interval(boot: np.ndarray, confidence: float) -> tuple[float, float]:
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    alpha = 100 * (1 - confidence) / 2
    low, high = np.percentile(boot, [alpha, 100 - alpha])
    return float(low), float(high)


def stratified_resample(scores: np.ndarray, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """(resamples, runs, tasks): each task's runs drawn with replacement, tasks independent."""
    runs, tasks = scores.shape
    idx = rng.integers(0, runs, size=(resamples, runs, tasks))
    return scores[idx, np.arange(tasks)]


def interval_estimate(
    scores: np.ndarray | list[float],
    aggregate: Aggregate = "iqm",
    *,
    resamples: int = 2000,
    confidence: float = 0.95,
    seed: int | np.random.Generator = 0,
) -> Estimate:
    """IQM or mean of ``scores`` (runs,) or (runs, tasks) with a stratified-bootstrap CI.

    NaN runs are dropped (1-D input only); no run at all gives an all-NaN estimate with n = 0.
    """
    arr = _as_runs_by_tasks(scores)
    if arr.shape[1] == 1:
        arr = arr[~np.isnan(arr[:, 0])]
    if arr.shape[0] == 0:
        nan = float("nan")
        return Estimate(nan, nan, nan, 0)
    value = float(_aggregate(arr, aggregate))
    boot = _aggregate(stratified_resample(arr, resamples, _rng(seed)), aggregate)
    low, high = _percentile_interval(boot, confidence)
    return Estimate(value, low, high, int(arr.shape[0]))


def _improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + ½ P(X = Y) over (..., runs_x, tasks) and (..., runs_y, tasks), task-averaged."""
    diff = x[..., :, None, :] - y[..., None, :, :]
    per_task = ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(-3, -2))
    return per_task.mean(axis=-1)


def probability_of_improvement(x: np.ndarray | list[float], y: np.ndarray | list[float]) -> float:
    """P(X > Y), ties counting ½, averaged over tasks (rliable's ``probability_of_improvement``)."""
    ax, ay = _as_runs_by_tasks(x), _as_runs_by_tasks(y)
    if ax.shape[1] != ay.shape[1]:
        raise ValueError(f"x and y must have the same tasks, got {ax.shape} and {ay.shape}")
    if ax.shape[0] == 0 or ay.shape[0] == 0:
        return float("nan")
    return float(_improvement(ax, ay))


def improvement_estimate(
    x: np.ndarray | list[float],
    y: np.ndarray | list[float],
    *,
    resamples: int = 2000,
    confidence: float = 0.95,
    seed: int | np.random.Generator = 0,
) -> Estimate:
    """P(X > Y) with a CI from resampling X's and Y's runs independently (stratified by task).

    NaN runs are dropped (1-D input); ``n`` is the smaller run count of the two.
    """
    ax, ay = _as_runs_by_tasks(x), _as_runs_by_tasks(y)
    if ax.shape[1] == 1:
        ax, ay = ax[~np.isnan(ax[:, 0])], ay[~np.isnan(ay[:, 0])]
    if ax.shape[0] == 0 or ay.shape[0] == 0:
        nan = float("nan")
        return Estimate(nan, nan, nan, 0)
    value = probability_of_improvement(ax, ay)
    rng = _rng(seed)
    bx = stratified_resample(ax, resamples, rng)
    by = stratified_resample(ay, resamples, rng)
    low, high = _percentile_interval(_improvement(bx, by), confidence)
    return Estimate(value, low, high, int(min(ax.shape[0], ay.shape[0])))


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average over ``window`` episodes, ignoring NaN (NaN where all are NaN).

    The first ``window - 1`` points average the episodes seen so far, so the curve starts at
    episode 1 rather than being shifted.
    """
    if window < 1:
        raise ValueError(f"window must be >= 1 episode, got {window}")
    v = np.asarray(values, dtype=float)
    ok = ~np.isnan(v)
    csum = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    ccount = np.concatenate([[0], np.cumsum(ok)])
    hi = np.arange(1, len(v) + 1)
    lo = np.maximum(hi - window, 0)
    count = ccount[hi] - ccount[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (csum[hi] - csum[lo]) / np.maximum(count, 1), np.nan)


def curve_band(
    curves: np.ndarray, confidence: float = 0.95
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds of ``curves`` (seeds, episodes) and its t-interval (low, high).

    NaN entries are left out per episode; with fewer than two seeds at an episode the band
    collapses onto the mean.
    """
    c = np.atleast_2d(np.asarray(curves, dtype=float))
    ok = ~np.isnan(c)
    n = ok.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = np.where(ok, c, 0.0).sum(axis=0)
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
        sq = np.where(ok, (c - mean) ** 2, 0.0).sum(axis=0)
        sem = np.sqrt(sq / np.maximum(n - 1, 1)) / np.sqrt(np.maximum(n, 1))
        t = sps.t.ppf(0.5 + confidence / 2, np.maximum(n - 1, 1))
    half = np.where(n >= 2, t * sem, 0.0)
    return mean, mean - half, mean + half


def episodes_to_full_success(success: np.ndarray, window: int = 100) -> int | None:
    """Episodes trained until the last ``window`` episodes were all successes; None if never.

    Only full windows count: at episode e (1-based) the window is episodes e−window+1 … e, so
    the answer is at least ``window``.
    """
    if window < 1:
        raise ValueError(f"window must be >= 1 episode, got {window}")
    s = np.asarray(success, dtype=float) > 0.5
    if len(s) < window:
        return None
    csum = np.concatenate([[0], np.cumsum(s)])
    full = np.nonzero(csum[window:] - csum[:-window] == window)[0]
    return int(full[0] + window) if len(full) else None
