"""The inputs every trajectory solver takes, checked and prepared once for all of them.

Waypoints, segment durations, the derivative order and prescribed end derivatives come from
users and files; each problem is one :class:`~uavnav.errors.TrajectoryError` that names the
argument (and the first bad entry). :func:`merge_close_waypoints` removes near-duplicate
waypoints, which would make a segment of zero length, before anything is solved.
"""

from __future__ import annotations

import numpy as np

from uavnav.errors import TrajectoryError

#: Orders accepted by :func:`~uavnav.trajectory.min_derivative.minimum_derivative` (2
#: acceleration, 3 jerk, 4 snap, 5 crackle, 6).
ORDERS = (2, 3, 4, 5, 6)

#: Consecutive waypoints closer than this (metres) are merged into one by default.
MERGE_TOL = 1e-6


def as_waypoints(waypoints: object, name: str = "waypoints") -> np.ndarray:
    """(N, dim) finite floats, N ≥ 2 (a 1-D array is N points of one axis)."""
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be an (N, dim) array of numbers: {exc}") from None
    if w.ndim == 1:
        w = w[:, None]
    if w.ndim != 2 or w.shape[1] < 1:
        raise TrajectoryError(f"{name} must be an (N, dim) array, got shape {w.shape}")
    if w.shape[0] < 2:
        raise TrajectoryError(f"{name} needs at least 2 points, got {w.shape[0]}")
    bad = np.flatnonzero(~np.all(np.isfinite(w), axis=1))
    if bad.size:
        raise TrajectoryError(f"{name}[{bad[0]}] = {w[bad[0]].tolist()} is not finite")
    return w


def as_durations(durations: object, n_segments: int, name: str = "durations") -> np.ndarray:
    """(n_segments,) positive, finite seconds: one per segment between the waypoints."""
    try:
        d = np.asarray(durations, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be an array of seconds: {exc}") from None
    if d.shape[0] != n_segments:
        raise TrajectoryError(
            f"{name} has {d.shape[0]} entries but the {n_segments + 1} waypoints make "
            f"{n_segments} segments; need one duration per segment"
        )
    check_positive_durations(d, name)
    return d


def check_positive_durations(durations: np.ndarray, name: str = "durations") -> None:
    """Refuse the first duration that is not a positive, finite number of seconds: a segment
    of no time cannot be solved or evaluated."""
    bad = np.flatnonzero(~np.isfinite(durations) | (durations <= 0))
    if bad.size:
        raise TrajectoryError(
            f"{name}[{bad[0]}] = {durations[bad[0]]} must be positive and finite (seconds)"
        )


def as_order(order: object) -> int:
    """The derivative order r as an int, one of :data:`ORDERS`."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in ORDERS:
        raise TrajectoryError(f"order must be one of {list(ORDERS)}, got {order!r}")
    return int(order)


def as_boundary(value: object, r: int, dim: int, name: str) -> np.ndarray:
    """(r−1, dim) derivatives 1..r−1 at one end; rows not given are zero (rest)."""
    out = np.zeros((r - 1, dim))
    if value is None:
        return out
    v = np.asarray(value, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != dim or not 1 <= v.shape[0] <= r - 1:
        raise TrajectoryError(
            f"{name} must be (k, {dim}) with 1 ≤ k ≤ {r - 1}: row i is derivative i+1 "
            f"(velocity, acceleration, …), got shape {v.shape}"
        )
    if not np.all(np.isfinite(v)):
        raise TrajectoryError(f"{name} must be finite, got {v.tolist()}")
    out[: v.shape[0]] = v
    return out


def merge_close_waypoints(
    waypoints: np.ndarray, durations: np.ndarray, tol: float = MERGE_TOL
) -> tuple[np.ndarray, np.ndarray]:
    """Drop waypoints within ``tol`` (metres) of the last kept one; keep the total time.

    A removed segment's time is added to the next kept segment (to the last one at the end), and
    the final waypoint replaces the one it merges into, so start, goal and duration are exact.
    """
    w = np.asarray(waypoints, dtype=float)
    d = np.asarray(durations, dtype=float)
    steps = np.linalg.norm(np.diff(w, axis=0), axis=1)
    if np.all(steps > tol):
        return w, d
    kept = [0]
    new_durations: list[float] = []
    pending = 0.0
    for i in range(1, w.shape[0]):
        pending += d[i - 1]
        if np.linalg.norm(w[i] - w[kept[-1]]) > tol:
            kept.append(i)
            new_durations.append(pending)
            pending = 0.0
    if len(kept) < 2:
        raise TrajectoryError(
            f"all {w.shape[0]} waypoints lie within {tol} m of waypoint 0 {w[0].tolist()}; "
            "a trajectory needs two distinct points"
        )
    if kept[-1] != w.shape[0] - 1:
        kept[-1] = w.shape[0] - 1
        new_durations[-1] += pending
    return w[kept], np.asarray(new_durations)
