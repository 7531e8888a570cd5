"""The training-curve figures: six metrics.csv curves per learner, mean over seeds with a band.

One figure per learner and one with all learners overlaid, on the same 2 × 3 grid of panels
(return, length, TD loss, exploration, rolling success, mean max Q), so a learner's own figure
and the comparison read alike. The band is a t-interval of the mean over seeds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from uavnav.report import stats
from uavnav.report.config import ReportConfig
from uavnav.report.png_figure import new_figure, save_figure
from uavnav.report.run_data import CURVES, LearnerRun, RunData
from uavnav.report.style import learner_color

#: Panel title and y label of each training curve.
CURVE_LABELS: dict[str, tuple[str, str]] = {
    "reward": ("Episode return", "unshaped return"),
    "steps": ("Episode length", "steps"),
    "loss": ("TD loss", "mean TD loss (log scale)"),
    "epsilon": ("Exploration rate", "ε"),
    "success_rate": ("Rolling success rate", "success over last 100 episodes"),
    "mean_q": ("Mean max Q", "mean over states of max_a Q"),
}
#: Curves smoothed before averaging (epsilon is a schedule; success_rate is already rolling).
SMOOTHED = ("reward", "steps", "loss", "mean_q")


def curve_matrix(learner: LearnerRun, column: str, window: int) -> np.ndarray:
    """(seeds, episodes) of one metrics column, NaN-padded to the longest seed, smoothed per
    seed with a trailing ``window`` when the column is in :data:`SMOOTHED`."""
    seeds = learner.seeds
    n = max(learner.metrics[s].n_episodes for s in seeds)
    out = np.full((len(seeds), n), np.nan)
    for i, s in enumerate(seeds):
        v = learner.metrics[s].columns[column]
        out[i, : len(v)] = stats.smooth(v, window) if column in SMOOTHED else v
    return out


def _draw_curve(ax: Any, learner: LearnerRun, column: str, cfg: ReportConfig, label: str):
    mat = curve_matrix(learner, column, cfg.smoothing_window)
    mean, low, high = stats.curve_band(mat, cfg.confidence)
    x = np.arange(1, mat.shape[1] + 1)
    color = learner_color(learner.name)
    ax.plot(x, mean, color=color, linewidth=1.6, label=label)
    ax.fill_between(x, low, high, color=color, alpha=0.2, linewidth=0)


def _curve_grid(run: RunData, names: list[str], cfg: ReportConfig, title: str) -> Figure:
    fig = new_figure("curves")
    axes = fig.subplots(2, 3).ravel()
    for ax, column in zip(axes, CURVES, strict=True):
        for name in names:
            k = len(run.learners[name].seeds)
            _draw_curve(ax, run.learners[name], column, cfg, f"{name} ({k} seeds)")
        head, ylabel = CURVE_LABELS[column]
        smooth = f", smoothed over {cfg.smoothing_window} ep." if column in SMOOTHED else ""
        ax.set_title(head + smooth, fontsize=11)
        ax.set_xlabel("episode")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if (
            column == "loss"
            and np.nanmax(
                [np.nanmax(curve_matrix(run.learners[n], "loss", 1), initial=0) for n in names]
            )
            > 0
        ):
            ax.set_yscale("log")
        if column in ("success_rate", "epsilon"):
            ax.set_ylim(-0.03, 1.03)
    axes[4].legend(loc="lower right", fontsize=9)
    band = f"{100 * cfg.confidence:.0f} % t-interval of the mean over seeds"
    fig.suptitle(f"{title} — line: mean over seeds, band: {band}", fontsize=13)
    return fig


def plot_learner_curves(
    run: RunData, name: str, path: Path, config: ReportConfig | None = None
) -> Path:
    """Six training curves of one learner: mean over seeds with the confidence band."""
    fig = _curve_grid(run, [name], config or ReportConfig(), f"{name}: training curves")
    return save_figure(fig, path)


def plot_curve_comparison(run: RunData, path: Path, config: ReportConfig | None = None) -> Path:
    """All learners on the six training curves (2 × 3)."""
    fig = _curve_grid(run, list(run.learners), config or ReportConfig(), "All learners")
    return save_figure(fig, path)
