"""A reference re-solved from a moving state: the new piece starts in the old one's state."""

from __future__ import annotations

import numpy as np
import pytest

from uavnav.errors import TrajectoryError
from uavnav.trajectory.min_snap import MinSnapTrajectory
from uavnav.trajectory.stitched import StitchedReference


def test_a_piece_solved_from_a_moving_state_starts_in_that_state() -> None:
    moving = np.array([[0.7, -0.2, 0.1], [0.3, 0.4, 0.0], [-1.0, 0.5, 0.2]])
    piece = MinSnapTrajectory.through(
        np.array([[0.0, 0, 1], [2.0, 1, 1], [3.0, 3, 1]]),
        np.array([2.0, 2.5]),
        start_derivatives=moving,
    )
    f = piece.flat(0.0)
    got = np.stack([f.velocity, f.acceleration, f.jerk])
    np.testing.assert_allclose(got, moving, atol=1e-9)
    end = piece.flat(piece.duration)
    np.testing.assert_allclose(np.stack([end.velocity, end.acceleration, end.jerk]), 0, atol=1e-9)


def test_the_stitched_reference_is_continuous_to_jerk_at_every_replan() -> None:
    first = MinSnapTrajectory.through(np.array([[0.0, 0, 1], [4.0, 0, 1]]), np.array([4.0]))
    ref = StitchedReference.of(first)
    for t, goal in ((1.3, [3.0, 2.0, 1.0]), (2.9, [1.0, 3.0, 1.5])):
        state = ref.state(t)
        piece = MinSnapTrajectory.through(
            np.stack([state[0], goal]), np.array([3.0]), start_derivatives=state[1:]
        )
        ref = ref.then(t, piece)
        after = ref.state(t)  # the new piece is in charge from t on
        np.testing.assert_allclose(after, state, atol=1e-9)
        assert np.abs(state[1]).max() > 0.1  # it was moving: the test is not about rest
    times = np.array([0.5, 1.3 - 1e-7, 1.3 + 1e-7, 5.0])
    pos = ref.flat(times).position
    assert np.linalg.norm(pos[1] - pos[2]) < 1e-6
    assert ref.duration == pytest.approx(2.9 + 3.0)
    np.testing.assert_allclose(ref.flat(ref.duration + 1).position, [1.0, 3.0, 1.5], atol=1e-9)


def test_pieces_cannot_take_over_in_the_past() -> None:
    first = MinSnapTrajectory.through(np.array([[0.0, 0, 1], [4.0, 0, 1]]), np.array([4.0]))
    ref = StitchedReference.of(first).then(2.0, first)
    with pytest.raises(TrajectoryError):
        ref.then(1.0, first)
