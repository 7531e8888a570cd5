"""Obstacle surfaces, the quadrotor's drawn attitude, colours and the markdown converter."""

from __future__ import annotations

import numpy as np
import pytest

from uavnav.maps import GridMap
from uavnav.records.flight_file import FlightRecord
from uavnav.report.animation import GRAVITY, frame_arms, thrust_axes
from uavnav.report.learner_views import policy_cells
from uavnav.report.markdown import to_html
from uavnav.report.style import EXTRA_COLORS, PALETTE, learner_color, learner_order
from uavnav.report.voxels import exposed_faces, footprint_height, quad_mesh, unit_faces


def _grid(cells, shape=(3, 3, 3), cell_size=1.0) -> GridMap:
    occ = np.zeros(shape, dtype=bool)
    for c in cells:
        occ[c] = True
    return GridMap(occ, start=(0, 0, 0), goal=(2, 2, 2), cell_size=cell_size)


def test_exposed_faces_of_one_and_two_cubes():
    one = exposed_faces(_grid([(1, 1, 1)], cell_size=2.0))
    assert one.shape == (6, 4, 3)
    assert one.min() == 2.0 and one.max() == 4.0  # cube [2, 4]³ in metres
    assert exposed_faces(_grid([(1, 1, 1), (1, 1, 2)])).shape == (10, 4, 3)  # shared face hidden
    vertices, triangles = quad_mesh(unit_faces(_grid([(1, 1, 1)]).occupancy)[0])
    assert vertices.shape == (8, 3) and triangles.shape == (12, 3)


def test_footprint_height_is_the_top_of_the_highest_obstacle():
    h = footprint_height(_grid([(0, 1, 0), (1, 1, 1), (1, 1, 0)], cell_size=0.5))
    assert h[0, 1] == 0.5 and h[1, 1] == 1.0 and h[2, 2] == 0.0


def _flight(t, pos) -> FlightRecord:
    return FlightRecord(
        label="test",
        seed=0,
        grid_path=pos,
        waypoints_cells=pos,
        planned_length_cells=0.0,
        rmse_m=0.0,
        t=t,
        reference=pos,
        flown=pos,
    )


def test_thrust_axis_follows_acceleration_plus_gravity():
    t = np.linspace(0, 1, 51)
    hover = _flight(t, np.zeros((51, 3)))
    assert thrust_axes(hover) == pytest.approx(np.tile([0, 0, 1.0], (51, 1)))
    # x = ½ g t² : acceleration g along x → thrust axis (1, 0, 1)/√2 (interior samples)
    pos = np.stack([0.5 * GRAVITY * t**2, 0 * t, 0 * t], axis=1)
    axes = thrust_axes(_flight(t, pos))[2:-2]
    assert axes == pytest.approx(np.tile([2**-0.5, 0, 2**-0.5], (47, 1)), abs=1e-9)


def test_frame_arms_are_perpendicular_to_thrust_and_of_arm_length():
    b3 = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
    pts = frame_arms(np.zeros(3), b3, 0.5)
    for a, b in ((pts[0], pts[1]), (pts[2], pts[3])):
        assert np.linalg.norm(a - b) == pytest.approx(1.0)
        assert np.dot(a - b, b3) == pytest.approx(0.0, abs=1e-12)
    assert np.dot(pts[0] - pts[1], pts[2] - pts[3]) == pytest.approx(0.0, abs=1e-12)


def test_policy_cells_keep_cells_near_the_path_on_big_maps():
    actions = np.zeros((20, 20, 5), dtype=int)
    path = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    assert len(policy_cells(actions, path, 10_000)) == 2000
    near = policy_cells(actions, path, 100)
    assert len(near) <= 100
    assert np.abs(near[:, None, :] - path[None]).max(axis=2).min(axis=1).max() <= 1


def test_colours_are_fixed_for_known_learners_and_stable_for_others():
    assert learner_color("proposed") == "#d62728" == PALETTE["proposed"]
    # CRC32("my-variant") = 0x95cf856c, and 0x95cf856c mod 8 = 4; "zeta": 0x1a3c7b13 mod 8 = 3
    assert learner_color("my-variant") == EXTRA_COLORS[4] == "#637939"
    assert learner_color("zeta") == EXTRA_COLORS[3] == "#393b79"


@pytest.mark.slow
def test_a_new_learners_colour_is_the_same_in_another_process():
    """Python's hash() is salted per process; the colour must not be."""
    import os
    import subprocess
    import sys

    code = "from uavnav.report.style import learner_color; print(learner_color('my-variant'))"
    for salt in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": salt}
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        assert out.stdout.strip() == "#637939", out.stderr
    assert learner_order({"zeta", "proposed", "dqn", "alpha"}) == [
        "dqn",
        "proposed",
        "alpha",
        "zeta",
    ]


def test_markdown_tables_headings_images_and_escaping():
    html = to_html(
        "# Title\n\ntext with <b> and **bold** and *a claim*\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        "![fig](figures/x.png)\n\n- one\n- [two](viewer.html)\n\n```yaml\nk: <v>\n```\n",
        title="r & d",
    )
    flat = "".join(line.strip() for line in html.splitlines())  # tags, not line breaks
    assert flat.startswith("<!DOCTYPE html>") and "<title>r &amp; d</title>" in flat
    assert "<h1>Title</h1>" in flat
    assert "text with &lt;b&gt; and <strong>bold</strong> and <em>a claim</em>" in flat
    assert (
        "<thead><tr><th>a</th><th>b</th></tr></thead><tbody><tr><td>1</td><td>2</td></tr>" in flat
    )
    assert '<img src="figures/x.png" alt="fig" />' in flat
    assert '<ul><li>one</li><li><a href="viewer.html">two</a></li></ul>' in flat
    assert '<pre><code class="language-yaml">k: &lt;v&gt;</code></pre>' in flat
    assert "<b>" not in html  # raw HTML in the text is escaped


def test_flight_table_marks_flights_closer_than_the_clearance():
    from uavnav.records.summary_file import FlightSafety
    from uavnav.report.report import flight_table

    def entry(seed, closest, below, collision=False):
        return FlightSafety(
            seed=seed,
            rmse_m=0.0123,
            max_error_m=0.0456,
            min_clearance_m=closest,
            clearance_m=0.2,
            below_clearance=below,
            collision=collision,
        )

    flights = {
        "dqn": (entry(0, 0.31, False), entry(1, 0.15, True)),
        "proposed": (entry(2, 0.0, True, collision=True),),
    }
    lines = flight_table(flights)
    assert lines[2] == "| dqn | 0 | 0.310 | 12.30 | 45.60 | yes |"
    assert lines[3] == "| dqn | 1 | 0.150 | 12.30 | 45.60 | **below clearance** (0.2 m) |"
    assert lines[4].endswith("| **COLLISION** |")
    assert lines[-1] == "2 flight(s) marked."
    assert flight_table({"dqn": ()}) == ["No learner's greedy path was flown."]
