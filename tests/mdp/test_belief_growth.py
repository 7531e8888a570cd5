"""The belief's growth as a change list: hand-worked steps, the file with and without it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavnav.errors import RunFolderError
from uavnav.mdp.belief_growth import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    GrowthRecorder,
    belief_file,
    cell_states,
    read_belief,
    write_belief,
)


def _steps() -> list[tuple[np.ndarray, np.ndarray]]:
    """(known, believed occupied) of a 4-cell grid over three steps."""
    return [
        (np.array([1, 1, 0, 0], bool), np.array([0, 1, 0, 0], bool)),  # free, occ, ?, ?
        (np.array([1, 1, 1, 0], bool), np.array([0, 1, 0, 0], bool)),  # cell 2 seen free
        (np.array([1, 1, 1, 0], bool), np.array([0, 0, 1, 0], bool)),  # 1 → free, 2 → occ
    ]


def test_the_recorder_keeps_only_what_changed() -> None:
    recorder = GrowthRecorder(4)
    for t, (known, blocked) in enumerate(_steps()):
        recorder.see(t, known, blocked)
    growth = recorder.growth()
    assert growth.step.tolist() == [0, 0, 1, 2, 2]
    assert growth.cell.tolist() == [0, 1, 2, 1, 2]
    assert growth.state.tolist() == [FREE, OCCUPIED, FREE, FREE, OCCUPIED]
    assert growth.step.dtype == np.int32 and growth.state.dtype == np.int8
    assert growth.last_step == 2
    replayed = [states.copy() for states in growth.replay(4)]
    for t, (known, blocked) in enumerate(_steps()):
        assert replayed[t].tolist() == cell_states(known, blocked).tolist()
        assert growth.states_at(t, 4).tolist() == replayed[t].tolist()
    assert replayed[0].tolist() == [FREE, OCCUPIED, UNKNOWN, UNKNOWN]


def test_a_step_without_changes_still_counts() -> None:
    recorder = GrowthRecorder(4)
    known, blocked = _steps()[0]
    for t in range(3):
        recorder.see(t, known, blocked)
    growth = recorder.growth()
    assert growth.last_step == 2 and growth.step.tolist() == [0, 0]
    assert len(list(growth.replay(4))) == 3


def test_the_file_holds_the_changes_and_an_old_file_still_reads(tmp_path: Path) -> None:
    recorder = GrowthRecorder(4)
    for t, (known, blocked) in enumerate(_steps()):
        recorder.see(t, known, blocked)
    log_odds = np.array([-0.4, -0.4, 0.85, 0.0], np.float32).reshape(1, 2, 2)
    known = _steps()[-1][0].reshape(1, 2, 2)
    path = write_belief(belief_file(tmp_path, 3), log_odds, known, recorder.growth())
    assert path.name == "belief_seed3.npz"
    record = read_belief(path)
    assert record.shape == (1, 2, 2) and record.growth.step.tolist() == [0, 0, 1, 2, 2]
    with np.load(path) as data:  # the fields written before the growth are all still there
        assert {"log_odds", "known", "shape"} <= set(data.files)
    old = tmp_path / "old.npz"
    np.savez_compressed(old, log_odds=log_odds, known=known, shape=np.array([1, 2, 2]))
    record = read_belief(old)
    assert record.growth is None and record.known.tolist() == known.tolist()
    assert belief_file(tmp_path, 0, "dstar-lite").name == "dstar-lite_belief_seed0.npz"


def test_a_damaged_file_is_refused_by_name(tmp_path: Path) -> None:
    half = tmp_path / "half.npz"
    np.savez(half, log_odds=np.zeros((1, 1, 1)), known=np.zeros((1, 1, 1), bool), shape=[1, 1, 1])
    data = dict(np.load(half))
    np.savez(half, **data, change_step=np.zeros(1, np.int32))  # the other arrays lacking
    with pytest.raises(RunFolderError, match=r"half\.npz"):
        read_belief(half)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(RunFolderError, match=r"bad\.npz"):
        read_belief(bad)
