"""The MP4 goes to ffmpeg frame by frame: every frame's raw RGB reaches it, in order, and a
failing ffmpeg is an error, not a silently missing file. A stand-in ``ffmpeg`` on PATH copies its
standard input to the output path it is given (the last argument)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from uavnav.report.animation import _write_mp4


def _fake_ffmpeg(folder: Path, body: str) -> None:
    script = folder / "ffmpeg"
    script.write_text(f"#!/bin/sh\n{body}\n")
    script.chmod(0o755)


def _frames(n: int) -> list[Image.Image]:
    rng = np.random.default_rng(0)
    return [Image.fromarray(rng.integers(0, 256, (6, 10, 3), dtype=np.uint8)) for _ in range(n)]


def test_every_frame_reaches_ffmpeg_in_order(tmp_path: Path, monkeypatch) -> None:
    _fake_ffmpeg(tmp_path, 'for last; do :; done; cat > "$last"')
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ['PATH']}")
    frames = _frames(7)
    out = tmp_path / "a.mp4"
    _write_mp4(frames, out, fps=10)
    assert out.read_bytes() == b"".join(f.tobytes() for f in frames)


def test_a_failing_ffmpeg_raises(tmp_path: Path, monkeypatch) -> None:
    _fake_ffmpeg(tmp_path, "cat > /dev/null; exit 3")
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ['PATH']}")
    with pytest.raises(subprocess.CalledProcessError):
        _write_mp4(_frames(3), tmp_path / "b.mp4", fps=10)
