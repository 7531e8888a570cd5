"""A navigated episode flown as its map was discovered, and the record of that flight.

:class:`~uavnav.flight.receding_horizon.RecedingHorizon` gives the stitched reference the drone
tracked while it learned the map; here the quadrotor model and its controller fly it once, from
rest at the start, under the flight config's disturbance (one continuous simulation: the vehicle
carries its state across every replan), and the flight is judged on the TRUE map. The record is
``uavnav fly``'s flight.json record (:mod:`uavnav.flight.mission`) where its keys apply, plus
``replans``, ``collisions`` (flown samples inside an obstacle of the true map or off the grid)
and each segment; :func:`discovered_trials` flies the same reference under N seeded draws of the
disturbance (collision rate, the min-clearance distribution).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavnav.errors import ConfigError
from uavnav.flight.airframe import airframe_by_name
from uavnav.flight.mission import (
    RECORD_RATE_HZ,
    FlightConfig,
    changed_disturbance,
    resample,
    safety_numbers,
    trial_flights,
)
from uavnav.flight.receding_horizon import RecedingHorizon
from uavnav.flight.simulate import FlightResult, flight_metrics, simulate
from uavnav.maps.grid import GridMap
from uavnav.records.flight_file import FlightRecord
from uavnav.trajectory.safety import obstacle_distance
from uavnav.trajectory.stitched import StitchedReference


def check_flyable(config: FlightConfig) -> None:
    """Refuse, before any work, the flight settings a receding-horizon flight cannot honour."""
    if config.yaw != "hold":
        raise ConfigError(
            f"flight.yaw {config.yaw!r}: navigate --fly holds the heading (a replanned segment "
            "starts from the reference's position, velocity, acceleration and jerk; the yaw "
            "spline is not carried over); use flight.yaw=hold"
        )
    if config.optimize_timing:
        raise ConfigError(
            "flight.optimize_timing: navigate --fly keeps the trapezoidal timing of each "
            "replanned segment (its start is moving); use flight.optimize_timing=false"
        )


def collisions(grid: GridMap, result: FlightResult) -> int:
    """Flown samples (at the control rate) inside an obstacle cell of ``grid`` or off it."""
    flown = np.asarray(result.states.position)
    inside = obstacle_distance(grid, flown) <= 0.0
    outside = ~grid.in_grid(grid.to_cell(flown))
    return int(np.sum(inside | outside))


def replan_jumps(reference: StitchedReference) -> dict[str, float]:
    """The largest jump of position, velocity, acceleration and jerk at the replan times
    (0 to rounding when every segment starts from its predecessor's state)."""
    names = ("position", "velocity", "acceleration", "jerk")
    worst = dict.fromkeys(names, 0.0)
    pieces, starts = reference.pieces, reference.starts
    for k in range(1, len(pieces)):
        before = pieces[k - 1].flat(starts[k] - starts[k - 1])[:4]
        after = pieces[k].flat(0.0)[:4]
        for name, a, b in zip(names, before, after, strict=True):
            worst[name] = max(worst[name], float(np.max(np.abs(np.asarray(a) - b))))
    return worst


def _simulate(reference: StitchedReference, config: FlightConfig) -> FlightResult:
    return simulate(
        reference,
        airframe_by_name(config.airframe),
        config.gains,
        config.dt,
        substeps=int(config.substeps),
        disturbance=config.disturbance,
    )


def discovered_flight(
    grid: GridMap,
    episode: dict[str, Any],
    planner: RecedingHorizon,
    config: FlightConfig,
    label: str,
) -> FlightRecord:
    """Fly the reference ``planner`` kept during ``episode`` (navigate.json's record of it) and
    describe the flight in flight.json's format, judged on the TRUE ``grid``."""
    reference = planner.reference
    if reference is None:
        raise ConfigError(f"seed {episode['seed']}: the episode never moved; nothing to fly")
    result = _simulate(reference, config)
    metrics = flight_metrics(result, grid.cell_size)
    t, ref = resample(result.times, result.reference, RECORD_RATE_HZ)
    _, flown = resample(result.times, np.asarray(result.states.position), RECORD_RATE_HZ)
    snap = reference.flat(result.times).snap
    end_cell = grid.to_cell(reference.flat(reference.duration).position)
    segments = planner.segments
    disturbance = config.disturbance
    return FlightRecord(
        label=label,
        seed=episode["seed"],
        airframe=result.airframe.name,
        episode_outcome=episode["outcome"],
        reached_goal=bool(episode["success"] and tuple(end_cell) == tuple(grid.goal)),
        flown_to_cell=[int(v) for v in end_cell],
        grid_path=np.asarray(episode["path"]),
        planned_length_m=round(float(np.sum(np.linalg.norm(np.diff(ref, axis=0), axis=1))), 6),
        flown_length_m=round(metrics["flown_length_m"], 6),
        duration_s=round(metrics["duration_s"], 6),
        rmse_m=metrics["rmse_m"],
        max_error_m=metrics["max_error_m"],
        **safety_numbers(grid, result, config.clearance),
        collisions=collisions(grid, result),
        replans=len(segments) - 1,
        replans_refused=len(planner.refused),
        refusals=planner.refused,
        entered_unknown=planner.entered_unknown,
        replan_jumps=replan_jumps(reference),
        disturbance=None
        if not disturbance.active
        else {"seed": disturbance.seed, **changed_disturbance(disturbance)},
        snap_cost=float(np.sum(snap[:-1] ** 2) * config.dt),
        peak_thrust_n=round(metrics["peak_thrust_n"], 6),
        peak_tilt_deg=round(metrics["peak_tilt_deg"], 6),
        time_scale=round(max(s.time_scale for s in segments), 6),
        clearance_insertions=int(sum(s.insertions for s in segments)),
        segments=[s.to_json() for s in segments],
        t=np.round(t, 6),
        reference=np.round(ref, 6),
        flown=np.round(flown, 6),
    )


def discovered_trials(
    grid: GridMap,
    episode: dict[str, Any],
    planner: RecedingHorizon,
    config: FlightConfig,
    trials: int,
    label: str,
) -> dict[str, Any]:
    """The same stitched reference flown under ``trials`` draws of the disturbance (seeds
    ``disturbance.seed`` … ``+ trials − 1``): collision rate, share below the clearance, and the
    distributions of min clearance and tracking error, with every trial's numbers."""
    reference = planner.reference
    if reference is None:
        raise ConfigError(f"seed {episode['seed']}: the episode never moved; nothing to fly")
    airframe = airframe_by_name(config.airframe)
    first = config.disturbance.seed
    seeds = list(range(first, first + int(trials)))
    rows = []
    for trial_seed, result in trial_flights(reference, config, trials):
        metrics = flight_metrics(result, grid.cell_size)
        rows.append(
            {
                "seed": trial_seed,
                "rmse_m": metrics["rmse_m"],
                "max_error_m": metrics["max_error_m"],
                **safety_numbers(grid, result, config.clearance),
                "collisions": collisions(grid, result),
            }
        )

    def quantiles(key: str) -> dict[str, float | None]:
        values = np.array([r[key] for r in rows if r[key] is not None], dtype=float)
        if values.size == 0:
            return dict.fromkeys(("min", "p5", "p50", "p95", "max"))
        qs = (("min", 0.0), ("p5", 0.05), ("p50", 0.5), ("p95", 0.95), ("max", 1.0))
        return {name: float(np.quantile(values, q)) for name, q in qs}

    return {
        "label": label,
        "seed": episode["seed"],
        "airframe": airframe.name,
        "trials": len(rows),
        "seeds": seeds,
        "disturbance": {"seed": first, **changed_disturbance(config.disturbance)},
        "clearance_m": config.clearance,
        "replans": len(planner.segments) - 1,
        "collision_rate": float(np.mean([r["collision"] for r in rows])),
        "below_clearance_rate": float(np.mean([r["below_clearance"] for r in rows])),
        "min_clearance_m": quantiles("min_clearance_m"),
        "rmse_m": quantiles("rmse_m"),
        "max_error_m": quantiles("max_error_m"),
        "duration_s": round(float(reference.duration), 6),
        "per_trial": rows,
    }
