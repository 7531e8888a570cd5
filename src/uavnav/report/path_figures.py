"""The figures that set every learner's paths side by side, with the planner references.

The top view draws each learner's flown x–y track over the obstacle footprint (metres); the
length chart compares waypoint and flown path lengths per learner (grid units, as in the paper)
with A*, any-angle and the paper's 10.72.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.patches import Patch

from uavnav.records.summary_file import Estimate, Summary
from uavnav.report.paper_claims import PAPER_LENGTH_CELLS
from uavnav.report.png_figure import new_figure, save_figure
from uavnav.report.run_data import RunData
from uavnav.report.style import GOAL_COLOR, REFERENCES, START_COLOR, learner_color
from uavnav.report.voxels import footprint_height

#: Colour of the paper's 10.72 line (distinct from every learner's).
PAPER_COLOR = "#b8860b"


def plot_top_view(run: RunData, path: Path) -> Path:
    """Every learner's flown x–y track over the obstacle footprint, with the references."""
    grid = run.grid
    fig = new_figure("top_view")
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


#: The two bars of a learner in the length chart: summary key, legend label, hatch.
_LENGTH_BARS = (
    ("planned_length_cells", "waypoint path", None),
    ("flown_length_cells", "flown trajectory", "//"),
)
#: Width of one bar (a learner's pair of bars spans twice this).
_BAR_WIDTH = 0.38


def plot_lengths(run: RunData, summary: Summary, path: Path) -> Path:
    """Waypoint and flown path lengths per learner (mean over seeds, CI bars, seeds as dots)."""
    fig = new_figure("lengths")
    ax = fig.add_subplot(1, 1, 1)
    names = list(run.learners)
    rng = np.random.default_rng(0)  # horizontal jitter of the seed dots only
    for k, (key, _, hatch) in enumerate(_LENGTH_BARS):
        for i, name in enumerate(names):
            x = i + (k - 0.5) * _BAR_WIDTH
            entry = getattr(summary.learners[name], key)
            _length_bar(ax, x, entry, learner_color(name), hatch, rng, i == 0 and k == 0)
    _length_references(ax, run)
    ax.set_xticks(range(len(names)), names)
    ax.set_xlabel("learner")
    ax.set_ylabel("path length (grid units)")
    tops = [PAPER_LENGTH_CELLS] + [r.length for r in run.references.values()]
    for name in names:
        for key, _, _ in _LENGTH_BARS:
            high = getattr(summary.learners[name], key).mean.high
            tops.append(high if high is not None else 0.0)
    ax.set_ylim(0, 1.18 * max(tops))
    ax.grid(axis="y", alpha=0.3)
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Patch(facecolor="#bbbbbb", edgecolor="black", hatch=h, label=label)
        for _, label, h in _LENGTH_BARS
    ]
    ax.legend(handles=handles, loc="lower right", fontsize=8, framealpha=0.9)
    ax.set_title(
        f"Path length per learner: bar = mean over seeds, whisker = "
        f"{100 * summary.settings.confidence:.0f} % bootstrap CI"
    )
    return save_figure(fig, path)


def _length_bar(
    ax: Any,
    x: float,
    entry: Estimate,
    color: str,
    hatch: str | None,
    rng: np.random.Generator,
    label_seeds: bool,
) -> None:
    """One bar at ``x``: the mean length with its CI, its value and n, and the seeds as dots
    (jittered by ``rng``; ``label_seeds`` gives the dots their legend entry)."""
    est = entry.mean
    if est.value is None or est.low is None or est.high is None:
        ax.text(x, 0, "none\nflown", ha="center", va="bottom", fontsize=8)
        return
    err = [[est.value - est.low], [est.high - est.value]]
    ax.bar(
        x,
        est.value,
        width=_BAR_WIDTH * 0.92,
        color=color,
        alpha=0.55 if hatch else 0.9,
        hatch=hatch,
        edgecolor="black",
        yerr=err,
        capsize=4,
    )
    ax.text(
        x,
        est.high,
        f"{est.value:.2f}\nn={est.n}",
        ha="center",
        va="bottom",
        fontsize=8,
    )
    vals = [v for v in entry.values if v is not None]
    ax.scatter(
        x + rng.uniform(-0.08, 0.08, len(vals)),
        vals,
        s=14,
        color="black",
        zorder=4,
        label="one seed" if label_seeds else None,
    )


def _length_references(ax: Any, run: RunData) -> None:
    """Horizontal lines at the planner references' lengths and at the paper's 10.72."""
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
