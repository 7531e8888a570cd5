"""Observation encodings, checked on hand-worked cells."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from uavnav.errors import ConfigError
from uavnav.maps.grid import GridMap
from uavnav.mdp.core import env_params
from uavnav.mdp.observations import ObservationConfig, observe


def _grid(occupied: tuple[tuple[int, int, int], ...] = ()) -> GridMap:
    occ = np.zeros((5, 4, 3), dtype=bool)
    for cell in occupied:
        occ[cell] = True
    return GridMap(occ, start=(0, 0, 0), goal=(4, 3, 2))


def _observe(grid: GridMap, cell: tuple[int, int, int], **cfg: object) -> np.ndarray:
    return np.asarray(
        observe(env_params(grid), jnp.asarray(cell, jnp.int32), ObservationConfig(**cfg))
    )


@pytest.mark.parametrize(
    ("cell", "expected"),
    [
        ((0, 0, 0), [-1.0, -1.0, -1.0]),
        ((4, 3, 2), [1.0, 1.0, 1.0]),
        ((4, 0, 2), [1.0, -1.0, 1.0]),
        # 2·2/4 − 1 = 0, 2·1/3 − 1 = −1/3, 2·1/2 − 1 = 0
        ((2, 1, 1), [0.0, -1.0 / 3.0, 0.0]),
    ],
)
def test_coords_map_corners_to_plus_minus_one(cell, expected) -> None:
    obs = _observe(_grid(), cell, kind="coords")
    assert obs.dtype == np.float32 and obs.shape == (3,)
    np.testing.assert_allclose(obs, expected, atol=1e-7)


@pytest.mark.parametrize(
    ("cell", "index"), [((0, 0, 0), 0), ((0, 0, 1), 1), ((2, 1, 1), 28), ((4, 3, 2), 59)]
)
def test_onehot_index_is_row_major(cell, index) -> None:
    # (r·C + c)·A + a on a 5×4×3 grid: (2·4 + 1)·3 + 1 = 28, last cell 59.
    obs = _observe(_grid(), cell, kind="onehot")
    assert obs.shape == (60,) and obs.sum() == 1.0
    assert int(np.argmax(obs)) == index
    assert ObservationConfig(kind="onehot").size((5, 4, 3)) == 60


def test_patch_at_corner_counts_off_grid_as_occupied() -> None:
    grid = _grid(occupied=((1, 0, 1),))
    obs = _observe(grid, (0, 0, 0), kind="patch", patch_radius=1)
    assert obs.shape == (27 + 3,) == (ObservationConfig("patch", 1).size(grid.shape),)
    patch = obs[:27].reshape(3, 3, 3)
    # Patch index (i, j, k) is the cell (i − 1, j − 1, k − 1): on the grid only when i, j, k ≥ 1.
    expected = np.ones((3, 3, 3))
    expected[1:, 1:, 1:] = 0.0
    expected[2, 1, 2] = 1.0  # the obstacle at (1, 0, 1)
    np.testing.assert_array_equal(patch, expected)
    assert patch.sum() == 19 + 1
    # Goal vector (4, 3, 2) − (0, 0, 0) over the largest side 5.
    np.testing.assert_allclose(obs[27:], [0.8, 0.6, 0.4], rtol=1e-6)


def test_patch_inside_the_grid_sees_obstacles_and_a_negative_goal_vector() -> None:
    grid = _grid(occupied=((3, 2, 1), (1, 1, 0)))
    grid = grid.replace(goal=(0, 0, 0), start=(4, 3, 2))
    obs = _observe(grid, (2, 1, 1), kind="patch", patch_radius=1)
    patch = obs[:27].reshape(3, 3, 3)
    expected = np.zeros((3, 3, 3))
    expected[2, 2, 1] = 1.0  # (3, 2, 1) = (2, 1, 1) + (1, 1, 0)
    expected[0, 1, 0] = 1.0  # (1, 1, 0) = (2, 1, 1) + (−1, 0, −1)
    np.testing.assert_array_equal(patch, expected)
    np.testing.assert_allclose(obs[27:], [-0.4, -0.2, -0.2], rtol=1e-6)


@pytest.mark.parametrize(
    ("fields", "name"),
    [({"kind": "pixels"}, "observation.kind"), ({"patch_radius": 0}, "patch_radius")],
)
def test_bad_observation_config_raises(fields, name) -> None:
    with pytest.raises(ConfigError, match=name):
        ObservationConfig(**fields)
