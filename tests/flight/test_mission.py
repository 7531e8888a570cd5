"""The fly pipeline on the paper map, eval.json selection, and a CLI smoke run."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from uavnav.cli import app
from uavnav.config.convert import from_dict
from uavnav.errors import ConfigError, RunFolderError
from uavnav.flight.airframe import OS4
from uavnav.flight.flatness import FlightLimits, feasibility
from uavnav.flight.mission import (
    FlightConfig,
    clear_waypoints,
    fly,
    fly_path,
    monte_carlo,
    safety_numbers,
)
from uavnav.flight.references import Hover
from uavnav.flight.simulate import simulate
from uavnav.jobs.flight_folder import paths_from_eval
from uavnav.maps import load_map
from uavnav.maps.grid import GridMap
from uavnav.plan.anyangle import anyangle
from uavnav.plan.astar import astar
from uavnav.plan.waypoints import path_length, prune_waypoints
from uavnav.trajectory.safety import ClearanceMap, obstacle_distance

KEYS = {
    "label", "seed", "grid_path", "waypoints_cells", "waypoints_m", "planned_length_cells",
    "planned_length_m", "flown_length_m", "duration_s", "rmse_m", "max_error_m", "snap_cost",
    "peak_thrust_n", "peak_tilt_deg", "active_limit", "t", "reference", "flown",
    "min_clearance_m", "clearance_m", "below_clearance", "collision", "disturbance",
}  # fmt: skip


@pytest.fixture(scope="module")
def paper():
    return load_map("paper")


def _segments_clear(grid, cells, clearance):
    field = ClearanceMap(grid, clearance)
    pts = grid.to_metric(np.asarray(cells))
    s = np.linspace(0, 1, 400)[:, None]
    return [bool(field.is_safe(a + s * (b - a)).all()) for a, b in itertools.pairwise(pts)]


def test_clear_waypoints_repairs_segments_that_graze_obstacles(paper):
    cells = anyangle(paper).cells
    assert not all(_segments_clear(paper, prune_waypoints(paper.occupancy, cells), 0.2))
    repaired = clear_waypoints(paper, cells, 0.2)
    assert all(_segments_clear(paper, repaired, 0.2))
    assert tuple(repaired[0]) == paper.start and tuple(repaired[-1]) == paper.goal


@pytest.mark.slow
def test_fly_path_record_follows_the_run_folder_contract(paper):
    plan = astar(paper)
    flight = fly(paper, plan.cells, FlightConfig(), label="astar")
    record = flight.record.to_json()
    assert set(record) >= KEYS
    assert record["grid_path"] == plan.cells.tolist() and record["seed"] is None
    assert record["waypoints_cells"][0] == list(paper.start)
    assert record["waypoints_cells"][-1] == list(paper.goal)
    assert record["planned_length_m"] == pytest.approx(path_length(record["waypoints_m"]), abs=1e-5)
    t = np.asarray(record["t"])
    np.testing.assert_allclose(np.diff(t)[:-1], 0.02, atol=1e-9)
    assert t[-1] == pytest.approx(record["duration_s"])
    assert len(record["reference"]) == len(record["flown"]) == len(t)
    assert record["duration_s"] == pytest.approx(flight.trajectory.duration, abs=0.011)
    assert record["rmse_m"] < 1e-3 and record["max_error_m"] < 2e-3
    assert record["flown_length_m"] >= record["planned_length_m"] * 0.999
    # The reference the quadrotor flew keeps the configured clearance, and so does the flight.
    assert ClearanceMap(paper, 0.2).is_safe(np.asarray(record["reference"])).all()
    assert 0.2 <= record["min_clearance_m"] < 0.5 and record["clearance_m"] == 0.2
    assert not record["below_clearance"] and not record["collision"]
    assert record["disturbance"] is None
    json.dumps(record)  # plain JSON types only


def test_obstacle_distance_and_safety_numbers_by_hand():
    occ = np.zeros((4, 4, 4), dtype=bool)
    occ[1, 1, 1] = True  # the box [0.5, 1.0]³ with 0.5 m cells
    grid = GridMap(occ, start=(0, 0, 0), goal=(3, 3, 3), cell_size=(0.5, 0.5, 0.5))
    points = np.array(
        [
            [0.75, 0.75, 0.75],  # inside: 0
            [1.3, 0.75, 0.75],  # 0.3 off the +x face
            [1.3, 1.4, 0.75],  # off an edge: hypot(0.3, 0.4) = 0.5
            [0.2, 0.3, 0.1],  # off the corner (0.5, 0.5, 0.5): sqrt(0.09 + 0.04 + 0.16)
        ]
    )
    expected = [0.0, 0.3, 0.5, np.sqrt(0.29)]
    np.testing.assert_allclose(obstacle_distance(grid, points), expected, atol=1e-12)
    shifted = grid.replace(origin=(10.0, 0.0, 0.0))
    np.testing.assert_allclose(
        obstacle_distance(shifted, points + np.array([10.0, 0.0, 0.0])), expected
    )
    hover = simulate(Hover(position=(1.3, 1.4, 0.75), duration=0.5), OS4)
    numbers = safety_numbers(grid, hover, 0.6)
    assert numbers["min_clearance_m"] == pytest.approx(0.5)
    assert numbers["below_clearance"] and not numbers["collision"]


@pytest.mark.slow
def test_monte_carlo_is_reproducible_and_counts_the_trials(paper):
    config = from_dict(
        FlightConfig,
        {"airframe": "hummingbird", "disturbance": {"gust": 1.0, "drag": True, "seed": 4}},
    )
    cells = astar(paper).cells
    first = monte_carlo(paper, cells, config, 3, label="astar")
    again = monte_carlo(paper, cells, config, 3, label="astar")
    assert first == again
    assert first["seeds"] == [4, 5, 6] and first["trials"] == 3 and first["random"]
    rmse = sorted(t["rmse_m"] for t in first["per_trial"])
    assert len(set(rmse)) == 3
    assert first["rmse_m"]["p50"] == pytest.approx(rmse[1])
    assert first["collision_rate"] == 0.0
    assert first["min_clearance_m"]["min"] == min(t["min_clearance_m"] for t in first["per_trial"])
    single = fly(paper, cells, from_dict(FlightConfig, {**_as_dict(config), "disturbance": {
        "gust": 1.0, "drag": True, "seed": 5}}))  # fmt: skip
    assert single.record.rmse_m == pytest.approx(first["per_trial"][1]["rmse_m"], rel=1e-9)
    with pytest.raises(ConfigError, match="--trials"):
        monte_carlo(paper, cells, config, 0)


def _as_dict(config):
    from uavnav.config.convert import to_dict

    return to_dict(config)


@pytest.mark.slow
def test_tight_limits_slow_the_trajectory_and_name_the_bound(paper):
    limits = FlightLimits(max_tilt_deg=4.0, max_body_rate=10.0)
    config = FlightConfig(v_max=3.0, a_max=3.0, limits=limits)
    flight = fly(paper, astar(paper).cells, config)
    assert flight.record.time_scale > 1.0
    assert flight.record.active_limit == "tilt"
    report = feasibility(flight.trajectory, OS4, limits)
    assert report.feasible and report.ratio > 0.95


def test_config_is_validated_before_flying(paper):
    with pytest.raises(ConfigError, match=r"keeps at most 0\.500 m"):
        fly_path(paper, astar(paper).cells, FlightConfig(clearance=0.6))
    with pytest.raises(ConfigError, match="airframe"):
        FlightConfig(airframe="x500")
    config = from_dict(
        FlightConfig, {"gains": {"position": [10, 10, 12]}, "airframe": "hummingbird"}
    )
    assert config.gains.position == (10.0, 10.0, 12.0) and config.airframe == "hummingbird"


def _eval_file(tmp_path, grid, seeds):
    data = {"variant": "proposed", "map": grid.describe(), "seeds": seeds}
    path = tmp_path / "eval.json"
    path.write_text(json.dumps(data))
    return path


def test_eval_json_flies_only_seeds_that_reached_the_goal(paper, tmp_path):
    cells = astar(paper).cells.tolist()
    path = _eval_file(
        tmp_path,
        paper,
        [
            {"seed": 0, "success": False, "steps": 4, "outcome": "timeout", "path": cells[:5]},
            {"seed": 3, "success": True, "steps": len(cells) - 1, "outcome": "goal", "path": cells},
        ],
    )
    found = paths_from_eval(paper, path)
    assert [(label, seed) for label, seed, _ in found] == [("proposed", 3)]
    failed = _eval_file(
        tmp_path,
        paper,
        [{"seed": 0, "success": False, "steps": 4, "outcome": "timeout", "path": cells[:5]}],
    )
    with pytest.raises(ConfigError, match="no seed"):
        paths_from_eval(paper, failed)
    other = load_map("paper").replace(goal=(8, 8, 4))
    with pytest.raises(ConfigError, match="goal"):
        paths_from_eval(other, path)


def test_cli_fly_writes_the_run_folder(paper, tmp_path):
    cells = astar(paper).cells.tolist()
    eval_path = _eval_file(
        tmp_path,
        paper,
        [{"seed": 1, "success": True, "steps": len(cells) - 1, "outcome": "goal", "path": cells}],
    )
    out = tmp_path / "run"
    runner = CliRunner()
    result = runner.invoke(app, ["fly", "paper", "--path", str(eval_path), "--out", str(out)])
    assert result.exit_code == 0, result.output
    records = json.loads((out / "flight.json").read_text())
    assert [(r["label"], r["seed"]) for r in records] == [("proposed", 1)]
    for name in ("path3d.png", "top_view.png", "axes.png"):
        assert (out / name).stat().st_size > 1000
    exports = sorted(p.name for p in (out / "exports").iterdir())
    assert exports == [
        "proposed_seed1.plan",
        "proposed_seed1.waypoints",
        "proposed_seed1_crazyswarm.csv",
        "proposed_seed1_trajectory.csv",
    ]
    again = runner.invoke(app, ["fly", "paper", "--path", str(eval_path), "--out", str(out)])
    assert isinstance(again.exception, RunFolderError)


@pytest.mark.slow
def test_cli_fly_trials_writes_monte_carlo(tmp_path):
    out = tmp_path / "mc"
    args = ["fly", "paper", "--out", str(out), "--trials", "2", "--set", "airframe=hummingbird"]
    args += ["--set", "disturbance.gust=0.5", "--set", "disturbance.drag=true"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "2 trials, collision rate 0.0 %" in result.output
    runs = json.loads((out / "monte_carlo.json").read_text())
    assert [r["trials"] for r in runs] == [2] and runs[0]["seeds"] == [0, 1]
    assert (out / "monte_carlo.png").stat().st_size > 1000
    forced = CliRunner().invoke(app, [*args, "--force"])
    assert forced.exit_code == 0, forced.output
