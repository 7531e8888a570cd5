"""One self-contained HTML viewer (plotly, the library inlined, so it opens offline).

Obstacles are a single Mesh3d of exposed voxel faces, within a face budget
(:mod:`uavnav.report.level_of_detail`) that keeps a 3.5 M-cell map's file to some tens of MB and
the browser fluid; each learner's grid paths and flown
trajectories share a legend group, so one click on the legend shows or hides that learner.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go

from uavnav.io import atomic_path
from uavnav.maps import GridMap
from uavnav.report.level_of_detail import obstacle_surface
from uavnav.report.run_data import LearnerRun, RunData
from uavnav.report.style import GOAL_COLOR, OBSTACLE_COLOR, REFERENCES, learner_color
from uavnav.report.voxels import quad_mesh

#: Faces the viewer holds at most (~40 bytes each in the file).
VIEWER_FACES = 300_000


def trace_names(run: RunData) -> list[str]:
    """Names of the learner traces the viewer holds (what its legend shows)."""
    names = []
    for name, learner in run.learners.items():
        names += [f"{name} grid path (seed {s})" for s in sorted(learner.evals)]
        names += [
            f"{name} flown (seed {f.seed})" for f in sorted(learner.flights, key=lambda f: f.seed)
        ]
    return names


def _path_trace(points: np.ndarray, **style: Any) -> go.Scatter3d:
    """A path through metric points (n, 3): every reference, grid path and flight is one."""
    return go.Scatter3d(x=points[:, 0], y=points[:, 1], z=points[:, 2], **style)


def build_viewer(run: RunData, max_faces: int = VIEWER_FACES) -> go.Figure:
    """The 3D scene: obstacles, start/goal, references, and every learner's paths and flights."""
    fig = go.Figure()
    _add_obstacles(fig, run.grid, max_faces)
    _add_start_and_goal(fig, run.grid)
    _add_references(fig, run)
    for name, learner in run.learners.items():
        _add_learner(fig, run.grid, name, learner)
    _lay_out(fig, run.grid)
    return fig


def _add_obstacles(fig: go.Figure, grid: GridMap, max_faces: int) -> None:
    """The obstacles' exposed faces as one mesh, within ``max_faces`` (none on an empty map)."""
    surface = obstacle_surface(grid, max_faces)
    cells, triangles = quad_mesh(surface.corners)
    if not len(cells):
        return
    # float32 and int32: half the bytes plotly writes, still sub-micrometre on a 100 m map
    vertices = (np.asarray(grid.origin) + cells * np.asarray(grid.cell_size)).astype(np.float32)
    triangles = triangles.astype(np.int32)
    fig.add_trace(
        go.Mesh3d(
            x=vertices[:, 0],
            y=vertices[:, 1],
            z=vertices[:, 2],
            i=triangles[:, 0],
            j=triangles[:, 1],
            k=triangles[:, 2],
            color=OBSTACLE_COLOR,
            opacity=0.35,
            flatshading=True,
            name=f"obstacles ({surface.note()})" if surface.note() else "obstacles",
            showlegend=True,
            hoverinfo="skip",
        )
    )


def _add_start_and_goal(fig: go.Figure, grid: GridMap) -> None:
    """A marker on the start and one on the goal."""
    for label, cell, color, symbol in (
        ("start", grid.start, "white", "circle"),
        ("goal", grid.goal, GOAL_COLOR, "diamond"),
    ):
        p = grid.to_metric(np.array(cell))
        fig.add_trace(
            go.Scatter3d(
                x=[p[0]],
                y=[p[1]],
                z=[p[2]],
                mode="markers",
                name=label,
                marker=dict(size=8, color=color, symbol=symbol, line=dict(color="black", width=2)),
            )
        )


def _add_references(fig: go.Figure, run: RunData) -> None:
    """Planner references (pruned waypoints) and the learning-free rule's path where it
    arrives."""
    grid = run.grid
    drawn = [
        (name, grid.to_metric(ref.waypoints), f"({ref.length:.2f} cells)", "dash", 4)
        for name, ref in run.references.items()
    ] + [
        (name, grid.to_metric(r.cells), f"no learning ({r.steps} steps)", "dashdot", 3)
        for name, r in run.rule.items()
        if r.success and r.cells is not None
    ]
    for name, p, note, dash, width in drawn:
        style = REFERENCES[name]
        fig.add_trace(
            _path_trace(
                p,
                mode="lines+markers",
                name=f"{style['label']} {note}",
                line=dict(color=style["color"], width=width, dash=dash),
                marker=dict(size=width - 1, color=style["color"]),
            )
        )


def _add_learner(fig: go.Figure, grid: GridMap, name: str, learner: LearnerRun) -> None:
    """A learner's greedy grid paths and flown trajectories, one legend group per learner."""
    color = learner_color(name)
    for seed in sorted(learner.evals):
        ev = learner.evals[seed]
        fig.add_trace(
            _path_trace(
                grid.to_metric(ev.path),
                mode="lines+markers",
                name=f"{name} grid path (seed {seed})",
                legendgroup=name,
                legendgrouptitle_text=name,
                line=dict(color=color, width=3, dash="dot"),
                marker=dict(size=2, color=color),
                hovertext=f"{name} seed {seed}: {ev.outcome}, {ev.steps} steps",
            )
        )
    for f in sorted(learner.flights, key=lambda f: f.seed):
        fig.add_trace(
            _path_trace(
                f.flown,
                mode="lines",
                name=f"{name} flown (seed {f.seed})",
                legendgroup=name,
                legendgrouptitle_text=name,
                line=dict(color=color, width=6),
                hovertext=f"{name} seed {f.seed}: RMSE {100 * f.rmse_m:.1f} cm",
            )
        )


def _lay_out(fig: go.Figure, grid: GridMap) -> None:
    """Axes in metres over the whole map, in its true proportions; the legend toggles groups."""
    lo = np.asarray(grid.origin)
    hi = lo + np.asarray(grid.shape) * np.asarray(grid.cell_size)
    span = hi - lo
    fig.update_layout(
        title=f"uavnav: learners on map '{grid.name}' (click a legend entry to toggle a learner)",
        scene=dict(
            xaxis=dict(title="x (m)", range=[lo[0], hi[0]]),
            yaxis=dict(title="y (m)", range=[lo[1], hi[1]]),
            zaxis=dict(title="z (m)", range=[lo[2], hi[2]]),
            aspectmode="manual",
            aspectratio=dict(x=1.0, y=span[1] / span[0], z=span[2] / span[0]),
        ),
        legend=dict(groupclick="togglegroup", itemsizing="constant"),
        margin=dict(l=0, r=0, t=40, b=0),
    )


def write_viewer(run: RunData, path: Path) -> Path:
    """Write the viewer as one HTML file with plotly.js inlined (works without network)."""
    fig = build_viewer(run)
    with atomic_path(path) as tmp:
        fig.write_html(tmp, include_plotlyjs=True, full_html=True, div_id="uavnav-viewer")
    return Path(path)
