"""``uavnav navigate --fly``: each episode flown as its map is discovered, a minimum-snap segment
re-solved from the reference's state at each new plan; judged on the true map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from tests.cli.test_errors import assert_usage_error, run_main

from uavnav.flight.mission import FlightConfig
from uavnav.flight.receding_horizon import RecedingHorizon
from uavnav.maps import load_map
from uavnav.maps.grid import GridMap
from uavnav.plan.navigators import Decision, View

WIND = [
    "--set", "flight.airframe=hummingbird",
    "--set", "flight.disturbance.wind=3",
    "--set", "flight.disturbance.gust=1",
    "--set", "flight.disturbance.drag=true",
]  # fmt: skip

#: The keys of ``uavnav fly``'s flight.json record that a discovered flight keeps.
FLY_KEYS = {
    "label", "seed", "airframe", "grid_path", "planned_length_m", "flown_length_m",
    "duration_s", "rmse_m", "max_error_m", "min_clearance_m", "clearance_m", "below_clearance",
    "collision", "disturbance", "snap_cost", "peak_thrust_n", "peak_tilt_deg", "time_scale",
    "clearance_insertions", "t", "reference", "flown",
}  # fmt: skip


def _run(argv: list[str]) -> None:
    from uavnav.cli import main

    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code in (0, None)


@pytest.fixture(scope="module")
def calm(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fly") / "calm"
    _run(["navigate", "detour", "--policy", "dstar-lite", "--fly", "--out", str(out)])
    return out


def test_a_calm_flight_tracks_its_reference_and_never_collides(calm: Path) -> None:
    record = json.loads((calm / "flight_seed0.json").read_text())
    assert set(record) >= FLY_KEYS
    assert {"replans", "collisions", "segments", "reached_goal", "episode_outcome"} <= set(record)
    assert record["episode_outcome"] == "goal" and record["reached_goal"]
    assert record["collisions"] == 0 and not record["collision"]
    assert record["min_clearance_m"] >= FlightConfig().clearance
    assert record["rmse_m"] < 1e-3 and record["max_error_m"] < 1e-2
    # the plan changed on the way (the cup's dead end) and the horizon receded
    reasons = [s["reason"] for s in record["segments"]]
    assert reasons[0] == "start" and "plan" in reasons and "horizon" in reasons
    assert record["replans"] == len(reasons) - 1 >= 3
    assert all(v < 1e-9 for v in record["replan_jumps"].values())
    grid = load_map("detour")
    end = np.asarray(record["reference"][-1])
    np.testing.assert_allclose(end, grid.to_metric(np.asarray(grid.goal)), atol=1e-6)
    summary = json.loads((calm / "navigate.json").read_text())["flight"]["summary"]
    assert summary["flights"] == 1 and summary["collisions"] == 0
    assert summary["min_clearance_m"] == record["min_clearance_m"]


def test_windy_flights_are_deterministic_and_their_trials_summarised(tmp_path: Path) -> None:
    argv = ["navigate", "detour", "--fly", "--trials", "3", *WIND]
    _run([*argv, "--out", str(tmp_path / "a")])
    _run([*argv, "--out", str(tmp_path / "b")])
    _run([*argv, "--set", "flight.disturbance.seed=5", "--out", str(tmp_path / "c")])
    a, b, c = (json.loads((tmp_path / k / "flight_seed0.json").read_text()) for k in "abc")
    assert a == b
    assert a["flown"] != c["flown"] and a["reference"] == c["reference"]
    assert a["disturbance"]["wind"] == 3 and a["rmse_m"] > 1e-4
    mc = json.loads((tmp_path / "a" / "monte_carlo_seed0.json").read_text())
    assert mc["trials"] == 3 and mc["seeds"] == [0, 1, 2]
    assert mc["per_trial"][0]["min_clearance_m"] == a["min_clearance_m"]  # trial 0 is the flight
    summary = json.loads((tmp_path / "a" / "navigate.json").read_text())["flight"]["summary"]
    assert summary["trials"]["flights"] == 3


class _Planner:
    """A navigator that keeps a fixed plan (what the horizon reads) and never replans."""

    def __init__(self, plan: np.ndarray) -> None:
        self.plan = plan


def test_a_segment_never_enters_what_the_belief_does_not_know() -> None:
    occ = np.zeros((3, 10, 3), bool)
    grid = GridMap(occ, start=(1, 0, 1), goal=(1, 9, 1), name="corridor")
    plan = np.array([(1, c, 1) for c in range(10)])
    known = np.zeros(occ.shape, bool)
    horizon = RecedingHorizon(grid, _Planner(plan), FlightConfig())
    known[1, :4, 1] = True  # the first scan: four cells of the corridor
    horizon.watch(View(occ, known.copy(), (1, 0, 1), grid.goal), Decision(3, False, 0), (1, 0, 1))
    horizon.navigator.plan = plan[1:]
    known[1, :7, 1] = True
    horizon.watch(View(occ, known.copy(), (1, 1, 1), grid.goal), Decision(3, False, 0), (1, 1, 1))
    first, second = horizon.segments
    assert [first.reason, second.reason] == ["start", "horizon"]
    assert first.cells[-1].tolist() == [1, 3, 1] and second.cells[-1].tolist() == [1, 6, 1]
    ref = horizon.reference
    times = np.linspace(0, second.start_s, 400)
    cols = grid.to_cell(ref.flat(times).position)[:, 1]
    assert cols.max() <= 3  # the first segment stayed in the cells known free when solved
    state = ref.pieces[0].flat(second.start_s)
    assert np.linalg.norm(state.velocity) > 0.1  # re-solved on the move
    np.testing.assert_allclose(ref.pieces[1].flat(0.0).jerk, state.jerk, atol=1e-9)


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--fly", "--set", "flight.nosuch=1"], "nosuch"),
        (["--fly", "--set", "flight.disturbance.windy=3"], "windy"),
        (["--set", "flight.v_max=2"], "add --fly"),
        (["--trials", "3"], "add --fly"),
        (["--fly", "--set", "flight.yaw=velocity"], "flight.yaw"),
        (["--fly", "--set", "horizon.ahead=20"], "horizon.ahead"),
    ],
)
def test_bad_flight_settings_are_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], says: str
) -> None:
    out = tmp_path / "out"
    code, stdout, err = run_main(["navigate", "detour", "--out", str(out), *args], capsys)
    assert says in assert_usage_error(code, stdout, err)
    assert not out.exists()


def test_force_starts_a_flown_folder_over(tmp_path: Path) -> None:
    """--force empties what navigate --fly --trials wrote (its flights and Monte Carlo files,
    and a temporary file a killed write of one left), and keeps refusing a user's file."""
    from uavnav.errors import RunFolderError
    from uavnav.run_folder import clear_run_folder

    out = tmp_path / "flown"
    out.mkdir()
    (out / "manifest.json").write_text(json.dumps({"kind": "navigate"}))
    for name in ("navigate.json", "flight_seed0.json", "monte_carlo_seed0.json", "viewer.html"):
        (out / name).write_text("{}")
    (out / ".flight_seed1.k3j9x2ab.json").write_text("half")
    clear_run_folder(out, "navigate")
    assert list(out.iterdir()) == []
    (out / "manifest.json").write_text(json.dumps({"kind": "navigate"}))
    (out / "notes.txt").write_text("mine")
    with pytest.raises(RunFolderError, match=r"notes\.txt"):
        clear_run_folder(out, "navigate")
