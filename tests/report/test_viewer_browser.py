"""The viewer rendered by headless Chromium: plotly's 3D scene and every learner's legend entry."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from uavnav.report.load_run import load_run
from uavnav.report.viewer import trace_names

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


# ~10 s: starts a browser; .ci/run installs Chromium so CI runs it
@pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium/chromium-browser on PATH (apt-get "
    "install -y chromium) to render the viewer",
)
@pytest.mark.slow
def test_viewer_renders_in_headless_chromium(reported_run: Path, tmp_path: Path):
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--virtual-time-budget=15000",
        "--dump-dom",
        (reported_run / "viewer.html").resolve().as_uri(),
    ]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout
    # Elements plotly only creates when its JS ran and drew the 3D scene:
    assert '<div class="gl-container"' in dom
    assert re.search(r"<canvas[^>]*width=", dom)
    rendered = set(re.findall(r'class="legendtext"[^>]*data-unformatted="([^"]*)"', dom))
    expected = set(trace_names(load_run(reported_run)))
    assert expected <= rendered, expected - rendered
    assert {"obstacles", "start", "goal"} <= rendered
