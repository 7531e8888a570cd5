"""The 3D scene of a map that the learner views and the flight animation draw on.

Obstacles, start and goal and the axes look the same in every 3D picture of the report: metric
positions (metres, from :meth:`GridMap.to_metric`), the grid's true proportions and one view
angle, so views of different learners and the animation can be compared at a glance.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from uavnav.maps import GridMap
from uavnav.report.level_of_detail import ObstacleSurface, obstacle_surface
from uavnav.report.style import GOAL_COLOR, OBSTACLE_COLOR, START_COLOR

#: Faces one 3D panel draws at most (the learner views draw three panels, ~3 s at most).
PANEL_FACES = 120_000


def draw_obstacles_3d(
    ax: Any, grid: GridMap, alpha: float = 0.18, max_faces: int = PANEL_FACES
) -> ObstacleSurface:
    """Obstacles as one semi-transparent collection of their exposed faces, within
    ``max_faces`` (its :meth:`~ObstacleSurface.note` says when coarser cells were drawn)."""
    surface = obstacle_surface(grid, max_faces)
    draw_surface_3d(ax, grid, surface, alpha)
    return surface


def draw_surface_3d(ax: Any, grid: GridMap, surface: ObstacleSurface, alpha: float = 0.18) -> None:
    """An obstacle surface already built (one for several panels of a figure), in metres."""
    if len(surface.corners):
        ax.add_collection3d(
            Poly3DCollection(
                surface.metric(grid),
                facecolor=OBSTACLE_COLOR,
                edgecolor="#5a5a5a",
                linewidth=0.05 if surface.merged else 0.2,  # many outlines would grey it all
                alpha=alpha,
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
    """Start (a white dot) and goal (a gold star), drawn above every path."""
    for cell, size, color, marker, label in (
        (grid.start, 90, START_COLOR, "o", "start"),
        (grid.goal, 220, GOAL_COLOR, "*", "goal"),
    ):
        ax.scatter(
            *grid.to_metric(np.array(cell)),
            s=size,
            c=color,
            edgecolors="black",
            marker=marker,
            depthshade=False,
            label=label,
            zorder=10,
        )
