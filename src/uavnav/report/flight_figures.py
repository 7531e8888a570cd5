"""Figures of flights over a map (PNG, matplotlib): 3D path, top view, per-axis tracking.

They read only ``flight.json`` records and the map, so a run folder can be redrawn later.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from uavnav.maps.grid import GridMap
from uavnav.report.scene_3d import draw_obstacles_3d, setup_axes_3d


def _name(record: dict[str, Any]) -> str:
    return record["label"] if record.get("seed") is None else f"{record['label']} #{record['seed']}"


def _save(fig: plt.Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path


def path_3d(grid: GridMap, records: Sequence[dict[str, Any]], path: Path) -> Path:
    """Obstacles, waypoints, reference and flown paths in 3D."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    surface = draw_obstacles_3d(ax, grid, alpha=0.25)
    for record in records:
        ref, flown = np.asarray(record["reference"]), np.asarray(record["flown"])
        (line,) = ax.plot(*flown.T, lw=1.8, label=f"{_name(record)} flown")
        ax.plot(*ref.T, "--", lw=1.0, color=line.get_color(), alpha=0.7)
        ax.scatter(*np.asarray(record["waypoints_m"]).T, color=line.get_color(), s=12)
    for cell, marker in ((grid.start, "o"), (grid.goal, "*")):
        ax.scatter(*grid.to_metric(np.array(cell)), marker=marker, s=80, c="k")
    setup_axes_3d(ax, grid)  # the grid's extent and proportions, as in the report's views
    detail = f"\n(obstacles {surface.note()})" if surface.note() else ""
    ax.set_title(f"{grid.name}: flown (solid) and reference (dashed){detail}")
    ax.legend(loc="upper left", fontsize=7)
    return _save(fig, path)


def top_view(grid: GridMap, records: Sequence[dict[str, Any]], path: Path) -> Path:
    """Obstacle footprint (any altitude) with the paths seen from above."""
    fig, ax = plt.subplots(figsize=(6, 6))
    footprint = grid.occupancy.any(axis=2)
    x0, y0 = grid.origin[0], grid.origin[1]
    x1 = x0 + footprint.shape[0] * grid.cell_size[0]
    y1 = y0 + footprint.shape[1] * grid.cell_size[1]
    ax.imshow(
        footprint.T,
        origin="lower",
        extent=(x0, x1, y0, y1),
        cmap="Greys",
        alpha=0.5,
        vmin=0,
        vmax=1.5,
    )
    for record in records:
        ref, flown = np.asarray(record["reference"]), np.asarray(record["flown"])
        (line,) = ax.plot(flown[:, 0], flown[:, 1], lw=1.8, label=_name(record))
        ax.plot(ref[:, 0], ref[:, 1], "--", lw=1.0, color=line.get_color(), alpha=0.7)
        wp = np.asarray(record["waypoints_m"])
        ax.plot(wp[:, 0], wp[:, 1], "o", ms=3, color=line.get_color())
    for cell, marker in ((grid.start, "o"), (grid.goal, "*")):
        p = grid.to_metric(np.array(cell))
        ax.plot(p[0], p[1], marker, ms=10, color="k")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.set_title("top view (grey: obstacle at any altitude)")
    ax.legend(fontsize=7)
    return _save(fig, path)


def axes_tracking(records: Sequence[dict[str, Any]], path: Path) -> Path:
    """x, y, z against time: reference (dashed) and flown (solid), plus the tracking error."""
    fig, axs = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for record in records:
        t = np.asarray(record["t"])
        ref, flown = np.asarray(record["reference"]), np.asarray(record["flown"])
        color = None
        for i, label in enumerate("xyz"):
            (line,) = axs[i].plot(t, flown[:, i], lw=1.5, color=color, label=_name(record))
            color = line.get_color()
            axs[i].plot(t, ref[:, i], "--", lw=1.0, color=color)
            axs[i].set_ylabel(f"{label} (m)")
        axs[3].plot(t, 100 * np.linalg.norm(flown - ref, axis=1), color=color)
    axs[3].set_ylabel("error (cm)")
    axs[3].set_xlabel("t (s)")
    axs[0].legend(fontsize=7)
    axs[0].set_title("reference (dashed) vs flown (solid)")
    return _save(fig, path)


def flight_figures(
    grid: GridMap, records: Sequence[dict[str, Any]], folder: str | Path
) -> list[Path]:
    """Write ``path3d.png``, ``top_view.png`` and ``axes.png`` into ``folder``."""
    folder = Path(folder)
    return [
        path_3d(grid, records, folder / "path3d.png"),
        top_view(grid, records, folder / "top_view.png"),
        axes_tracking(records, folder / "axes.png"),
    ]


def monte_carlo_figure(grid: GridMap, runs: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """Per Monte-Carlo run (one row each): every trial's flown track from above over the
    obstacle footprint, and histograms of the tracking RMSE and of the min clearance (the
    configured clearance dashed)."""
    fig, axs = plt.subplots(len(runs), 3, figsize=(14, 4.5 * len(runs)), squeeze=False)
    footprint = grid.occupancy.any(axis=2)
    x0, y0 = grid.origin[0], grid.origin[1]
    extent = (
        x0,
        x0 + footprint.shape[0] * grid.cell_size[0],
        y0,
        y0 + footprint.shape[1] * grid.cell_size[1],
    )
    for row, run in zip(axs, runs, strict=True):
        top, rmse, clear = row
        top.imshow(footprint.T, origin="lower", extent=extent, cmap="Greys", alpha=0.5, vmax=1.5)
        for trial in run["per_trial"]:
            xy = np.asarray(trial["flown_xy"])
            color = "tab:red" if trial["collision"] else "tab:blue"
            top.plot(xy[:, 0], xy[:, 1], lw=0.6, alpha=0.3, color=color)
        ref = np.asarray(run["reference_xy"])
        top.plot(ref[:, 0], ref[:, 1], "k--", lw=1.0, label="reference")
        top.set_aspect("equal")
        top.set_xlabel("x (m)")
        top.set_ylabel("y (m)")
        top.set_title(
            f"{_name(run)}: {run['trials']} trials, "
            f"collision rate {100 * run['collision_rate']:.0f} %"
        )
        top.legend(fontsize=7)
        rmse.hist([100 * t["rmse_m"] for t in run["per_trial"]], bins=20, color="tab:blue")
        rmse.set_xlabel("tracking RMSE (cm)")
        rmse.set_ylabel("trials")
        rmse.set_title(
            f"RMSE p50 {100 * run['rmse_m']['p50']:.2f} cm, p95 {100 * run['rmse_m']['p95']:.2f} cm"
        )
        values = [
            t["min_clearance_m"] for t in run["per_trial"] if t["min_clearance_m"] is not None
        ]
        clear.hist(values, bins=20, color="tab:green")
        clear.axvline(run["clearance_m"], color="k", ls="--", label="configured clearance")
        clear.set_xlabel("min clearance to an obstacle cell (m)")
        clear.set_title(f"below clearance: {100 * run['below_clearance_rate']:.0f} % of trials")
        clear.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, Path(path))
