"""A synthetic finished compare run in the documented format (docs/run-folder.md), no training.

Greedy actions descend a breadth-first distance field to the goal, so the policy, paths and
flights are consistent with the map; training curves are random but seeded.
"""

from __future__ import annotations

import collections
import csv
import json
from pathlib import Path

import numpy as np
import yaml

from uavnav.config.convert import to_dict
from uavnav.learn.config import train_config
from uavnav.maps import MOVES, GridMap
from uavnav.run_folder import METRIC_COLUMNS


def tiny_map() -> GridMap:
    occ = np.zeros((5, 5, 3), dtype=bool)
    occ[2, 1:4, 0:2] = True
    occ[1, 3, :] = True
    return GridMap(occ, start=(0, 0, 0), goal=(4, 4, 1), name="tiny")


def distance_field(grid: GridMap) -> np.ndarray:
    dist = np.full(grid.shape, -1)
    dist[grid.goal] = 0
    queue = collections.deque([grid.goal])
    while queue:
        cell = queue.popleft()
        for move in MOVES:
            nxt = tuple(int(v) for v in np.array(cell) + move)
            if grid.is_free(np.array(nxt)) and dist[nxt] < 0:
                dist[nxt] = dist[cell] + 1
                queue.append(nxt)
    return dist


def greedy_actions(grid: GridMap) -> np.ndarray:
    dist = distance_field(grid)
    actions = np.full(grid.shape, -1)
    for cell in np.argwhere(~grid.occupancy):
        best, best_d = 0, None
        for a, move in enumerate(MOVES):
            nxt = cell + move
            if grid.is_free(nxt) and dist[tuple(nxt)] >= 0:
                d = dist[tuple(nxt)]
                if best_d is None or d < best_d:
                    best, best_d = a, d
        actions[tuple(cell)] = best
    return actions


def follow(grid: GridMap, actions: np.ndarray, limit: int = 100) -> list[list[int]]:
    cell = np.array(grid.start)
    path = [cell.tolist()]
    while tuple(cell) != grid.goal and len(path) < limit:
        cell = cell + MOVES[actions[tuple(cell)]]
        path.append(cell.tolist())
    return path


def prune(path: list[list[int]]) -> list[list[int]]:
    """Keep the corners of a grid path (where the direction changes)."""
    pts = np.array(path)
    keep = [0]
    for i in range(1, len(pts) - 1):
        if not np.array_equal(pts[i] - pts[i - 1], pts[i + 1] - pts[i]):
            keep.append(i)
    keep.append(len(pts) - 1)
    return pts[keep].tolist()


def polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1).sum())


def flight_record(grid: GridMap, label: str, seed: int, path, rng) -> dict:
    waypoints = prune(path)
    wp_m = grid.to_metric(np.array(waypoints))
    seg = np.linalg.norm(np.diff(wp_m, axis=0), axis=1)
    arc = np.concatenate([[0], np.cumsum(seg)])
    speed = 1.0
    duration = arc[-1] / speed
    t = np.arange(0, duration, 0.02)
    t = np.append(t, duration)
    s = t * speed
    ref = np.stack([np.interp(s, arc, wp_m[:, k]) for k in range(3)], axis=1)
    flown = ref + 0.01 * np.sin(np.outer(t, [1.0, 2.0, 3.0]) + seed)
    err = np.linalg.norm(flown - ref, axis=1)
    return {
        "label": label,
        "seed": seed,
        "grid_path": path,
        "waypoints_cells": waypoints,
        "waypoints_m": wp_m.tolist(),
        "planned_length_cells": polyline_length(waypoints),
        "planned_length_m": polyline_length(wp_m),
        "flown_length_m": polyline_length(flown),
        "duration_s": float(duration),
        "rmse_m": float(np.sqrt(np.mean(err**2))),
        "max_error_m": float(err.max()),
        "snap_cost": float(rng.uniform(5, 15)),
        "peak_thrust_n": 7.1,
        "peak_tilt_deg": 8.4,
        "active_limit": "v_max",
        "t": t.tolist(),
        "reference": ref.tolist(),
        "flown": flown.tolist(),
    }


def write_run(
    root: Path,
    grid: GridMap | None = None,
    learners: tuple[str, ...] = ("dqn", "proposed"),
    seeds: tuple[int, ...] = (0, 1),
    episodes: int = 30,
    fail: tuple[tuple[str, int], ...] = (("dqn", 1),),
) -> Path:
    """Write a complete compare folder; ``fail`` lists (learner, seed) whose greedy path fails."""
    grid = grid or tiny_map()
    root.mkdir(parents=True, exist_ok=True)
    grid.save(root / "map.npz")
    (root / "config.yaml").write_text(yaml.safe_dump({"episodes": episodes, "seeds": len(seeds)}))
    manifest = {
        "kind": "compare",
        "versions": {"uavnav": "0.1.0", "python": "3.12.0", "jax": "0.10.2", "numpy": "2.4.6"},
        "command": ["uavnav", "compare", grid.name],
        "seeds": list(seeds),
        "variant": "compare",
        "map": grid.describe(),
        "created": "2025-01-01T00:00:00",
    }
    (root / "manifest.json").write_text(json.dumps(manifest))
    actions = greedy_actions(grid)
    good_path = follow(grid, actions)
    astar_wp = prune(good_path)
    refs = {
        "astar": {
            "steps": len(good_path) - 1,
            "length": float(len(good_path) - 1),
            "waypoints": astar_wp,
        },
        "anyangle": {
            "steps": len(good_path) - 1,
            "length": polyline_length([astar_wp[0], astar_wp[-1]]) * 1.05,
            "waypoints": [astar_wp[0], astar_wp[-1]],
        },
    }
    refs["mdp_planning"] = {
        "success": True,
        "steps": len(good_path) - 1,
        "outcome": "goal",
        "cells": good_path,
        "grid_length": float(len(good_path) - 1),
        "length": polyline_length(astar_wp),
        "waypoints": astar_wp,
        "gamma": 0.99,
        "sweeps": 12,
        "converged": True,
    }
    (root / "references.json").write_text(json.dumps(refs))
    (root / "flight").mkdir(exist_ok=True)
    for li, name in enumerate(learners):
        folder = root / "train" / name
        folder.mkdir(parents=True, exist_ok=True)
        learner = train_config(name, seeds=list(seeds), episodes=episodes)
        (folder / "config.yaml").write_text(yaml.safe_dump(to_dict(learner)))
        rows, evals, flights = [], [], []
        for seed in seeds:
            rng = np.random.default_rng(1000 * li + seed)
            p = np.clip(np.linspace(0.2, 1.2 + 0.2 * li, episodes), 0, 1)
            success = (rng.random(episodes) < p).astype(int)
            if name == "proposed":
                success[-12:] = 1  # a full 10-episode window of successes near the end
            eps = np.maximum(0.05, 1 - np.arange(episodes) / episodes)
            history: list[int] = []
            for e in range(episodes):
                history.append(int(success[e]))
                loss = "nan" if e < 3 else f"{rng.uniform(0.1, 1.0) / (1 + e):.6f}"
                rows.append(
                    {
                        "variant": name,
                        "seed": seed,
                        "episode": e,
                        "reward": f"{rng.normal(success[e] * 10 - 3, 1):.4f}",
                        "steps": int(rng.integers(8, 40)),
                        "loss": loss,
                        "epsilon": f"{eps[e]:.4f}",
                        "success": int(success[e]),
                        "success_rate": f"{np.mean(history[-100:]):.4f}",
                        "mean_q": f"{rng.normal(2 + e / 10, 0.3):.4f}",
                    }
                )
            failed = (name, seed) in fail
            path = good_path[:3] if failed else good_path
            evals.append(
                {
                    "seed": seed,
                    "success": not failed,
                    "steps": len(path) - 1 if not failed else 100,
                    "outcome": "timeout" if failed else "goal",
                    "path": path,
                    "greedy_actions": actions.tolist(),
                }
            )
            if not failed:
                flights.append(flight_record(grid, name, seed, path, rng))
        with (folder / "metrics.csv").open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=METRIC_COLUMNS)  # the columns runs write
            writer.writeheader()
            writer.writerows(rows)
        eval_doc = {
            "variant": name,
            "map": grid.describe(),
            "astar_steps": refs["astar"]["steps"],
            "seeds": evals,
        }
        (folder / "eval.json").write_text(json.dumps(eval_doc))
        (root / "flight" / f"{name}.json").write_text(json.dumps(flights))
    return root
