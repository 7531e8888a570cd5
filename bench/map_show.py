"""Time a whole ``uavnav map show`` process on a generated office map at OctoMap size.

The map: 487×187×39 cells at 0.08 m (3.55 M cells, the size of a real OctoMap of an office
floor) with full-height walls, a corridor, doors, desks, cabinets and scattered single voxels (0.5 %
sensor noise), about 10 % occupied; built here, no download. Reported per map: the wall clock
of the child process (Python start-up and imports included), its peak resident memory and the
PNG's size; and the HTML viewer's size for the same map. ``--old`` also times the drawing as it
was (matplotlib's ``ax.voxels``, every cube) on a smaller map of the same kind, in the same run.

    python bench/map_show.py [--shape R,C,A] [--old R,C,A] [--repeat K]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uavnav.maps import GridMap

TARGET_S = 20.0
SHAPE = (487, 187, 39)
CELL_M = 0.08


def office_map(shape: tuple[int, int, int] = SHAPE, seed: int = 0) -> GridMap:
    """Walls 2 cells thick with door gaps, a corridor along x, furniture and 0.5 % noise voxels."""
    rng = np.random.default_rng(seed)
    R, C, A = shape
    occ = np.zeros(shape, dtype=bool)
    occ[:2], occ[-2:], occ[:, :2], occ[:, -2:] = True, True, True, True  # outer walls
    corridor = (int(0.45 * C), int(0.58 * C))
    for y in corridor:  # the corridor's walls, a door into every room
        occ[:, y : y + 2] = True
    door_h = min(A, int(0.68 * A))
    for x in range(60, R - 10, 60):  # room walls across the corridor
        occ[x : x + 2, :, :] = True
        occ[x : x + 2, corridor[0] : corridor[1] + 2] = False
    for x0 in range(0, R - 20, 60):
        for y in corridor:
            d = x0 + 20
            occ[d : d + 12, y : y + 2, :door_h] = False  # a door 0.96 m wide
        for y0, y1 in ((2, corridor[0]), (corridor[1] + 2, C - 2)):
            for _ in range(6):  # desks 1.2 × 0.8 × 0.72 m and cabinets 0.5 × 1 × 2 m
                w, d, h = (15, 10, 9) if rng.random() < 0.7 else (6, 12, 25)
                x = rng.integers(x0 + 3, max(x0 + 4, x0 + 57 - w))
                y = rng.integers(y0 + 1, max(y0 + 2, y1 - d - 1))
                occ[x : x + w, y : y + d, : min(h, A)] = True
    noise = rng.random(shape) < 0.005
    occ |= noise
    start, goal = (int(0.1 * R), corridor[0] + 6, A // 2), (R - 10, corridor[0] + 6, A // 2)
    occ[start] = occ[goal] = False
    return GridMap(occ, start=start, goal=goal, cell_size=(CELL_M,) * 3, name="office")


def draw_old(grid: GridMap, out: Path, elev: float = 28.0, azim: float = -58.0) -> Path:
    """The drawing as it was before the face budget: ``ax.voxels`` over every cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    A = grid.shape[2]
    fig = plt.figure(figsize=(7.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    colours = plt.get_cmap("Greys")(0.35 + 0.5 * (np.arange(A) / max(A - 1, 1)))
    face = np.empty((*grid.shape, 4))
    face[...] = colours[None, None, :, :]
    face[..., 3] = 0.35
    ax.voxels(grid.occupancy, facecolors=face, edgecolor=(0.2, 0.2, 0.2, 0.25), linewidth=0.3)
    ax.set_box_aspect(grid.shape)
    ax.view_init(elev=elev, azim=azim)
    fig.savefig(out, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return Path(out)


def run_child(command: list[str]) -> tuple[float, float]:
    """Wall seconds and peak resident memory (MB) of one child process."""
    t0 = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - t0
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode:
        raise SystemExit(f"{command} failed with exit code {child.returncode}")
    return wall, usage.ru_maxrss / 1024  # kB on Linux


#: The child that runs ``uavnav map show`` with the old drawing in place of the new.
OLD_MAIN = (
    f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import map_show; "
    "import uavnav.report.map_figure as figure; figure.draw_map = map_show.draw_old; "
    "from uavnav.cli import main; main()"
)


def map_show(npz: Path, png: Path, main: str = "from uavnav.cli import main; main()") -> list[str]:
    """The whole ``uavnav map show`` process, Python start-up and imports included."""
    return [sys.executable, "-c", main, "map", "show", str(npz), "--out", str(png), "--force"]


def viewer_sizes(grid: GridMap, folder: Path) -> dict[str, tuple[float, float]]:
    """Seconds to write and MB of the HTML viewer of ``grid`` (no learners): as now, and as it
    was (every unit face, float64 vertices, int64 triangles)."""
    import plotly.graph_objects as go

    from uavnav.report.run_data import RunData
    from uavnav.report.viewer import write_viewer
    from uavnav.report.voxels import quad_mesh, unit_faces

    run = RunData(folder, grid, {}, {}, "", {}, {})
    sizes = {}
    t0 = time.perf_counter()
    new = write_viewer(run, folder / "new.html")
    sizes["new"] = (time.perf_counter() - t0, new.stat().st_size / 1e6)
    t0 = time.perf_counter()
    cells, tri = quad_mesh(unit_faces(grid.occupancy)[0])
    v = np.asarray(grid.origin) + cells * np.asarray(grid.cell_size)
    mesh = go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=tri[:, 0], j=tri[:, 1], k=tri[:, 2])
    go.Figure(mesh).write_html(folder / "old.html", include_plotlyjs=True, full_html=True)
    sizes["old"] = (time.perf_counter() - t0, (folder / "old.html").stat().st_size / 1e6)
    return sizes


def _shape(text: str) -> tuple[int, int, int]:
    r, c, a = (int(x) for x in text.split(","))
    return r, c, a


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shape", type=_shape, default=SHAPE)
    parser.add_argument("--old", type=_shape, default=(24, 18, 39), help="map the old drawing gets")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        small, big = office_map(args.old), office_map(args.shape)
        small_npz, big_npz = small.save(folder / "small.npz"), big.save(folder / "big.npz")
        startup = run_child([sys.executable, "-c", "from uavnav.cli import main; main()", "--help"])
        old = run_child(map_show(small_npz, folder / "o.png", OLD_MAIN))
        small_runs = [run_child(map_show(small_npz, folder / "s.png")) for _ in range(args.repeat)]
        new_small = min(small_runs)
        runs = [run_child(map_show(big_npz, folder / "b.png")) for _ in range(args.repeat)]
        png_mb = (folder / "b.png").stat().st_size / 1e6
        sizes = viewer_sizes(big, folder)
    for grid in (small, big):
        print(f"map {'×'.join(map(str, grid.shape))} at {CELL_M} m: {grid.n_cells:,} cells, "
              f"{int(grid.occupancy.sum()):,} obstacles ({100 * grid.density:.1f} %)")  # fmt: skip
    print(f"Python start-up and imports (uavnav --help): {startup[0]:.1f} s")
    print(f"small map, map show as it was (ax.voxels; once): {old[0]:.1f} s, peak {old[1]:.0f} MB")
    print(f"small map, uavnav map show (best of {args.repeat}): {new_small[0]:.1f} s, "
          f"peak {new_small[1]:.0f} MB; {old[0] / new_small[0]:.0f}× faster")  # fmt: skip
    best = min(runs)
    print(f"big map, uavnav map show: best {best[0]:.1f} s, median "
          f"{np.median([r[0] for r in runs]):.1f} s, peak {max(r[1] for r in runs):.0f} MB, "
          f"PNG {png_mb:.2f} MB")  # fmt: skip
    print(f"target < {TARGET_S:g} s: {'met' if best[0] < TARGET_S else 'MISSED'}")
    for name, (seconds, mb) in sizes.items():
        print(f"big map, HTML viewer ({name}): {mb:.1f} MB written in {seconds:.1f} s")


if __name__ == "__main__":
    main()
