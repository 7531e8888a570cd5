"""The sparse move graph: its edges are exactly the moves with line of sight."""

import numpy as np
import pytest

from uavnav.plan.grid_graph import (
    ALL_MOVES,
    FACE_MOVES,
    allowed_moves,
    fewest_moves_from,
    move_graph,
    shortest_path,
)
from uavnav.plan.line_of_sight import LineOfSight


def test_edges_are_the_visible_neighbour_moves():
    rng = np.random.default_rng(0)
    occ = rng.random((7, 6, 5)) < 0.3
    los = LineOfSight(occ)
    allowed = allowed_moves(occ, ALL_MOVES)
    cells = np.argwhere(np.ones(occ.shape, dtype=bool))  # C order, as the graph's nodes
    for k, move in enumerate(ALL_MOVES):
        expected = los.is_free(cells) & los.visible_cells(cells, cells + move)
        assert np.array_equal(allowed[:, k], expected), move
    face = [int(np.flatnonzero((m == ALL_MOVES).all(axis=1))[0]) for m in FACE_MOVES]
    assert np.array_equal(allowed[:, face], allowed_moves(occ, FACE_MOVES))


def test_diagonal_past_an_edge_obstacle_is_not_an_edge():
    occ = np.zeros((2, 2, 1), dtype=bool)
    occ[1, 0, 0] = True
    allowed = allowed_moves(occ, ALL_MOVES)
    k = int(np.flatnonzero((ALL_MOVES == [1, 1, 0]).all(axis=1))[0])
    assert not allowed[0, k]  # (0,0,0) → (1,1,0) touches the obstacle's edge


def test_shortest_path_in_open_space_hand_worked():
    occ = np.zeros((5, 5, 5), dtype=bool)
    graph = move_graph(allowed_moves(occ, ALL_MOVES), ALL_MOVES, occ.shape)
    path = shortest_path(graph, occ.shape, (0, 0, 0), (3, 2, 1))
    # One corner diagonal, one edge diagonal, one face move: √3 + √2 + 1.
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert length == pytest.approx(np.sqrt(3) + np.sqrt(2) + 1)
    assert len(path) == 4


def test_unreachable_gives_none():
    occ = np.zeros((3, 3, 3), dtype=bool)
    occ[1] = True
    graph = move_graph(allowed_moves(occ, FACE_MOVES), FACE_MOVES, occ.shape)
    steps = fewest_moves_from(graph, occ.shape, (0, 0, 0))
    assert steps[2, 2, 2] == -1 and steps[0, 2, 2] == 4 and np.all(steps[1] == -1)
    graph = move_graph(allowed_moves(occ, ALL_MOVES), ALL_MOVES, occ.shape)
    assert shortest_path(graph, occ.shape, (0, 0, 0), (2, 2, 2)) is None
