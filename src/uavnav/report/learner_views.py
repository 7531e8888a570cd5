"""The paper's three views of one learner, side by side: greedy policy, waypoints, flight.

Each view is a 3D panel on the map's scene (:mod:`uavnav.report.scene_3d`) for the learner's
representative seed: the greedy action of the free cells with the greedy path, the grid path
with the waypoints it was pruned to, and the minimum-snap reference with the flown trajectory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uavnav.maps import MOVES
from uavnav.report.config import ReportConfig
from uavnav.report.level_of_detail import ObstacleSurface, obstacle_surface
from uavnav.report.png_figure import new_figure, save_figure
from uavnav.report.run_data import LearnerRun, RunData
from uavnav.report.scene_3d import PANEL_FACES, draw_start_goal_3d, draw_surface_3d, setup_axes_3d
from uavnav.report.style import learner_color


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


def _policy_panel(
    ax: Any,
    run: RunData,
    learner: LearnerRun,
    seed: int,
    cfg: ReportConfig,
    surface: ObstacleSurface,
) -> None:
    grid, ev = run.grid, learner.evals[seed]
    color = learner_color(learner.name)
    draw_surface_3d(ax, grid, surface)
    if ev.greedy_actions is None:  # a run with a sensor: the path alone
        path_m = grid.to_metric(ev.path)
        ax.plot(
            *path_m.T, color=color, linewidth=1.6, label=f"path through the sensor ({ev.outcome})"
        )
        draw_start_goal_3d(ax, grid)
        setup_axes_3d(ax, grid)
        ax.set_title(f"Path through the sensor, seed {seed}")
        return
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


def _waypoint_panel(
    ax: Any, run: RunData, learner: LearnerRun, seed: int, surface: ObstacleSurface
) -> None:
    grid, color = run.grid, learner_color(learner.name)
    draw_surface_3d(ax, grid, surface)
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


def _flight_panel(
    ax: Any, run: RunData, learner: LearnerRun, seed: int, surface: ObstacleSurface
) -> None:
    grid, color = run.grid, learner_color(learner.name)
    draw_surface_3d(ax, grid, surface)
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
    fig = new_figure("views")
    axes = [fig.add_subplot(1, 3, i + 1, projection="3d") for i in range(3)]
    surface = obstacle_surface(run.grid, PANEL_FACES)  # one for the three panels
    _policy_panel(axes[0], run, learner, seed, cfg, surface)
    _waypoint_panel(axes[1], run, learner, seed, surface)
    _flight_panel(axes[2], run, learner, seed, surface)
    for ax in axes:
        ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    fig.suptitle(
        f"{name} on map '{run.grid.name}' (seed {seed}; grey boxes: obstacles"
        f"{', ' + surface.note() if surface.note() else ''})",
        fontsize=14,
        color=learner_color(name),
    )
    return save_figure(fig, path)
