"""The belief viewer: a frame a step within a budget, episodes without a recorded growth, and a
compare run's rows (the first seed's episode of each navigator)."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uavnav.maps.grid import GridMap
from uavnav.mdp.belief_growth import FREE, OCCUPIED, GrowthRecorder, belief_file, read_belief
from uavnav.records.navigate_file import read_navigate, write_navigate
from uavnav.report import belief_viewer as bv

_ITEM = {"u1": 1, "u2": 2, "u4": 4}


def page_frames(page: str) -> list[list[dict[str, Any]]]:
    """Each scene's frames, read back from the page's ``Plotly.addFrames`` calls."""
    scenes, decoder, at = [], json.JSONDecoder(), 0
    while (at := page.find("Plotly.addFrames(", at)) >= 0:
        at = page.index(", ", at) + 2
        frames, at = decoder.raw_decode(page, at)
        scenes.append(frames)
    return scenes


def point_count(trace: dict[str, Any]) -> int:
    """Points of a trace whose x is a typed array (or a plain list)."""
    x = trace["x"]
    if isinstance(x, list):
        return len(x)
    return len(base64.b64decode(x["bdata"])) // _ITEM[x["dtype"]]


def _corridor() -> GridMap:
    occ = np.zeros((8, 3, 2), bool)
    occ[:, 0, :] = occ[:, 2, :] = True
    return GridMap(occ, start=(0, 1, 0), goal=(7, 1, 0), name="corridor")


def _walked(grid: GridMap) -> bv.PlayedEpisode:
    """A drone walking the corridor and seeing two cells ahead: what it saw, step by step."""
    recorder = GrowthRecorder(grid.n_cells)
    known = np.zeros(grid.shape, bool)
    path = [grid.start]
    for t in range(8):
        known[: min(t + 3, 8)] = True
        recorder.see(t, known, known & grid.occupancy)
        if t < 7:
            path.append((t + 1, 1, 0))
    return bv.PlayedEpisode("walker", np.array(path), "goal", recorder.growth())


def test_typed_arrays_hold_their_values() -> None:
    values = np.array([0, 7, 255], np.uint8)
    spec = bv.typed_array(values)
    assert spec["dtype"] == "u1"
    assert np.frombuffer(base64.b64decode(spec["bdata"]), np.uint8).tolist() == [0, 7, 255]
    assert bv.typed_array(np.zeros(0, np.uint8)) == []


def test_a_scene_has_a_frame_a_step_and_the_belief_of_each() -> None:
    grid = _corridor()
    episode = _walked(grid)
    scene = bv.build_scene(grid, episode, bv.Detail())
    frames = scene["frames"]
    assert [f["name"] for f in frames] == [str(t) for t in range(8)]
    for t, frame in enumerate(frames):
        occupied, free, path, drone = frame["data"]
        rows = min(t + 3, 8)
        assert point_count(occupied) == 2 * 2 * rows and point_count(free) == 2 * rows
        assert point_count(path) == t + 1 and point_count(drone) == 1
        assert frame["traces"] == list(range(len(scene["data"]) - 4, len(scene["data"])))
    assert len(scene["layout"]["sliders"][0]["steps"]) == 8
    assert "unknown cells are not drawn" in scene["layout"]["title"]["text"]


def test_the_budget_draws_surfaces_then_fewer_frames() -> None:
    grid = _corridor()
    episode = _walked(grid)
    full = sum(2 * 2 * min(t + 3, 8) + 2 * min(t + 3, 8) for t in range(8))
    assert bv.choose_detail(grid, [episode], full) == bv.Detail()
    shell = bv.choose_detail(grid, [episode], full - 1)
    # a free cell in the corridor's middle has free cells ahead and behind, walls beside: all
    # border an occupied cell, so the surface is all of them and the frames must thin
    assert shell.shell and shell.stride > 1
    steps = bv.frame_steps(episode, shell.stride)
    assert steps[0] == 0 and steps[-1] == 7 and len(steps) < 8
    frames = bv.build_scene(grid, episode, shell)["frames"]
    assert sum(point_count(f["data"][0]) + point_count(f["data"][1]) for f in frames) < full
    assert "a frame every 3 steps" in bv.Detail(shell=True, stride=3).note()


def test_free_cells_inside_free_space_are_left_out_by_the_shell() -> None:
    free = np.ones((3, 3, 3), bool)
    free[0, 0, 0] = False
    shell = bv._shell(free)
    assert not shell[0, 0, 0] and shell[1, 0, 0] and shell[0, 1, 0]
    assert not shell[2, 2, 2]  # off the grid does not count as not free


def test_an_episode_without_growth_shows_its_final_belief_or_says_none() -> None:
    grid = _corridor()
    walked = _walked(grid)
    final = walked.growth.states_at(7, grid.n_cells)
    old = bv.PlayedEpisode("old", walked.path, "goal", None, final)
    scene = bv.build_scene(grid, old, bv.Detail())
    assert "frames" not in scene and "sliders" not in scene["layout"]
    assert "growth was not recorded: a final belief only" in scene["layout"]["title"]["text"]
    occupied, free, path, _ = scene["data"][-4:]
    assert point_count(occupied) == int((final == OCCUPIED).sum())
    assert point_count(free) == int((final == FREE).sum())
    assert point_count(path) == 8  # the whole path
    none = bv.build_scene(grid, bv.PlayedEpisode("none", walked.path, "goal", None), bv.Detail())
    assert "no belief only" in none["layout"]["title"]["text"]


@pytest.fixture(scope="module")
def compare_rows(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """navigate/ of a compare run with a sensor: two references flown as compare flies them,
    and a row written before the belief files were."""
    from uavnav.jobs.compare_unknown import row
    from uavnav.jobs.navigate import NavigateConfig, World
    from uavnav.plan.navigators import reference_navigator

    grid = _corridor()
    folder = tmp_path_factory.mktemp("compare") / "navigate"
    world = World(grid, NavigateConfig(seeds=(3, 4)))
    for name in ("oracle", "dstar-lite", "rule"):
        nav = reference_navigator(name, grid)
        write_navigate(
            folder / f"{name}.json", row(world, name, [(3, nav), (4, nav)], False, 7, folder)
        )
    belief_file(folder, 3, "rule").unlink()  # as a run from before
    return folder


def test_a_compare_run_plays_each_rows_first_seed(compare_rows: Path, tmp_path: Path) -> None:
    rows = {p.stem: read_navigate(p) for p in sorted(compare_rows.glob("*.json"))}
    assert sorted(p.name for p in compare_rows.glob("*.npz")) == [
        "dstar-lite_belief_seed3.npz",
        "oracle_belief_seed3.npz",
    ]
    played = bv.row_episodes(compare_rows, rows)
    assert [p.label for p in played] == ["dstar-lite, seed 3", "oracle, seed 3", "rule, seed 3"]
    page_path = bv.write_belief_viewer(_corridor(), played, tmp_path / "v.html", "t")
    scenes = page_frames(page_path.read_text())
    assert len(scenes) == 2  # the rule's row has no belief file: one still scene
    for episode, frames in zip(played, scenes, strict=False):
        assert len(frames) == episode.steps + 1
        record = read_belief(belief_file(compare_rows, 3, episode.label.split(",")[0]))
        *_, last = record.growth.replay(record.known.size)
        assert point_count(frames[-1]["data"][0]) == int((last == OCCUPIED).sum())
    assert "no belief only" in page_path.read_text()


def test_a_report_without_a_sensor_has_no_belief_viewer(reported_run: Path) -> None:
    assert not (reported_run / "viewer_unknown.html").exists()
    assert "viewer_unknown" not in (reported_run / "report.md").read_text()


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


# ~10 s: starts a browser; .ci/run installs Chromium so CI runs it
@pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium/chromium-browser on PATH (apt-get install -y chromium) to play the viewer",
)
@pytest.mark.slow
def test_the_viewer_plays_in_headless_chromium(tmp_path: Path) -> None:
    """plotly.js draws the scene from the typed arrays and moves to the last step's frame (its
    legend then counts the final belief's occupied cells)."""
    grid = _corridor()
    page = bv.write_belief_viewer(grid, [_walked(grid)], tmp_path / "v.html", "t").read_text()
    go_last = (
        "<script>window.addEventListener('load', function () { setTimeout(function () {"
        "Plotly.animate('belief-0', ['7'], {frame: {duration: 0, redraw: true}, "
        "mode: 'immediate'}); }, 500); });</script></body>"
    )
    played = tmp_path / "played.html"
    played.write_text(page.replace("</body>", go_last))
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--virtual-time-budget=15000",
        "--dump-dom",
        played.resolve().as_uri(),
    ]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout
    assert '<div class="gl-container"' in dom
    legend = set(re.findall(r'class="legendtext"[^>]*data-unformatted="([^"]*)"', dom))
    assert "believed occupied (32 cells)" in legend, legend  # 8 rows × 2 walls × 2 levels
    assert "path so far (7 moves)" in legend
