"""uavnav's banded minimum-snap solve beside RotorPy's ``MinSnap`` (cvxopt QP) on one problem.

RotorPy allocates its own segment times (length / v_avg) and drops waypoints closer than 0.1 m,
so the waypoints here are spaced farther apart and uavnav is given RotorPy's own ``delta_t``.
RotorPy's per-axis midpoint speed bound ``v_max`` is set far above any speed reached, so its QP
has the same minimiser as the unconstrained problem. Both snap costs are computed by
``PiecewisePolynomial.snap_cost`` from each solver's coefficients.

Run: ``.venv/bin/python bench/minsnap.py`` (needs the ``bench`` extra: rotorpy==3.0.0).
"""

from __future__ import annotations

import argparse
import functools
import time

import numpy as np

from uavnav.trajectory.min_derivative import minimum_snap
from uavnav.trajectory.polynomial import PiecewisePolynomial

try:
    from rotorpy.trajectories import minsnap as rotorpy_minsnap
except ImportError as exc:  # pragma: no cover - the peer is an optional extra
    raise SystemExit(f"rotorpy is not installed ({exc}); pip install rotorpy==3.0.0") from exc


def waypoints(n: int, seed: int) -> np.ndarray:
    """A random walk with steps of 0.5–2 m (well above RotorPy's 0.1 m merge distance)."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(n - 1, 3))
    steps *= rng.uniform(0.5, 2.0, (n - 1, 1)) / np.linalg.norm(steps, axis=1, keepdims=True)
    return np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)]) + np.array([0, 0, 5.0])


def best_of(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def rotorpy_position_qp(points: np.ndarray, delta_t: np.ndarray):
    """RotorPy's own position solve (its constraint builder, cost and cvxopt QP) without yaw."""
    m = len(delta_t)
    p = rotorpy_minsnap.block_diag(*[rotorpy_minsnap.H_fun(delta_t[i], k=7) for i in range(m)])
    q = np.zeros((8 * m, 1))
    out = []
    for axis in range(3):
        a, b, g, h = rotorpy_minsnap.get_1d_constraints(points[:, axis], delta_t, m, k=7, vmax=1e9)
        out.append(rotorpy_minsnap.cvxopt_solve_qp(p, q=q, G=g, h=h, A=a, b=b))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 50, 100, 200])
    parser.add_argument("--repeats", type=int, default=20, help="uavnav repeats (best of)")
    parser.add_argument("--peer-repeats", type=int, default=3, help="RotorPy repeats (best of)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(
        f"{'N':>5} {'uavnav ms':>10} {'rotorpy ms':>11} {'ratio':>8} {'pos-QP ms':>10} "
        f"{'ratio':>8} {'snap uavnav':>14} {'snap rotorpy':>14} {'rel diff':>9}"
    )
    for n in args.sizes:
        pts = waypoints(n, args.seed + n)
        peer_time, peer = best_of(
            functools.partial(rotorpy_minsnap.MinSnap, pts, v_max=1e9, v_avg=1.0, verbose=False),
            args.peer_repeats,
        )
        durations = np.asarray(peer.delta_t, dtype=float)
        assert len(peer.points) == n, "RotorPy merged waypoints; the problems would differ"
        qp_time, _ = best_of(
            functools.partial(rotorpy_position_qp, peer.points, durations), args.peer_repeats
        )
        ours_time, ours = best_of(functools.partial(minimum_snap, pts, durations), args.repeats)
        peer_poly = PiecewisePolynomial(np.flip(peer.x_poly, axis=2).transpose(0, 2, 1), durations)
        ours_cost, peer_cost = ours.snap_cost(), peer_poly.snap_cost()
        rel = abs(peer_cost - ours_cost) / ours_cost
        print(
            f"{n:>5} {ours_time * 1e3:>10.3f} {peer_time * 1e3:>11.1f} "
            f"{peer_time / ours_time:>7.0f}× {qp_time * 1e3:>10.1f} {qp_time / ours_time:>7.0f}× "
            f"{ours_cost:>14.8g} {peer_cost:>14.8g} {rel:>9.1e}"
        )
    print(
        "rotorpy ms: MinSnap constructor (x, y, z and yaw QPs); pos-QP ms: its x, y, z QPs only. "
        "rel diff: |J_rotorpy − J_uavnav| / J_uavnav (RotorPy's QP is an interior-point solve "
        "to cvxopt's default tolerances)."
    )


if __name__ == "__main__":
    main()
