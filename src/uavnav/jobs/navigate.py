"""``uavnav navigate``: episodes of a navigator in a map it has never seen, and their run folder.

Each episode (one per seed: the seed draws the sensor's noise, dropout and drift) starts with an
empty belief; after every move the sensor scans the TRUE map and the scan is integrated at the
estimated pose (:mod:`uavnav.mdp.unknown`); the navigator decides from the belief alone
(:class:`~uavnav.plan.navigators.View`). With ``sensor.kind: none`` the navigator is handed the
whole true map instead (the known-map world), which times its decisions where nothing is unknown.

The folder holds ``navigate.json`` (the resolved sensor and belief model, one record per episode:
success, steps, the oracle's steps, collisions with the TRUE map, replans, decision time, the
true path), ``belief_seed{K}.npz`` (the final belief: ``log_odds``, ``known``, ``shape``, and how
it grew, a change list a step: :mod:`uavnav.mdp.belief_growth`), ``viewer.html`` (the belief
played step by step beside the true map: :mod:`uavnav.report.belief_viewer`) and, with
``--scans``, every scan as ``scans/seed{K}/{step:05d}.pcd`` (:mod:`uavnav.export.pcd`).
With ``--fly`` every episode is also flown as its map was discovered
(:mod:`uavnav.flight.receding_horizon`, :mod:`uavnav.flight.discovered`): ``flight_seed{K}.json``
and, with ``--trials N``, ``monte_carlo_seed{K}.json``. An episode that does not reach the goal
is flown as far as it went (its record says so: ``episode_outcome``, ``reached_goal``).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from uavnav.config import merge
from uavnav.config.convert import to_dict
from uavnav.errors import ConfigError
from uavnav.export.pcd import write_scan_pcd
from uavnav.flight.discovered import check_flyable, discovered_flight, discovered_trials
from uavnav.flight.mission import FlightConfig
from uavnav.flight.receding_horizon import HorizonConfig, RecedingHorizon
from uavnav.io import write_json
from uavnav.maps.grid import GridMap
from uavnav.mdp import core, unknown
from uavnav.mdp.belief import BeliefConfig, occupied
from uavnav.mdp.belief_growth import BeliefGrowth, GrowthRecorder, belief_file, write_belief
from uavnav.mdp.sensor import HEADINGS, Sensor, SensorConfig
from uavnav.plan.astar import astar
from uavnav.plan.navigators import Decision, Navigator, View
from uavnav.records.flight_file import write_flight
from uavnav.records.navigate_file import (
    DecisionTimes,
    NavigateEpisode,
    NavigateFile,
    write_navigate,
)
from uavnav.report.belief_viewer import played_episode, write_belief_viewer

#: Most bytes one episode's belief and scan may take before a run is refused (the belief is
#: 5 bytes a cell; the scan's traversal about 24 bytes a cell visited per beam).
MAX_EPISODE_BYTES = 4 * 2**30


def _lidar() -> SensorConfig:
    return SensorConfig(kind="lidar")


def _room_to_turn_back() -> core.MDPConfig:
    return core.MDPConfig(max_steps=400)


@dataclass(frozen=True)
class NavigateConfig:
    """``uavnav navigate``: the sensor, the belief model, the rules and the seeds."""

    sensor: SensorConfig = field(default_factory=_lidar)
    """The range sensor (a lidar by default here: navigate is about maps not given; "none"
    hands the navigator the true map)."""
    belief: BeliefConfig = field(default_factory=BeliefConfig)
    """OctoMap's sensor model for the belief."""
    mdp: core.MDPConfig = field(default_factory=_room_to_turn_back)
    """The MDP's rules; max_steps 400 (assumed: room to explore dead ends and turn back)."""
    seeds: tuple[int, ...] = (0,)
    """One episode per seed; the seed draws the sensor noise, dropout and drift."""
    flight: FlightConfig = field(default_factory=FlightConfig)
    """With ``--fly``: how each episode is flown as its map is discovered (the quadrotor, its
    controller, the disturbance; ``uavnav fly``'s settings)."""
    horizon: HorizonConfig = field(default_factory=HorizonConfig)
    """With ``--fly``: how far one replanned segment reaches and when it is re-solved."""

    @classmethod
    def resolve_config(cls, data: dict[str, Any]) -> dict[str, Any]:
        """Lay this record's own defaults of its sections (a lidar, 400 steps) under the data,
        so that ``--set sensor.range_noise=0.02`` changes the lidar's noise instead of building
        a sensor from the SensorConfig class's defaults (kind none)."""
        out = dict(data)
        for name, section in (("sensor", _lidar()), ("mdp", _room_to_turn_back())):
            given = out.get(name)
            if isinstance(given, dict):
                out[name] = merge(to_dict(section), given)
        return out

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ConfigError("seeds must list at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"seeds must be distinct, got {list(self.seeds)}")


def check_fits(grid: GridMap, cfg: NavigateConfig) -> None:
    """Refuse, before any work, a belief and scan that would not fit in memory."""
    if cfg.sensor.kind == "none":
        return
    sensor = Sensor(cfg.sensor, grid.cell_size)
    need = 5 * grid.n_cells + 24 * cfg.sensor.beams * sensor.cells_per_beam
    if need > MAX_EPISODE_BYTES:
        raise ConfigError(
            f"the belief of {grid.n_cells:,} cells and a scan of {cfg.sensor.beams:,} beams × "
            f"{sensor.cells_per_beam} cells need about {need / 2**30:.1f} GiB, over the "
            f"{MAX_EPISODE_BYTES / 2**30:.0f} GiB an episode may take; use a coarser map, fewer "
            "beams or a shorter sensor.range_max_m"
        )


@dataclass
class Episode:
    """What one episode did (one record of ``navigate.json``)."""

    seed: int
    success: bool
    outcome: str
    steps: int
    oracle_steps: int
    collisions: int
    replans: int
    expansions: int
    decision_ms: list[float]
    path: list[list[int]]
    growth: BeliefGrowth | None = None
    """How the belief grew, step by step (None on a known map); not in ``navigate.json``: it
    goes to ``belief_seed{K}.npz``."""

    def record(self) -> NavigateEpisode:
        """The episode as ``navigate.json`` records it."""
        return NavigateEpisode(
            seed=self.seed,
            success=self.success,
            outcome=self.outcome,
            steps=self.steps,
            oracle_steps=self.oracle_steps,
            steps_over_oracle=self.steps / self.oracle_steps if self.success else None,
            collisions=self.collisions,
            replans=self.replans,
            expansions=self.expansions,
            # a learned planner plans in its first decision (uavnav.learn.known_map)
            decision_ms=DecisionTimes.of(self.decision_ms),
            path=self.path,
        )

    def to_json(self) -> dict[str, Any]:
        return self.record().to_json()


class World:
    """The compiled unknown-map world of one grid and config (``jit`` once, every seed)."""

    def __init__(self, grid: GridMap, cfg: NavigateConfig) -> None:
        self.grid = grid
        self.cfg = cfg
        self.params = core.env_params(grid)
        self.known_map = cfg.sensor.kind == "none"
        if self.known_map:
            self._step_known = jax.jit(lambda p, s, a: core.step(p, s, a, cfg.mdp))
            return
        self.world = unknown.UnknownWorld(Sensor(cfg.sensor, grid.cell_size), cfg.belief, cfg.mdp)
        world = self.world
        self._reset = jax.jit(lambda p, k: unknown.reset(world, p, k))
        self._step = jax.jit(lambda p, s, a: unknown.step(world, p, s, a))
        self._look = jax.jit(
            lambda s: (
                occupied(s.belief, world.belief),
                s.belief.known,
                unknown.estimated_cell(s, world),
            )
        )

    def on(self, grid: GridMap) -> World:
        """The same compiled world on another map of the same shape (no recompilation)."""
        if grid.shape != self.grid.shape:
            raise ConfigError(f"map {grid.name} is {grid.shape}, this world {self.grid.shape}")
        other = copy.copy(self)
        other.grid = grid
        other.params = core.env_params(grid)
        return other

    def run(
        self,
        navigator: Navigator,
        seed: int,
        oracle_steps: int,
        scans: Path | None,
        watch: Callable[[View, Decision, tuple[int, int, int]], None] | None = None,
    ) -> tuple[Episode, Any]:
        """One episode of ``navigator``; the final belief (None on a known map) comes second.
        ``watch`` sees every decision with the view it was made from and the TRUE cell the
        drone was in (a receding-horizon flight replans from them)."""
        grid = self.grid
        navigator.reset(grid.shape, grid.goal)
        times: list[float] = []
        replans = expansions = collisions = 0
        path = [list(grid.start)]
        outcome = "timeout"
        growth = None
        if self.known_map:
            env = core.reset(self.params)
            known = np.ones(grid.shape, bool)
        else:
            state = self._reset(self.params, jax.random.PRNGKey(seed))
            growth = GrowthRecorder(grid.n_cells)
            if scans is not None:
                self._write_scan(scans / "00000.pcd", state)
        for t in range(1, self.cfg.mdp.max_steps + 1):
            if self.known_map:
                cell = tuple(int(v) for v in env.position)
                view = View(grid.occupancy, known, cell, grid.goal)
            else:
                blocked, seen, est = (np.asarray(v) for v in self._look(state))
                growth.see(len(path) - 1, seen, blocked)  # the belief after the last move
                view = View(blocked, seen, tuple(int(v) for v in est), grid.goal)
            start = time.perf_counter()
            decision = navigator.decide(view)
            times.append(1000 * (time.perf_counter() - start))
            replans += decision.replanned
            expansions += decision.expansions
            if watch is not None:
                watch(view, decision, (path[-1][0], path[-1][1], path[-1][2]))
            if decision.action < 0:
                outcome = "stuck"
                break
            action = jnp.int32(decision.action)
            if self.known_map:
                result = self._step_known(self.params, env, action)
                env = result.state
            else:
                state, result = self._step(self.params, state, action)
                if scans is not None:
                    self._write_scan(scans / f"{t:05d}.pcd", state)
            path.append([int(v) for v in result.state.position])
            code = int(result.outcome)
            collisions += code == core.OUTCOME_OBSTACLE
            if bool(result.terminated) or bool(result.truncated):
                outcome = core.OUTCOME_NAMES[code] if bool(result.terminated) else "timeout"
                break
        if growth is not None:
            blocked, seen, _ = (np.asarray(v) for v in self._look(state))
            growth.see(len(path) - 1, seen, blocked)  # the final move's scan
        success = outcome == "goal"
        episode = Episode(
            seed=seed,
            success=success,
            outcome=outcome,
            steps=len(path) - 1,
            oracle_steps=oracle_steps,
            collisions=collisions,
            replans=replans,
            expansions=expansions,
            decision_ms=times,
            path=path,
            growth=None if growth is None else growth.growth(),
        )
        return episode, None if self.known_map else state.belief

    def _write_scan(self, path: Path, state: unknown.UnknownState) -> None:
        scan = state.scan
        origin = np.asarray(self.grid.origin)
        write_scan_pcd(
            path,
            np.asarray(scan.points) + origin,
            np.asarray(scan.valid),
            self.cfg.sensor.rows,
            np.asarray(scan.origin_m) + origin,
            HEADINGS[int(scan.heading)],
        )


def run_episodes(grid: GridMap, navigator: Navigator, cfg: NavigateConfig) -> list[Episode]:
    """One episode of ``navigator`` per seed of ``cfg``, in memory (nothing written)."""
    oracle_steps = astar(grid).steps
    world = World(grid, cfg)
    return [world.run(navigator, seed, oracle_steps, None)[0] for seed in cfg.seeds]


def flown_corridor(grid: GridMap, path: list[list[int]]) -> GridMap:
    """The map a navigated path is flown in after the fact: the cells the drone passed through
    free, every other cell blocked. Smoothing and the clearance check then keep the flight to
    the way the drone went (its dead ends and turns back included), never a shortcut through
    space it learned of only later or never saw; the true map judges the flight as well."""
    free = np.zeros(grid.shape, bool)
    cells = np.asarray(path).reshape(-1, 3)
    free[tuple(cells.T)] = True
    free[grid.start] = free[grid.goal] = True
    return GridMap(
        ~free,
        start=grid.start,
        goal=grid.goal,
        cell_size=grid.cell_size,
        origin=grid.origin,
        name=f"{grid.name}, the cells flown through",
    )


def sensor_record(cfg: NavigateConfig, grid: GridMap) -> dict[str, Any]:
    """The resolved sensor as ``navigate.json`` records it (with its beam count)."""
    record = to_dict(cfg.sensor)
    if cfg.sensor.kind != "none":
        record["beams"] = cfg.sensor.beams
        record["rows"] = cfg.sensor.rows
    return record


def navigate(
    grid: GridMap,
    navigator: Navigator,
    cfg: NavigateConfig,
    out: Path,
    *,
    scans: bool = False,
    progress: Any = None,
    fly: bool = False,
    trials: int = 0,
) -> NavigateFile:
    """Run one episode per seed and write the folder's files; returns ``navigate.json``'s record.
    ``fly``: fly each episode as its map is discovered; ``trials`` > 0: also that many draws of
    the flight's disturbance."""
    oracle_steps = astar(grid).steps
    world = World(grid, cfg)
    episodes = []
    trial_records = []
    played = []
    for seed in cfg.seeds:
        folder = out / "scans" / f"seed{seed}" if scans and not world.known_map else None
        planner = RecedingHorizon(grid, navigator, cfg.flight, cfg.horizon) if fly else None
        watch = None if planner is None else planner.watch
        episode, belief = world.run(navigator, seed, oracle_steps, folder, watch)
        record = episode.record()
        if planner is not None:
            planner.finish((episode.path[-1][0], episode.path[-1][1], episode.path[-1][2]))
            note = _fly_episode(grid, record.to_json(), planner, cfg, out, trials, trial_records)
            record = replace(record, flight=note)
        episodes.append(record)
        if belief is not None:
            write_belief(belief_file(out, seed), belief.log_odds, belief.known, episode.growth)
            played.append(played_episode(f"{navigator.name}, seed {seed}", record, episode.growth))
        if progress is not None:
            progress(episode)
    flight = None
    if fly:
        flight = {
            "config": to_dict(cfg.flight),
            "horizon": to_dict(cfg.horizon),
            "summary": flight_summary([e.to_json() for e in episodes], trial_records),
        }
    data = NavigateFile(
        map=grid.describe(),
        policy=navigator.name,
        sensor=sensor_record(cfg, grid),
        belief=cfg.belief.to_json(),
        max_steps=cfg.mdp.max_steps,
        summary=episode_summary([e.to_json() for e in episodes]),
        episodes=tuple(episodes),
        flight=flight,
    )
    if played:
        title = f"uavnav navigate: {navigator.name} on '{grid.name}', the belief step by step"
        write_belief_viewer(grid, played, out / "viewer.html", title)
    write_navigate(out / "navigate.json", data)
    return data


def check_flight_settings(cfg: NavigateConfig, fly: bool, overrides: list[str]) -> None:
    """Refuse, before any work, flight settings without ``--fly`` or that ``--fly`` cannot use."""
    given = [o for o in overrides if o.strip().startswith(("flight.", "horizon."))]
    if given and not fly:
        raise ConfigError(f"--set {given[0].strip()} applies to the flight: add --fly")
    if fly:
        check_flyable(cfg.flight)


def _fly_episode(
    grid: GridMap,
    record: dict[str, Any],
    planner: RecedingHorizon,
    cfg: NavigateConfig,
    out: Path,
    trials: int,
    trial_records: list[dict[str, Any]],
) -> dict[str, Any]:
    """Fly one episode's stitched reference, write its files; navigate.json's note of it."""
    seed = record["seed"]
    if planner.reference is None:
        return {"flown": False, "why": "the episode never moved"}
    label = f"{record['outcome']} episode, seed {seed}"
    flight = discovered_flight(grid, record, planner, cfg.flight, label)
    write_flight(out / f"flight_seed{seed}.json", flight)
    note: dict[str, Any] = {
        "flown": True,
        "file": f"flight_seed{seed}.json",
        "reached_goal": flight.reached_goal,
        "duration_s": flight.duration_s,
        "replans": flight.replans,
        "replans_refused": flight.replans_refused,
        "collisions": flight.collisions,
        "min_clearance_m": flight.min_clearance_m,
        "rmse_m": flight.rmse_m,
    }
    if trials:
        mc = discovered_trials(grid, record, planner, cfg.flight, trials, label)
        write_json(out / f"monte_carlo_seed{seed}.json", mc)
        trial_records.append(mc)
        note["monte_carlo"] = {
            "file": f"monte_carlo_seed{seed}.json",
            "trials": mc["trials"],
            "collision_rate": mc["collision_rate"],
            "min_clearance_m": mc["min_clearance_m"]["min"],
        }
    return note


def flight_summary(
    episodes: list[dict[str, Any]], trial_records: list[dict[str, Any]]
) -> dict[str, Any]:
    """Over the flown episodes: collisions with the true map, the closest approach, replans;
    over every Monte-Carlo trial (if any): the collision rate and min-clearance distribution."""
    flown = [e["flight"] for e in episodes if e.get("flight", {}).get("flown")]
    clearances = [f["min_clearance_m"] for f in flown if f["min_clearance_m"] is not None]
    out: dict[str, Any] = {
        "flights": len(flown),
        "reached_goal": int(sum(f["reached_goal"] for f in flown)),
        "flights_with_collision": int(sum(f["collisions"] > 0 for f in flown)),
        "collisions": int(sum(f["collisions"] for f in flown)),
        "min_clearance_m": min(clearances, default=None),
        "replans_mean": float(np.mean([f["replans"] for f in flown])) if flown else None,
        "replans_refused": int(sum(f["replans_refused"] for f in flown)),
    }
    rows = [row for mc in trial_records for row in mc["per_trial"]]
    if rows:
        values = np.array([r["min_clearance_m"] for r in rows if r["min_clearance_m"] is not None])
        out["trials"] = {
            "flights": len(rows),
            "collision_rate": float(np.mean([r["collision"] for r in rows])),
            "below_clearance_rate": float(np.mean([r["below_clearance"] for r in rows])),
            "min_clearance_m": {
                name: float(np.quantile(values, q)) if values.size else None
                for name, q in (("min", 0.0), ("p5", 0.05), ("p50", 0.5), ("max", 1.0))
            },
        }
    return out


def episode_summary(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, steps over the oracle's (successful episodes), collisions, decision time."""
    won = [e for e in episodes if e["success"]]
    means = [e["decision_ms"]["mean"] for e in episodes if e["decision_ms"]["mean"] is not None]
    return {
        "episodes": len(episodes),
        "success_rate": len(won) / len(episodes),
        "steps_over_oracle": float(np.mean([e["steps_over_oracle"] for e in won])) if won else None,
        "collisions": int(sum(e["collisions"] for e in episodes)),
        "replans": float(np.mean([e["replans"] for e in episodes])),
        "decision_ms_mean": float(np.mean(means)) if means else None,
        "decision_ms_max": max(
            (e["decision_ms"]["max"] for e in episodes if e["decision_ms"]["max"] is not None),
            default=None,
        ),
    }
