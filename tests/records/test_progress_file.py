"""checkpoints/progress.json: one writer, one reader; an unreadable record reads as none."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavnav.records.progress_file import PROGRESS_FILE, read_episodes_done, write_progress


def test_written_progress_reads_back(tmp_path: Path) -> None:
    path = tmp_path / PROGRESS_FILE
    path.parent.mkdir()
    write_progress(path, 40)
    assert json.loads(path.read_text()) == {"episodes_done": 40}
    assert read_episodes_done(tmp_path) == 40


@pytest.mark.parametrize(
    "text", [None, "", "{", '{"episodes_done": "40"}', '{"episodes_done": true}', "[40]", "\xff"]
)
def test_a_missing_or_unreadable_record_is_none(tmp_path: Path, text: str | None) -> None:
    if text is not None:
        (tmp_path / "checkpoints").mkdir()
        (tmp_path / PROGRESS_FILE).write_bytes(text.encode("latin-1"))
    assert read_episodes_done(tmp_path) is None
