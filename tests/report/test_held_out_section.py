"""The report's held-out-map section reads generalist.json and shows every policy's numbers."""

from __future__ import annotations

import json
from pathlib import Path

from uavnav.report.report import held_out_section


def _policy(label: str, success: float, ratio_mean: float | None) -> dict:
    ratio = None if ratio_mean is None else {"mean": ratio_mean, "median": 1.0, "max": 1.5}
    summary = {
        "episodes": 40,
        "success_rate": success,
        "collision_rate": 0.25,
        "timeout_rate": 1.0 - success - 0.25,
        "ratio": ratio,
    }
    return {"label": label, "summary": summary}


def test_section_lists_each_policy(tmp_path: Path) -> None:
    result = {"policies": [_policy("astar", 0.75, 1.0), _policy("proposed", 0.5, 1.0625)]}
    (tmp_path / "generalist.json").write_text(json.dumps(result))
    text = "\n".join(held_out_section(tmp_path))
    assert "40 held-out random maps" in text
    assert "| proposed | 50 | 25 | 25 | 1.062 | 1.000 | 1.500 |" in text
    assert "| astar | 75 | 25 | 0 | 1.000 |" in text
    assert "generalist.png" not in text  # no figure, no link


def test_no_file_no_section(tmp_path: Path) -> None:
    assert held_out_section(tmp_path) == []


def test_policy_without_successes_shows_na(tmp_path: Path) -> None:
    (tmp_path / "generalist.json").write_text(json.dumps({"policies": [_policy("x", 0.0, None)]}))
    (tmp_path / "generalist.png").write_bytes(b"")
    lines = held_out_section(tmp_path)
    assert "| x | 0 | 25 | 75 | n/a | n/a | n/a |" in lines
    assert "![generalist](generalist.png)" in lines
