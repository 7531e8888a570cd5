"""Obstacle surfaces at any size: merged faces cover exactly the exposed unit faces, coarser cells
never hide an obstacle, and a big map's pictures and viewer stay within their budgets."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from uavnav.maps import GridMap
from uavnav.report.level_of_detail import max_pool, obstacle_surface
from uavnav.report.map_figure import draw_map
from uavnav.report.run_data import RunData
from uavnav.report.viewer import VIEWER_FACES, build_viewer, write_viewer
from uavnav.report.voxels import count_exposed, merged_faces, quad_mesh, unit_faces

GRIDS = [
    (shape, density, seed)
    for seed, (shape, density) in enumerate(
        [((1, 1, 1), 1.0), ((4, 5, 3), 0.3), ((7, 3, 6), 0.6), ((6, 6, 6), 0.1), ((9, 8, 2), 0.5)]
        * 4
    )
]


def _occupancy(shape, density, seed) -> np.ndarray:
    return np.random.default_rng(seed).random(shape) < density


def _brute_force_faces(occ: np.ndarray) -> set[tuple[int, int, int, int, int]]:
    """(axis, side, r, c, a) for every occupied cell's face whose neighbour is free or outside."""
    faces = set()
    for cell in zip(*np.nonzero(occ), strict=True):
        for axis, side in itertools.product(range(3), (1, -1)):
            n = list(cell)
            n[axis] += side
            inside = all(0 <= n[i] < occ.shape[i] for i in range(3))
            if not inside or not occ[tuple(n)]:
                faces.add((axis, side, *map(int, cell)))
    return faces


def _unit_faces_of(corners: np.ndarray, normal_axis: np.ndarray) -> list[tuple]:
    """The unit faces each rectangle covers, as (axis, side, cell of the obstacle), the side read
    from the winding (outward normal)."""
    covered = []
    for quad, axis in zip(corners, normal_axis, strict=True):
        normal = np.cross(quad[1] - quad[0], quad[2] - quad[1])
        side = int(np.sign(normal[axis]))
        lo, hi = quad.min(axis=0), quad.max(axis=0)
        assert lo[axis] == hi[axis]  # flat, normal to its axis
        ranges = [range(lo[i], hi[i]) if i != axis else [lo[i] - (side == 1)] for i in range(3)]
        covered += [(int(axis), side, *map(int, cell)) for cell in itertools.product(*ranges)]
    return covered


@pytest.mark.parametrize(("shape", "density", "seed"), GRIDS)
def test_merged_faces_cover_each_exposed_face_exactly_once(shape, density, seed):
    occ = _occupancy(shape, density, seed)
    expected = _brute_force_faces(occ)
    for corners, axes in (unit_faces(occ), merged_faces(occ)):
        covered = _unit_faces_of(corners, axes)
        assert len(covered) == len(set(covered))  # no face twice
        assert set(covered) == expected
    assert count_exposed(occ) == len(expected)
    assert len(merged_faces(occ)[0]) <= len(expected)


def test_a_wall_merges_into_one_rectangle_per_side():
    occ = np.zeros((10, 12, 8), dtype=bool)
    occ[4, :, :] = True  # a wall across the whole grid, touching four borders
    corners, _ = merged_faces(occ)
    assert len(corners) == 6
    assert len(unit_faces(occ)[0]) == 2 * 12 * 8 + 2 * 8 + 2 * 12


@pytest.mark.parametrize("k", [2, 3, 4])
@pytest.mark.parametrize(("shape", "density", "seed"), GRIDS[:10])
def test_a_coarse_cell_is_an_obstacle_iff_one_of_its_cells_is(shape, density, seed, k):
    occ = _occupancy(shape, density, seed)
    coarse = max_pool(occ, k)
    assert coarse.shape == tuple(-(-n // k) for n in shape)
    for block in itertools.product(*(range(n) for n in coarse.shape)):
        cells = occ[tuple(slice(b * k, (b + 1) * k) for b in block)]
        assert coarse[block] == cells.any()


def _grid(occ: np.ndarray) -> GridMap:
    occ = occ.copy()
    occ[0, 0, 0] = occ[-1, -1, -1] = False
    return GridMap(occ, start=(0, 0, 0), goal=tuple(n - 1 for n in occ.shape), cell_size=0.25)


def test_the_surface_merges_then_coarsens_to_meet_the_budget():
    grid = _grid(_occupancy((30, 20, 10), 0.08, 0))
    faces = count_exposed(grid.occupancy)
    full = obstacle_surface(grid, faces)
    assert (full.coarsening, full.merged, full.note()) == (1, False, "")
    assert len(full.corners) == faces
    merged = obstacle_surface(grid, faces - 1)
    assert merged.merged and merged.coarsening == 1
    small = obstacle_surface(grid, 300)
    assert small.coarsening > 1 and len(small.corners) <= 300
    assert small.note() == f"drawn at {small.coarsening}× coarser cells"
    assert small.corners.min() >= 0 and (small.corners.max(axis=(0, 1)) <= grid.shape).all()
    # coarse faces lie on block edges (or the grid's far edge), in metres within the grid
    on_edge = (small.corners % small.coarsening == 0) | (small.corners == np.array(grid.shape))
    assert on_edge.all()
    assert small.metric(grid).max() <= 30 * 0.25


def test_the_mesh_of_quads_gives_back_the_quads():
    corners, _ = merged_faces(_occupancy((6, 5, 4), 0.4, 3))
    vertices, triangles = quad_mesh(corners)
    assert len(np.unique(vertices, axis=0)) == len(vertices)
    assert len(triangles) == 2 * len(corners)
    first = vertices[triangles[: len(corners)]]  # corners 0, 1, 2 of each quad
    second = vertices[triangles[len(corners) :]]  # corners 0, 2, 3
    assert np.array_equal(first, corners[:, :3]) and np.array_equal(second[:, 2], corners[:, 3])


def test_the_viewer_of_a_big_map_stays_within_its_face_budget(tmp_path: Path):
    grid = _grid(_occupancy((200, 150, 40), 0.05, 1))  # 1.2 M cells, ~330 k exposed faces
    assert count_exposed(grid.occupancy) > VIEWER_FACES
    run = RunData(tmp_path, grid, {}, {}, "", {}, {})
    mesh = build_viewer(run).data[0]
    assert len(mesh.i) <= 2 * VIEWER_FACES and "coarser cells" in mesh.name
    size = write_viewer(run, tmp_path / "viewer.html").stat().st_size
    assert size < 40e6  # plotly.js (~5 MB) and ~100 bytes per face at most


def test_a_big_map_is_drawn_with_a_view_from_above(tmp_path: Path):
    grid = _grid(_occupancy((40, 30, 10), 0.1, 2))
    out = draw_map(grid, tmp_path / "map.png", max_faces=500)
    from PIL import Image

    width, height = Image.open(out).size
    assert height > width  # the height map below the 3D view
