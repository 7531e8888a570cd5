"""A 3D picture of a map: semi-transparent obstacle faces, start in green, goal in red.

The obstacles are one polygon collection of their exposed faces, within a face budget
(:mod:`uavnav.report.level_of_detail`), so a 3.5 M-cell OctoMap draws in seconds. A map whose
faces had to be merged also gets a height map seen from above beside the 3D view, where walls
and corridors read that a 3D view of a big, walled map hides.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from uavnav.io import atomic_path
from uavnav.maps.grid import GridMap
from uavnav.report.level_of_detail import ObstacleSurface, obstacle_surface
from uavnav.report.voxels import footprint_height

#: Faces the 3D view draws at most (matplotlib draws ~150 k faces a second).
MAP_FACES = 250_000


def _draw_obstacles(ax: Any, surface: ObstacleSurface, altitudes: int) -> None:
    """The faces in cell coordinates, coloured by altitude so heights read at a glance; alpha
    keeps start and goal visible."""
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    mid = surface.corners[:, :, 2].mean(axis=1)
    colours = plt.get_cmap("Greys")(0.35 + 0.5 * np.clip(mid / max(altitudes, 1), 0, 1))
    colours[:, 3] = 0.35
    ax.add_collection3d(
        Poly3DCollection(
            surface.corners.astype(float),
            facecolors=colours,
            edgecolors=[(0.2, 0.2, 0.2, 0.25)],
            linewidths=0.1 if surface.merged else 0.3,  # many outlines would grey it all
            shade=True,
        )
    )


def _draw_height_map(ax: Any, grid: GridMap) -> None:
    """The top of the highest obstacle above each column (cells), with start and goal."""
    R, C, A = grid.shape
    top = footprint_height(grid) / grid.cell_size[2]
    image = ax.imshow(
        np.ma.masked_equal(top, 0.0).T,
        origin="lower",
        extent=(0, R, 0, C),
        cmap="Greys",
        vmin=0,
        vmax=A,
        interpolation="nearest",
    )
    ax.figure.colorbar(image, ax=ax, shrink=0.8, label="top of highest obstacle (cells)")
    for cell, colour in ((grid.start, "tab:green"), (grid.goal, "red")):
        ax.scatter(cell[0] + 0.5, cell[1] + 0.5, s=80, c=colour, edgecolors="black", zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("row")
    ax.set_ylabel("col")
    ax.set_title("seen from above", fontsize=9)


def draw_map(
    grid: GridMap,
    out: str | os.PathLike[str],
    elev: float = 28.0,
    azim: float = -58.0,
    dpi: int = 120,
    max_faces: int = MAP_FACES,
) -> Path:
    """Write a PNG of ``grid`` in cell coordinates (axes row, col, altitude), atomically."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    R, C, A = grid.shape
    surface = obstacle_surface(grid, max_faces)
    fig = plt.figure(figsize=(9.0, 8.0) if surface.merged else (7.0, 6.0))
    try:
        if surface.merged:
            rows = fig.add_gridspec(2, 1, height_ratios=(0.8, 1.0), hspace=0.0)
            ax = fig.add_subplot(rows[0], projection="3d")
            _draw_height_map(fig.add_subplot(rows[1]), grid)
        else:
            ax = fig.add_subplot(projection="3d")
        ax.computed_zorder = False  # start and goal stay drawn over the obstacles
        if len(surface.corners):
            _draw_obstacles(ax, surface, A)
        for cell, colour, label in ((grid.start, "tab:green", "start"), (grid.goal, "red", "goal")):
            centre = np.asarray(cell) + 0.5
            ax.scatter(
                *centre,
                s=120,
                c=colour,
                edgecolors="black",
                depthshade=False,
                label=label,
                zorder=5,
            )
            ax.text(
                *(centre + np.array([0.0, 0.0, 0.8])),
                f"{label} {tuple(cell)}",
                color=colour,
                fontsize=8,
                zorder=6,
                bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1},
            )
        ax.set_xlim(0, R)
        ax.set_ylim(0, C)
        ax.set_zlim(0, A)
        # A big map is flat and long: zoom in, and fewer ticks on its short axes.
        ax.set_box_aspect((R, C, A), zoom=1.2 if surface.merged else 1.0)
        for axis, n in zip((ax.xaxis, ax.yaxis, ax.zaxis), (R, C, A), strict=True):
            bins = max(2, round(10 * n / max(R, C, A))) if surface.merged else "auto"
            axis.set_major_locator(MaxNLocator(nbins=bins, integer=True))  # cells are integers
        ax.set_xlabel("row")
        ax.set_ylabel("col")
        ax.set_zlabel("altitude")
        ax.view_init(elev=elev, azim=azim)
        detail = f"\n{surface.note()}" if surface.note() else ""
        ax.set_title(
            f"{grid.name}: {R}×{C}×{A} cells, {100 * grid.density:.1f} % obstacles{detail}",
            fontsize=10,
        )
        ax.legend(loc="upper left", fontsize=8)
        path = Path(out)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path
