"""Exact voxel traversal and line of sight, against hand-worked cases and brute force."""

import itertools

import numpy as np
import pytest
from plan_reference import entry_parameter, sampled_cells, touched_cells
from scipy import ndimage

from uavnav.errors import ConfigError, MapError, PathError
from uavnav.plan.line_of_sight import LineOfSight, inflate, line_of_sight, traversed_cells


def as_set(cells: np.ndarray) -> set[tuple[int, int, int]]:
    return {tuple(int(v) for v in c) for c in cells}


def test_axis_aligned_segment_visits_each_cell_once_in_order():
    cells = traversed_cells([0.5, 2.5, 1.5], [3.5, 2.5, 1.5])
    assert cells.tolist() == [[0, 2, 1], [1, 2, 1], [2, 2, 1], [3, 2, 1]]
    backwards = traversed_cells([3.5, 2.5, 1.5], [0.5, 2.5, 1.5])
    assert backwards.tolist() == cells[::-1].tolist()


def test_diagonal_through_an_edge_touches_all_four_cells():
    cells = traversed_cells([0.5, 0.5, 0.5], [1.5, 1.5, 0.5])
    assert cells[0].tolist() == [0, 0, 0] and cells[-1].tolist() == [1, 1, 0]
    assert as_set(cells) == {(0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0)}


def test_diagonal_through_a_corner_touches_all_eight_cells():
    cells = traversed_cells([0.5, 0.5, 0.5], [1.5, 1.5, 1.5])
    assert len(cells) == 8 and as_set(cells) == {
        (r, c, a) for r in (0, 1) for c in (0, 1) for a in (0, 1)
    }


def test_general_segment_hand_worked():
    # (0.5, 0.2) → (2.5, 1.7): crosses row 1 at col 0.575, col 1 at row 1.567, row 2 at col 1.325.
    cells = traversed_cells([0.5, 0.2, 0.5], [2.5, 1.7, 0.5])
    assert cells.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0]]


def test_segment_along_a_face_touches_both_sides():
    cells = traversed_cells([0.5, 1.0, 0.5], [1.5, 1.0, 0.5])
    assert as_set(cells) == {(0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0)}


def test_single_point_is_its_cell():
    assert traversed_cells([2.5, 1.5, 0.5], [2.5, 1.5, 0.5]).tolist() == [[2, 1, 0]]


@pytest.mark.parametrize("seed", range(4))
def test_traversal_equals_slab_test_and_contains_dense_samples(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        if rng.random() < 0.5:  # cell centres with integer offsets: plenty of exact ties
            p0 = rng.integers(0, 6, 3) + 0.5
            p1 = rng.integers(0, 6, 3) + 0.5
        else:
            p0, p1 = rng.uniform(0, 6, 3), rng.uniform(0, 6, 3)
        cells = traversed_cells(p0, p1)
        assert len(as_set(cells)) == len(cells)  # no repeats
        assert as_set(cells) == touched_cells(p0, p1)
        assert sampled_cells(p0, p1) <= as_set(cells)


@pytest.mark.parametrize("seed", range(2))
def test_cells_come_in_the_order_the_segment_enters_them(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        p0, p1 = rng.integers(0, 8, 3) + 0.5, rng.uniform(0, 8, 3)
        entries = [entry_parameter(p0, p1, tuple(c)) for c in traversed_cells(p0, p1)]
        assert all(e is not None for e in entries)
        assert all(b >= a - 1e-9 for a, b in itertools.pairwise(entries))


def test_line_of_sight_hand_worked():
    occ = np.zeros((3, 3, 3), dtype=bool)
    occ[1, 0, 0] = True
    # Diagonal (0,0)→(1,1) passes the edge shared with the obstacle: blocked (conservative).
    assert not line_of_sight(occ, [0.5, 0.5, 0.5], [1.5, 1.5, 0.5])
    # Same diagonal one layer up does not touch it.
    assert line_of_sight(occ, [0.5, 0.5, 1.5], [1.5, 1.5, 1.5])
    assert line_of_sight(occ, [0.5, 0.5, 0.5], [0.5, 2.5, 0.5])
    assert not line_of_sight(occ, [0.5, 0.5, 0.5], [2.5, 0.5, 0.5])  # straight through it
    assert not line_of_sight(occ, [0.5, 0.5, 0.5], [0.5, 3.5, 0.5])  # leaves the grid
    assert not line_of_sight(occ, [0.5, 0.5, 0.5], [0.5, 0.5, -0.5])


def test_border_plane_counts_as_outside():
    occ = np.zeros((3, 3, 3), dtype=bool)
    assert line_of_sight(occ, [0.5, 0.5, 0.5], [2.5, 0.5, 0.5])
    assert not line_of_sight(occ, [0.0, 0.5, 0.5], [2.5, 0.5, 0.5])  # starts on the grid face


@pytest.mark.parametrize("seed", range(3))
def test_batched_walk_equals_traversed_cells(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((14, 11, 9)) < 0.15
    los = LineOfSight(occ)
    p0 = rng.integers(-1, 15, (300, 3)) + np.where(rng.random((300, 1)) < 0.5, 0.5, 0.0)
    p1 = rng.uniform(-1, 15, (300, 3))
    p1[:100] = np.floor(p1[:100]) + 0.5  # centre to centre: exact ties
    expected = []
    for a, b in zip(p0, p1, strict=True):
        cells = traversed_cells(a, b)
        inside = np.all((cells >= 0) & (cells < occ.shape), axis=1)
        expected.append(inside.all() and not occ[tuple(cells.T)].any())
    assert los.visible_many(p0, p1).tolist() == expected


def test_inflate_matches_brute_force_distance():
    rng = np.random.default_rng(5)
    occ = rng.random((8, 7, 6)) < 0.05
    grown = inflate(occ, 1.5)
    obstacles = np.argwhere(occ)
    for cell in np.ndindex(occ.shape):
        near = np.min(np.linalg.norm(obstacles - np.array(cell), axis=1)) <= 1.5
        assert grown[cell] == near
    assert np.array_equal(inflate(occ, 0.0), occ)
    assert np.array_equal(inflate(occ, 1.0), ndimage.binary_dilation(occ))  # 6 face neighbours


def test_clearance_blocks_segments_passing_close():
    occ = np.zeros((5, 5, 1), dtype=bool)
    occ[2, 2, 0] = True
    a, b = [0.5, 3.5, 0.5], [4.5, 3.5, 0.5]  # passes one cell beside the obstacle
    assert line_of_sight(occ, a, b, clearance=0.0)
    assert not line_of_sight(occ, a, b, clearance=1.0)
    assert line_of_sight(occ, [0.5, 4.5, 0.5], [4.5, 4.5, 0.5], clearance=1.9)
    assert not line_of_sight(occ, [0.5, 4.5, 0.5], [4.5, 4.5, 0.5], clearance=2.0)


def test_bad_input_names_what_was_expected():
    with pytest.raises(MapError, match="boolean"):
        LineOfSight(np.zeros((2, 2, 2), dtype=int))
    with pytest.raises(MapError, match="3D"):
        LineOfSight(np.zeros((2, 2), dtype=bool))
    with pytest.raises(ConfigError, match="clearance"):
        LineOfSight(np.zeros((2, 2, 2), dtype=bool), clearance=-1)
    with pytest.raises(PathError, match="p1"):
        traversed_cells([0, 0, 0], [1, 2])
    with pytest.raises(PathError, match="finite"):
        line_of_sight(np.zeros((2, 2, 2), dtype=bool), [0, 0, np.nan], [1, 1, 1])


def test_metric_clearance_of_a_segment_is_the_hand_worked_box_distance():
    from uavnav.plan.line_of_sight import line_of_sight_m, segment_clearance_m

    occ = np.zeros((6, 6, 6), dtype=bool)
    occ[2, 2, 2] = True  # with 0.5 m cells from origin (1, 0, 0): the box [2, 2.5]×[1, 1.5]²
    cell, origin = (0.5, 0.5, 0.5), (1.0, 0.0, 0.0)
    # passes the box's +x face 0.3 m away, parallel to y
    a, b = np.array([2.8, 0.6, 1.25]), np.array([2.8, 2.2, 1.25])
    args = (occ, cell, origin)
    assert segment_clearance_m(*args, a, b, boundary_is_obstacle=False) == pytest.approx(0.3)
    # diagonal x + y = 4.8 past the edge x = 2.5, y = 1.5 (x + y = 4): 0.8/√2 at t = ½
    c, d = np.array([3.3, 1.5, 1.25]), np.array([2.5, 2.3, 1.25])
    assert segment_clearance_m(*args, c, d, boundary_is_obstacle=False) == pytest.approx(
        0.4 * np.sqrt(2.0)
    )
    assert line_of_sight_m(*args, a, b, 0.29, boundary_is_obstacle=False)
    assert not line_of_sight_m(*args, a, b, 0.31, boundary_is_obstacle=False)
    # the grid's outside counts too: y from 0.6 is 0.6 m from the y = 0 wall, z 1.25 from the floor
    assert line_of_sight_m(*args, a, b, 0.29)
    through = np.array([1.5, 1.25, 1.25]), np.array([3.5, 1.25, 1.25])
    assert segment_clearance_m(*args, *through) == 0.0
    with pytest.raises(ConfigError, match="clearance_m"):
        line_of_sight_m(*args, a, b, -0.1)
