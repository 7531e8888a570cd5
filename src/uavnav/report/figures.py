"""The report's PNG figures (matplotlib, Agg): policy/waypoint/flight views, training curves,
top view and path lengths.

Every figure has a fixed size (:data:`~uavnav.report.style.FIGSIZE`) at
:data:`~uavnav.report.style.DPI`, so its pixel size is known, and is written atomically.
Positions are metric (metres, from :meth:`GridMap.to_metric`); lengths in the bar chart are grid
units, as in the paper.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from uavnav.io import atomic_path
from uavnav.maps import MOVES, GridMap
from uavnav.report import stats
from uavnav.report.config import ReportConfig
from uavnav.report.paper_claims import PAPER_LENGTH_CELLS
from uavnav.report.run_records import CURVES, LearnerRun, RunData
from uavnav.report.style import (
    DPI,
    FIGSIZE,
    GOAL_COLOR,
    OBSTACLE_COLOR,
    REFERENCES,
    START_COLOR,
    learner_color,
)
from uavnav.report.voxels import exposed_faces, footprint_height

#: Panel title and y label of each training curve.
CURVE_LABELS: dict[str, tuple[str, str]] = {
    "reward": ("Episode return", "unshaped return"),
    "steps": ("Episode length", "steps"),
    "loss": ("TD loss", "mean TD loss (log scale)"),
    "epsilon": ("Exploration rate", "ε"),
    "success_rate": ("Rolling success rate", "success over last 100 episodes"),
    "mean_q": ("Mean max Q", "mean over states of max_a Q"),
}
#: Colour of the paper's 10.72 line (distinct from every learner's).
PAPER_COLOR = "#b8860b"
#: Curves smoothed before averaging (epsilon is a schedule; success_rate is already rolling).
SMOOTHED = ("reward", "steps", "loss", "mean_q")


def _figure(kind: str) -> Figure:
    return plt.figure(figsize=FIGSIZE[kind], dpi=DPI, layout="constrained")


def save_figure(fig: Figure, path: Path) -> Path:
    """Save at the fixed DPI (no tight bbox, so the pixel size is the figure size) and close."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png", facecolor="white")
    plt.close(fig)
    return path


# -- 3D helpers ----------------------------------------------------------------------------------
def draw_obstacles_3d(ax: Any, grid: GridMap, alpha: float = 0.18) -> None:
    """Obstacles as one semi-transparent collection of their exposed faces."""
    quads = exposed_faces(grid)
    if len(quads):
        ax.add_collection3d(
            Poly3DCollection(
                quads, facecolor=OBSTACLE_COLOR, edgecolor="#5a5a5a", linewidth=0.2, alpha=alpha
            )
        )


def setup_axes_3d(ax: Any, grid: GridMap) -> None:
    """Grid extent as limits, true proportions, metric axis labels, one fixed view angle."""
    lo = np.asarray(grid.origin)
    hi = lo + np.asarray(grid.shape) * np.asarray(grid.cell_size)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo), zoom=0.88)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)", labelpad=2)
    ax.view_init(elev=28, azim=-58)


def draw_start_goal_3d(ax: Any, grid: GridMap) -> None:
    s, g = grid.to_metric(np.array(grid.start)), grid.to_metric(np.array(grid.goal))
    ax.scatter(
        *s,
        s=90,
        c=START_COLOR,
        edgecolors="black",
        marker="o",
        depthshade=False,
        label="start",
        zorder=10,
    )
    ax.scatter(
        *g,
        s=220,
        c=GOAL_COLOR,
        edgecolors="black",
        marker="*",
        depthshade=False,
        label="goal",
        zorder=10,
    )


def policy_cells(actions: np.ndarray, path: np.ndarray, max_arrows: int) -> np.ndarray:
    """Free cells (n, 3) whose greedy arrow is drawn: all of them on small maps; else those
    within one cell (Chebyshev) of the greedy path, thinned evenly to ``max_arrows``."""
    free = np.argwhere(actions >= 0)
    if len(free) > max_arrows:
        near = np.abs(free[:, None, :] - path[None, :, :]).max(axis=2).min(axis=1) <= 1
        free = free[near]
    if len(free) > max_arrows:
        free = free[np.linspace(0, len(free) - 1, max_arrows).round().astype(int)]
    return free


def _policy_panel(ax: Any, run: RunData, learner: LearnerRun, seed: int, cfg: ReportConfig):
    grid, ev = run.grid, learner.evals[seed]
    color = learner_color(learner.name)
    draw_obstacles_3d(ax, grid)
    cells = policy_cells(ev.greedy_actions, ev.path, cfg.max_policy_arrows)
    pos = grid.to_metric(cells)
    vec = MOVES[ev.greedy_actions[tuple(cells.T)]] * np.asarray(grid.cell_size)
    shown = "all" if len(cells) == int((ev.greedy_actions >= 0).sum()) else "near-path"
    ax.quiver(
        *pos.T,
        *vec.T,
        length=0.55,
        normalize=False,
        color=color,
        linewidth=0.8,
        arrow_length_ratio=0.35,
        alpha=0.8,
        label=f"greedy action ({shown} free cells)",
    )
    path_m = grid.to_metric(ev.path)
    ax.plot(*path_m.T, color="black", linewidth=1.6, label=f"greedy path ({ev.outcome})")
    draw_start_goal_3d(ax, grid)
    setup_axes_3d(ax, grid)
    ax.set_title(f"Greedy policy, seed {seed}")


def _waypoint_panel(ax: Any, run: RunData, learner: LearnerRun, seed: int) -> None:
    grid, color = run.grid, learner_color(learner.name)
    draw_obstacles_3d(ax, grid)
    flight = learner.flight(seed)
    grid_path = flight.grid_path if flight else learner.evals[seed].path
    gp = grid.to_metric(grid_path)
    ax.plot(
        *gp.T,
        color=color,
        linewidth=4.0,
        marker="o",
        markersize=5,
        alpha=0.55,
        label=f"grid path ({len(grid_path) - 1} steps)",
    )
    if flight is not None:
        wp = grid.to_metric(flight.waypoints_cells)
        ax.plot(
            *wp.T,
            color="black",
            linewidth=1.2,
            linestyle="--",
            marker="D",
            markersize=6,
            label=f"pruned waypoints ({len(wp)}, {flight.planned_length_cells:.2f} cells)",
        )
    draw_start_goal_3d(ax, grid)
    setup_axes_3d(ax, grid)
    ax.set_title("Grid path and pruned waypoints")


def _flight_panel(ax: Any, run: RunData, learner: LearnerRun, seed: int) -> None:
    grid, color = run.grid, learner_color(learner.name)
    draw_obstacles_3d(ax, grid)
    flight = learner.flight(seed)
    if flight is None:
        ax.text2D(
            0.5,
            0.5,
            "no greedy path reached the goal:\nnothing was flown",
            transform=ax.transAxes,
            ha="center",
            va="center",
            bbox=dict(facecolor="white", edgecolor="#999999"),
        )
    else:
        ax.plot(
            *flight.reference.T,
            color="black",
            linewidth=1.2,
            linestyle="--",
            label="min-snap reference",
        )
        ax.plot(
            *flight.flown.T,
            color=color,
            linewidth=2.0,
            label=f"flown ({flight.t[-1]:.1f} s, RMSE {1000 * flight.rmse_m:.3f} mm)",
        )
    draw_start_goal_3d(ax, grid)
    setup_axes_3d(ax, grid)
    ax.set_title("Smooth trajectory flown")


def plot_learner_views(
    run: RunData, name: str, path: Path, config: ReportConfig | None = None
) -> Path:
    """The paper's three views of one learner's representative seed, side by side."""
    cfg = config or ReportConfig()
    learner = run.learners[name]
    seed = learner.representative_seed()
    fig = _figure("views")
    axes = [fig.add_subplot(1, 3, i + 1, projection="3d") for i in range(3)]
    _policy_panel(axes[0], run, learner, seed, cfg)
    _waypoint_panel(axes[1], run, learner, seed)
    _flight_panel(axes[2], run, learner, seed)
    for ax in axes:
        ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    fig.suptitle(
        f"{name} on map '{run.grid.name}' (seed {seed}; grey boxes: obstacles)",
        fontsize=14,
        color=learner_color(name),
    )
    return save_figure(fig, path)


# -- training curves -----------------------------------------------------------------------------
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
    fig = _figure("curves")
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


# -- top view ------------------------------------------------------------------------------------
def plot_top_view(run: RunData, path: Path) -> Path:
    """Every learner's flown x–y track over the obstacle footprint, with the references."""
    grid = run.grid
    fig = _figure("top_view")
    ax = fig.add_subplot(1, 1, 1)
    lo = np.asarray(grid.origin)
    hi = lo + np.asarray(grid.shape) * np.asarray(grid.cell_size)
    height = footprint_height(grid)
    shown = np.ma.masked_equal(height, 0.0).T  # rows → x (horizontal), cols → y (vertical)
    image = ax.imshow(
        shown,
        origin="lower",
        extent=(lo[0], hi[0], lo[1], hi[1]),
        cmap="Greys",
        vmin=0,
        vmax=grid.shape[2] * grid.cell_size[2],
        interpolation="nearest",
    )
    fig.colorbar(image, ax=ax, shrink=0.8, label="top of highest obstacle above the floor (m)")
    for name, ref in run.references.items():
        style = REFERENCES[name]
        pts = grid.to_metric(ref.waypoints)
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            color=style["color"],
            linestyle=style["linestyle"],
            linewidth=1.8,
            label=f"{style['label']}: {ref.length:.2f} cells",
        )
    n = len(run.learners)
    for j, (name, learner) in enumerate(run.learners.items()):
        width = 1.5 + 4.0 * (n - 1 - j) / max(n - 1, 1)  # first drawn widest: overlaps stay seen
        k = len(learner.flights)
        for i, flight in enumerate(sorted(learner.flights, key=lambda f: f.seed)):
            ax.plot(
                flight.flown[:, 0],
                flight.flown[:, 1],
                color=learner_color(name),
                linewidth=width,
                alpha=0.8,
                solid_capstyle="round",
                label=f"{name} flown ({k} seed{'s' if k > 1 else ''})" if i == 0 else None,
            )
        if not learner.flights:
            ax.plot([], [], color=learner_color(name), label=f"{name}: nothing flown")
    s, g = grid.to_metric(np.array(grid.start)), grid.to_metric(np.array(grid.goal))
    ax.scatter(*s[:2], s=110, c=START_COLOR, edgecolors="black", zorder=5, label="start")
    ax.scatter(*g[:2], s=260, c=GOAL_COLOR, edgecolors="black", marker="*", zorder=5, label="goal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.25)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    ax.set_title(f"Top view of the flown trajectories, map '{grid.name}'")
    return save_figure(fig, path)


# -- path lengths --------------------------------------------------------------------------------
def plot_lengths(run: RunData, summary: dict[str, Any], path: Path) -> Path:
    """Waypoint and flown path lengths per learner (mean over seeds, CI bars, seeds as dots)."""
    fig = _figure("lengths")
    ax = fig.add_subplot(1, 1, 1)
    names = list(run.learners)
    kinds = (
        ("planned_length_cells", "waypoint path", None),
        ("flown_length_cells", "flown trajectory", "//"),
    )
    width = 0.38
    rng = np.random.default_rng(0)  # horizontal jitter of the seed dots only
    for k, (key, _, hatch) in enumerate(kinds):
        for i, name in enumerate(names):
            entry = summary["learners"][name][key]
            est = entry["mean"]
            x = i + (k - 0.5) * width
            if est["value"] is None:
                ax.text(x, 0, "none\nflown", ha="center", va="bottom", fontsize=8)
                continue
            err = [[est["value"] - est["low"]], [est["high"] - est["value"]]]
            ax.bar(
                x,
                est["value"],
                width=width * 0.92,
                color=learner_color(name),
                alpha=0.55 if hatch else 0.9,
                hatch=hatch,
                edgecolor="black",
                yerr=err,
                capsize=4,
            )
            ax.text(
                x,
                est["high"],
                f"{est['value']:.2f}\nn={est['n']}",
                ha="center",
                va="bottom",
                fontsize=8,
            )
            vals = [v for v in entry["values"] if v is not None]
            ax.scatter(
                x + rng.uniform(-0.08, 0.08, len(vals)),
                vals,
                s=14,
                color="black",
                zorder=4,
                label="one seed" if (i == 0 and k == 0) else None,
            )
    for name, ref in run.references.items():
        style = REFERENCES[name]
        ax.axhline(
            ref.length,
            color=style["color"],
            linestyle=style["linestyle"],
            linewidth=1.4,
            label=f"{style['label']} ({ref.length:.2f})",
        )
    ax.axhline(
        PAPER_LENGTH_CELLS,
        color=PAPER_COLOR,
        linestyle="-.",
        linewidth=1.4,
        label=f"paper's proposed ({PAPER_LENGTH_CELLS}, paper's map)",
    )
    ax.set_xticks(range(len(names)), names)
    ax.set_xlabel("learner")
    ax.set_ylabel("path length (grid units)")
    tops = [PAPER_LENGTH_CELLS] + [r.length for r in run.references.values()]
    for name in names:
        for key, _, _ in kinds:
            high = summary["learners"][name][key]["mean"]["high"]
            tops.append(high if high is not None else 0.0)
    ax.set_ylim(0, 1.18 * max(tops))
    ax.grid(axis="y", alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Patch(facecolor="#bbbbbb", edgecolor="black", hatch=h, label=label) for _, label, h in kinds
    ]
    ax.legend(handles=handles, loc="lower right", fontsize=8, framealpha=0.9)
    ax.set_title(
        f"Path length per learner: bar = mean over seeds, whisker = "
        f"{100 * summary['settings']['confidence']:.0f} % bootstrap CI"
    )
    return save_figure(fig, path)


def write_figures(
    run: RunData, summary: dict[str, Any], out_dir: Path, config: ReportConfig | None = None
) -> list[Path]:
    """Every figure of the report into ``out_dir``; returns their paths in report order."""
    cfg = config or ReportConfig()
    out_dir = Path(out_dir)
    paths = [
        plot_curve_comparison(run, out_dir / "curves_all.png", cfg),
        plot_top_view(run, out_dir / "top_view.png"),
        plot_lengths(run, summary, out_dir / "lengths.png"),
    ]
    for name in run.learners:
        paths.append(plot_learner_views(run, name, out_dir / f"views_{name}.png", cfg))
        paths.append(plot_learner_curves(run, name, out_dir / f"curves_{name}.png", cfg))
    return paths
