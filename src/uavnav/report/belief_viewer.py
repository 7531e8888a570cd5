"""The belief viewer: an episode on a map never seen, played step by step beside the true map.

One self-contained HTML file (plotly inlined, as :mod:`uavnav.report.viewer`), one 3D scene an
episode, each with a slider and a play button over its steps (plotly frames): the TRUE map's
obstacles (faint, within a face budget), the cells believed occupied and believed free at that
step (unknown cells are the ones not drawn), the path so far and the drone's cell. A reader
sees what the drone knew when it turned.

Step 0 is the belief after the first scan; step ``t`` the belief after move ``t``, with the
drone at ``path[t]`` (:mod:`uavnav.mdp.belief_growth`). Everything is drawn in half-cell
units, integers of one or two bytes (cell ``i``'s centre at ``2i + 1``, its edges at ``2i`` and
``2i + 2``; the axes are labelled in metres), so a believed cell, a marker at its centre, costs
about 4 bytes of the file in every frame that shows it. A file holds at most
:data:`BELIEF_POINTS` of them over all its frames; past that, free cells are drawn only where
they border unknown or occupied ones (the frontier and the walls' faces), then frames are
thinned to every k-th step (the last one kept); each scene's title says what was left out.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from scipy import ndimage

from uavnav.io import write_text
from uavnav.maps import GridMap
from uavnav.mdp.belief import BeliefConfig
from uavnav.mdp.belief_growth import FREE, OCCUPIED, BeliefGrowth, belief_file, read_belief
from uavnav.records.navigate_file import NavigateEpisode, NavigateFile
from uavnav.report.level_of_detail import obstacle_surface
from uavnav.report.run_data import RunData
from uavnav.report.style import GOAL_COLOR, OBSTACLE_COLOR
from uavnav.report.voxels import quad_mesh

#: Believed cells one file draws at most, over every frame of every scene (~4 bytes each).
BELIEF_POINTS = 2_000_000
#: Faces of the true map's obstacles a scene draws at most (it is drawn once, not per frame).
TRUE_MAP_FACES = 20_000
#: Scenes one file holds at most (a browser gives each a WebGL context, and has few).
MAX_SCENES = 12

OCCUPIED_COLOR = "#c0392b"
FREE_COLOR = "#2e86c1"
PATH_COLOR = "#111111"
DRONE_COLOR = "#ff8c00"

#: Trace order in a scene: the four that the frames redraw come last.
ANIMATED = ("believed occupied", "believed free", "path so far", "drone")


@dataclass(frozen=True)
class PlayedEpisode:
    """One episode as the viewer plays it."""

    label: str
    """What the scene is called (the navigator and seed)."""
    path: np.ndarray
    """int (steps + 1, 3): the TRUE cells, the start first."""
    outcome: str
    """``navigate.json``'s outcome (goal, obstacle, timeout, stuck)."""
    growth: BeliefGrowth | None
    """The belief's changes; None when they were not recorded."""
    final: np.ndarray | None = None
    """int8 (R·C·A,): the final belief's states, drawn alone when ``growth`` is None."""

    @property
    def steps(self) -> int:
        return len(self.path) - 1


@dataclass(frozen=True)
class Detail:
    """What a scene draws of the belief."""

    shell: bool = False
    """Free cells only where they border an unknown or occupied cell."""
    stride: int = 1
    """A frame every ``stride`` steps (and the last step)."""

    def note(self) -> str:
        parts = ["unknown cells are not drawn"]
        if self.shell:
            parts.append("free cells drawn only next to unknown or occupied ones")
        if self.stride > 1:
            parts.append(f"a frame every {self.stride} steps")
        return "; ".join(parts)


def _shell(free: np.ndarray) -> np.ndarray:
    """bool like ``free`` (3D): free cells with a face neighbour that is not free (off the grid
    does not count): what an erosion by the 6-neighbourhood removes."""
    structure = ndimage.generate_binary_structure(3, 1)
    return free & ~ndimage.binary_erosion(free, structure, border_value=1)


def _drawn(states: np.ndarray, shape: tuple[int, int, int], shell: bool) -> tuple[np.ndarray, ...]:
    """Flat indices of the believed-occupied and the drawn believed-free cells."""
    free = states == FREE
    if shell:
        free = _shell(free.reshape(shape)).reshape(-1)
    return np.flatnonzero(states == OCCUPIED), np.flatnonzero(free)


def frame_steps(episode: PlayedEpisode, stride: int) -> list[int]:
    """The steps a scene has frames for: every ``stride``-th, and the last."""
    if episode.growth is None:
        return [episode.steps]
    return sorted(set(range(0, episode.steps + 1, stride)) | {episode.steps})


def _states(episode: PlayedEpisode, n_cells: int, steps: list[int]):
    """(step, states) for each step of ``steps`` (ascending)."""
    if episode.growth is None:
        final = episode.final if episode.final is not None else np.zeros(n_cells, np.int8)
        yield steps[-1], final
        return
    wanted = set(steps)
    for t, states in enumerate(episode.growth.replay(n_cells)):
        if t in wanted:
            yield t, states
        if t >= steps[-1]:
            return
    for t in sorted(s for s in wanted if s > episode.growth.last_step):
        yield t, states  # steps after the record's last (a stuck episode) show its last belief


def _counts(episode: PlayedEpisode, grid: GridMap, shell: bool) -> dict[int, int]:
    """Believed cells drawn at each step of the episode."""
    steps = frame_steps(episode, 1)
    out = {}
    for t, states in _states(episode, grid.n_cells, steps):
        occ, free = _drawn(states, grid.shape, shell)
        out[t] = len(occ) + len(free)
    return out


def choose_detail(grid: GridMap, episodes: list[PlayedEpisode], budget: int) -> Detail:
    """The most detail whose believed cells, over every frame of every scene, fit ``budget``:
    every cell at every step; else free cells only at the belief's surfaces; else also fewer
    frames (the smallest stride that fits)."""
    for shell in (False, True):
        counts = [_counts(e, grid, shell) for e in episodes]
        if sum(sum(c.values()) for c in counts) <= budget:
            return Detail(shell=shell)
    longest = max(e.steps for e in episodes)
    for stride in range(2, longest + 2):
        total = sum(
            sum(c[t] for t in frame_steps(e, stride)) for e, c in zip(episodes, counts, strict=True)
        )
        if total <= budget:
            break
    return Detail(shell=True, stride=stride)


def _nice_step(span: float) -> float:
    """A round tick spacing (1, 2 or 5 × 10ⁿ) giving about five ticks over ``span``."""
    raw = span / 5
    power = 10 ** np.floor(np.log10(raw))
    return float(power * min((m for m in (1, 2, 5, 10) if m * power >= raw), default=10))


def _axis(title: str, origin: float, size: float, n: int) -> dict:
    """A scene axis in half-cell units (:func:`_units`), ticked in metres."""
    step = _nice_step(n * size)
    metres = np.arange(np.ceil(origin / step) * step, origin + n * size + 1e-9, step)
    return dict(
        title=title,
        range=[0, 2 * n],
        autorange=False,
        tickvals=(2 * (metres - origin) / size).tolist(),
        ticktext=[f"{m:g}" for m in metres],
    )


def _units(halves: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """Half-cell coordinates as the smallest unsigned integers that hold the grid's."""
    dtype = np.uint8 if 2 * max(shape) <= 255 else np.uint16
    return np.asarray(halves).astype(dtype)


def typed_array(values: np.ndarray) -> dict[str, str] | list:
    """plotly.js's typed-array spec of an integer array (base64 of its bytes): what plotly
    writes for numpy arrays of traces it validates, without the validation (seconds for the
    frames of a long episode)."""
    values = np.ascontiguousarray(values)
    if values.size == 0:
        return []
    code = {"uint8": "u1", "uint16": "u2", "uint32": "u4"}[str(values.dtype)]
    return {"dtype": code, "bdata": base64.b64encode(values.tobytes()).decode("ascii")}


def _cells(flat: np.ndarray, shape: tuple[int, int, int]) -> dict[str, Any]:
    """x, y, z of the centres of cells (flat indices or (n, 3) cells), in half-cell units."""
    cells = np.stack(np.unravel_index(flat, shape), axis=1) if flat.ndim == 1 else flat
    centres = _units(2 * np.asarray(cells).reshape(-1, 3) + 1, shape)
    return {axis: typed_array(centres[:, i]) for i, axis in enumerate("xyz")}


def _static_traces(grid: GridMap) -> list[go.BaseTraceType]:
    """The true map's obstacles (faint), the start and the goal."""
    surface = obstacle_surface(grid, TRUE_MAP_FACES)
    corners, triangles = quad_mesh(surface.corners)
    traces: list[go.BaseTraceType] = []
    if len(corners):
        vertices = _units(2 * corners, grid.shape)  # cell edges, in half-cell units
        index = np.uint16 if len(vertices) <= 65535 else np.uint32
        name = "true map's obstacles (never read by the navigator)"
        traces.append(
            go.Mesh3d(
                x=vertices[:, 0],
                y=vertices[:, 1],
                z=vertices[:, 2],
                i=triangles[:, 0].astype(index),
                j=triangles[:, 1].astype(index),
                k=triangles[:, 2].astype(index),
                color=OBSTACLE_COLOR,
                opacity=0.12,
                flatshading=True,
                name=f"{name}, {surface.note()}" if surface.note() else name,
                showlegend=True,
                hoverinfo="skip",
            )
        )
    for label, cell, color, symbol in (
        ("start", grid.start, "white", "circle"),
        ("goal", grid.goal, GOAL_COLOR, "diamond"),
    ):
        traces.append(
            go.Scatter3d(
                x=[2 * cell[0] + 1],
                y=[2 * cell[1] + 1],
                z=[2 * cell[2] + 1],
                mode="markers",
                name=label,
                marker=dict(size=8, color=color, symbol=symbol, line=dict(color="black", width=2)),
            )
        )
    return traces


def _step_traces(
    grid: GridMap, episode: PlayedEpisode, t: int, states: np.ndarray, detail: Detail
) -> list[dict[str, Any]]:
    """The four traces a frame redraws (:data:`ANIMATED`), as plotly dicts: the belief at step
    ``t``, the path up to it and the drone's cell."""
    occ, free = _drawn(states, grid.shape, detail.shell)
    size = float(np.clip(120 / max(grid.shape), 2, 6))
    path = episode.path[: t + 1]
    free_name = "believed free" + (" (its surface)" if detail.shell else "")
    points = {"type": "scatter3d", "mode": "markers", "hoverinfo": "skip"}
    return [
        points
        | _cells(occ, grid.shape)
        | {
            "name": f"believed occupied ({len(occ)} cells)",
            "marker": {"size": size, "color": OCCUPIED_COLOR, "symbol": "square", "opacity": 0.85},
        },
        points
        | _cells(free, grid.shape)
        | {
            "name": f"{free_name} ({len(free)} cells)",
            "marker": {"size": max(1.5, size / 2), "color": FREE_COLOR, "opacity": 0.25},
        },
        {"type": "scatter3d", "mode": "lines"}
        | _cells(path, grid.shape)
        | {"name": f"path so far ({t} moves)", "line": {"color": PATH_COLOR, "width": 5}},
        {"type": "scatter3d", "mode": "markers"}
        | _cells(path[-1:], grid.shape)
        | {
            "name": "drone (its true cell)",
            "marker": {"size": 7, "color": DRONE_COLOR, "symbol": "diamond", "line": {"width": 1}},
        },
    ]


def _controls(steps: list[int]) -> dict:
    """The play / pause buttons and the step slider of a scene."""
    still = {"frame": {"duration": 0, "redraw": True}, "mode": "immediate"}
    play = {"frame": {"duration": 250, "redraw": True}, "fromcurrent": True}
    return dict(
        updatemenus=[
            dict(
                type="buttons",
                direction="left",
                x=0.0,
                y=0.0,
                xanchor="left",
                yanchor="top",
                pad=dict(t=40, r=10),
                buttons=[
                    dict(label="play", method="animate", args=[None, play]),
                    dict(label="pause", method="animate", args=[[None], still]),
                ],
            )
        ],
        sliders=[
            dict(
                active=0,
                x=0.12,
                len=0.88,
                y=0.0,
                yanchor="top",
                currentvalue=dict(prefix="step "),
                steps=[dict(label=str(t), method="animate", args=[[str(t)], still]) for t in steps],
            )
        ],
    )


def episode_note(episode: PlayedEpisode, detail: Detail) -> str:
    """What the scene's title says about what it draws."""
    if episode.growth is None:
        what = "a final belief" if episode.final is not None else "no belief"
        return f"the belief's growth was not recorded: {what} only; unknown cells are not drawn"
    return detail.note()


def build_scene(grid: GridMap, episode: PlayedEpisode, detail: Detail) -> dict[str, Any]:
    """One episode's scene as a plotly figure dict: the true map, then a frame per step of
    :func:`frame_steps` (plain dicts, see :func:`typed_array`), step 0 shown first."""
    steps = frame_steps(episode, detail.stride)
    fixed = _static_traces(grid)
    animated = list(range(len(fixed), len(fixed) + len(ANIMATED)))
    frames = [
        {"name": str(t), "traces": animated, "data": _step_traces(grid, episode, t, s, detail)}
        for t, s in _states(episode, grid.n_cells, steps)
    ]
    fig = go.Figure(data=fixed)
    span = np.asarray(grid.shape) * np.asarray(grid.cell_size)
    fig.update_layout(
        title=dict(
            text=f"{html.escape(episode.label)}: {episode.outcome} after {episode.steps} moves"
            f"<br><sub>{episode_note(episode, detail)}</sub>",
            x=0.01,
        ),
        scene=dict(
            xaxis=_axis("x (m)", grid.origin[0], grid.cell_size[0], grid.shape[0]),
            yaxis=_axis("y (m)", grid.origin[1], grid.cell_size[1], grid.shape[1]),
            zaxis=_axis("z (m)", grid.origin[2], grid.cell_size[2], grid.shape[2]),
            aspectmode="manual",
            aspectratio=dict(x=1.0, y=span[1] / span[0], z=span[2] / span[0]),
        ),
        legend=dict(itemsizing="constant"),
        margin=dict(l=0, r=0, t=60, b=90),
        height=680,
        **(_controls(steps) if len(frames) > 1 else {}),
    )
    scene = fig.to_dict()
    scene["data"] += frames[0]["data"]
    if len(frames) > 1:
        scene["frames"] = frames
    return scene


def write_belief_viewer(
    grid: GridMap,
    episodes: list[PlayedEpisode],
    path: Path,
    title: str,
    budget: int = BELIEF_POINTS,
) -> Path:
    """Write one HTML page of a scene per episode (the first :data:`MAX_SCENES`), plotly.js
    inlined once, the belief's cells within ``budget`` over the whole file."""
    shown = episodes[:MAX_SCENES]
    detail = choose_detail(grid, shown, budget) if shown else Detail()
    parts = [
        f"<h1>{html.escape(title)}</h1>",
        "<p>Each scene plays an episode on a map the drone had never seen: at each step "
        f"(slider, or play) the cells it believed <b style='color:{OCCUPIED_COLOR}'>occupied"
        f"</b> and <b style='color:{FREE_COLOR}'>free</b> after that step's scan; cells it had "
        "never seen (unknown) are not drawn. The true map's obstacles are drawn faint; the path "
        "and the drone are its true cells. Step 0 is the first scan, before any move.</p>",
    ]
    if len(episodes) > len(shown):
        left = ", ".join(html.escape(e.label) for e in episodes[len(shown) :])
        parts.append(f"<p>Not played (at most {MAX_SCENES} scenes a file): {left}.</p>")
    for i, episode in enumerate(shown):
        scene = build_scene(grid, episode, detail)
        parts.append(
            pio.to_html(
                scene,
                validate=False,
                full_html=False,
                include_plotlyjs=i == 0,
                auto_play=False,
                div_id=f"belief-{i}",
            )
        )
    page = (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title></head>\n<body style='font-family:sans-serif'>\n"
        + "\n".join(parts)
        + "\n</body></html>\n"
    )
    return write_text(path, page)


def played_episode(
    label: str,
    record: NavigateEpisode,
    growth: BeliefGrowth | None,
    final: np.ndarray | None = None,
) -> PlayedEpisode:
    """An episode of ``navigate.json`` (its ``path`` and ``outcome``) with its belief's growth."""
    return PlayedEpisode(label, np.asarray(record.path), record.outcome, growth, final)


#: The references a compare run's viewer plays after its learners, in this order.
PLAY_ORDER = ("dstar-lite", "oracle", "replan-astar", "mdp-planning", "rule")


def row_episodes(folder: Path, rows: dict[str, NavigateFile]) -> list[PlayedEpisode]:
    """The first seed's episode of each row of a compare run's ``navigate/`` (the learners,
    then :data:`PLAY_ORDER`), with its belief's growth where the file holds it."""
    rank = {name: i for i, name in enumerate(PLAY_ORDER)}
    order = sorted(rows, key=lambda n: (not rows[n].learned, rank.get(n, len(rank)), n))
    played = []
    for name in order:
        data = rows[name]
        first = data.episodes[0] if data.episodes else None
        if first is None or first.path is None:
            continue
        file = belief_file(folder, first.seed, name)
        growth = final = None
        if file.is_file():
            record = read_belief(file)
            growth = record.growth
            if growth is None:
                final = record.final_states(BeliefConfig(**(data.belief or {})))
        label = f"{name}, seed {first.seed}" + (" (learned)" if data.learned else "")
        played.append(played_episode(label, first, growth, final))
    return played


def write_unknown_viewer(run: RunData, path: Path) -> Path | None:
    """A compare run's belief viewer (``viewer_unknown.html``): every row of ``navigate/``
    played; None, nothing written, for a run without a sensor."""
    if not run.unknown_map:
        return None
    episodes = row_episodes(run.root / "navigate", run.unknown_map)
    title = f"uavnav compare: on the map '{run.grid.name}' never seen, the belief step by step"
    return write_belief_viewer(run.grid, episodes, path, title)
