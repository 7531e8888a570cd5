"""Time a whole ``uavnav map convert`` process on a generated 1M-point cloud (issue 13's target).

The cloud: 1,000,000 points on the surfaces of random boxes and a ground plane in a 40×40×10 m
box, written as a binary PLY; converted at 0.2 m (a 200×200×50 grid), inflated by 0.2 m. The time
is the wall clock of the child process, Python start-up and imports included. Target: < 10 s.

    python bench/map_convert.py [--points N] [--repeat K]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_S = 10.0
BOX_M = (40.0, 40.0, 10.0)


def make_cloud(n: int, seed: int = 0) -> np.ndarray:
    """``n`` points: a third on the ground, the rest on the faces of 30 random buildings."""
    rng = np.random.default_rng(seed)
    ground = rng.random((n // 3, 3)) * [BOX_M[0], BOX_M[1], 0.0]
    lo = rng.random((30, 3)) * [BOX_M[0] - 4, BOX_M[1] - 4, 0.0]
    size = rng.uniform([1, 1, 2], [4, 4, BOX_M[2]], (30, 3))
    rest = n - len(ground)
    box = rng.integers(0, 30, rest)
    unit = rng.random((rest, 3))
    face = rng.integers(0, 6, rest)  # pin one coordinate to a face of the box
    axis, side = face // 2, (face % 2).astype(float)
    unit[np.arange(rest), axis] = side
    walls = lo[box] + unit * size[box]
    return np.concatenate([ground, walls])


def write_ply(points: np.ndarray, path: Path) -> None:
    header = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n"
    )
    path.write_bytes(header.encode() + points.astype("<f4").tobytes())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cloud = Path(tmp) / "cloud.ply"
        write_ply(make_cloud(args.points), cloud)
        command = [
            sys.executable, "-c", "from uavnav.cli import main; main()",
            "map", "convert", str(cloud), "--out", str(Path(tmp) / "cloud.npz"), "--force",
            "--cell-size", "0.2", "--bounds", "0,0,0,40,40,10", "--inflate", "0.2",
            "--start-m", "0.1,0.1,9.9", "--goal-m", "39.9,39.9,9.9",
        ]  # fmt: skip
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
        startup = time.perf_counter()
        subprocess.run([*command[:3], "--help"], check=True, capture_output=True)
        startup = time.perf_counter() - startup
    best = min(times)
    print(f"points: {args.points:,}; grid 200x200x50 at 0.2 m; runs: {args.repeat}")
    print(f"uavnav map convert: best {best:.2f} s, median {np.median(times):.2f} s")
    print(f"of which Python start-up and imports (uavnav --help): {startup:.2f} s")
    print(f"target < {TARGET_S:g} s: {'met' if best < TARGET_S else 'MISSED'}")


if __name__ == "__main__":
    main()
