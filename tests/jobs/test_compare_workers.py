"""`uavnav compare --workers`: the same bits from one worker and from two; a failure in one
worker stops the run with one error line and leaves a folder that ``--resume`` completes; Ctrl-C
exits 130 and stops the workers."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavnav.cli import main
from uavnav.maps.grid import GridMap

VARIANTS = "dqn,dqn-er"
TINY = (
    "learner.buffer_size=512",
    "learner.batch_size=16",
    "learner.learning_starts=32",
    "learner.hidden=[16]",
    "mdp.max_steps=30",
    "learner.epsilon_decay=0.05",
)

#: Trains or runs whole commands: `make test-slow` (and .ci/run) runs these.
pytestmark = pytest.mark.slow

#: Fields that hold wall-clock times, the command line or the folder's own path, by file;
#: everything else must match. The reports quote the manifest's ``created`` time, which is
#: blanked in them. (TensorBoard event files carry a wall time in every event and in their
#: name: tb/ is left out.)
TIMING_FIELDS = {"manifest.json": ("created", "command"), "summary.json": ("run_dir",)}
QUOTING_CREATED = ("report.md", "report.html")


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """Run ``uavnav ARGV`` in this process; return (exit code, stderr)."""
    with pytest.raises(SystemExit) as exited:
        main(argv)
    code = exited.value.code
    return (0 if code is None else int(code)), capsys.readouterr().err


def error_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.lower().startswith("error")]


def compare_args(map_file: Path, out: Path, *extra: str) -> list[str]:
    args = ["compare", str(map_file), "--variants", VARIANTS, "--seeds", "2"]
    args += ["--episodes", "30", "--out", str(out), "--no-progress"]
    for item in TINY:
        args += ["--set", item]
    return [*args, *extra]


@pytest.fixture(scope="module")
def map_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    occ = np.zeros((5, 5, 3), dtype=bool)
    occ[2, 1:4, 0:2] = True
    root = tmp_path_factory.mktemp("workers")
    return GridMap(occ, start=(0, 2, 0), goal=(4, 2, 0)).save(root / "tiny.npz")


@pytest.fixture(scope="module")
def runs(map_file: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for workers in (1, 2):
        out[workers] = root / f"w{workers}"
        with pytest.raises(SystemExit) as done:
            main(compare_args(map_file, out[workers], "--workers", str(workers)))
        assert done.value.code in (0, None)
    return out


def files_of(folder: Path) -> dict[str, bytes | dict]:
    """Every file of a run folder, timing fields left out (see TIMING_FIELDS)."""
    files: dict[str, bytes | dict] = {}
    created = json.loads((folder / "manifest.json").read_text())["created"].encode()
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder)
        if not path.is_file() or "tb" in rel.parts:
            continue
        if path.name in TIMING_FIELDS:
            data = json.loads(path.read_text())
            files[str(rel)] = {k: v for k, v in data.items() if k not in TIMING_FIELDS[path.name]}
        elif path.name in QUOTING_CREATED and rel.parent == Path("."):
            files[str(rel)] = path.read_bytes().replace(created, b"<created>")
        else:
            files[str(rel)] = path.read_bytes()
    return files


def gone(pid: int, within: float = 20.0) -> bool:
    """Whether process ``pid`` ends within ``within`` seconds."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_one_and_two_workers_write_the_same_bits(runs: dict[int, Path]) -> None:
    one, two = files_of(runs[1]), files_of(runs[2])
    assert sorted(one) == sorted(two)
    for name in ("eval.json", "metrics.csv", "checkpoints/state.npz", "config.yaml"):
        for variant in VARIANTS.split(","):
            assert f"train/{variant}/{name}" in one
    assert "references.json" in one and "report.md" in one and "flight/dqn.json" in one
    for name in one:
        assert one[name] == two[name], name
    for workers in (1, 2):  # TensorBoard: same event files per seed (their contents hold times)
        tb = sorted(p.parent.name for p in (runs[workers] / "train/dqn/tb").rglob("events.*"))
        assert tb == ["seed_0", "seed_1"]


def test_workers_must_be_at_least_one(map_file: Path, tmp_path: Path, capsys) -> None:
    for bad in ("0", "-2"):
        code, err = run_main(compare_args(map_file, tmp_path / "c", "--workers", bad), capsys)
        assert code == 2 and "Traceback" not in err
        lines = error_lines(err)
        assert len(lines) == 1 and "--workers" in lines[0], err
    assert not (tmp_path / "c").exists()


def test_a_failing_worker_stops_the_run_and_resume_completes_it(
    runs: dict[int, Path], map_file: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "broken"
    shutil.copytree(runs[1], out)
    for variant in VARIANTS.split(","):  # both learners must finish again (from checkpoints)
        (out / "train" / variant / "eval.json").unlink()
    tb = out / "train" / "dqn-er" / "tb"
    shutil.rmtree(tb)
    tb.write_text("a file where the TensorBoard folder goes: rewriting it fails")
    code, err = run_main(compare_args(map_file, out, "--workers", "2", "--resume"), capsys)
    assert code == 1, err
    assert "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 1, err
    assert "dqn-er failed" in lines[0] and "NotADirectoryError" in lines[0]
    assert "--resume" in lines[0] and str(out) in lines[0]
    assert not (out / "train" / "dqn-er" / "eval.json").exists()
    tb.unlink()
    code, err = run_main(compare_args(map_file, out, "--workers", "2", "--resume"), capsys)
    assert code == 0, err
    resumed, whole = files_of(out), files_of(runs[1])
    for name in whole:
        if name.startswith(("train/", "flight/")) and not name.endswith("manifest.json"):
            assert resumed[name] == whole[name], name


def test_ctrl_c_with_workers_exits_130_and_stops_them(map_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    args = compare_args(map_file, out, "--workers", "2", "--set", "checkpoint_every=10")
    args[args.index("--episodes") + 1] = "100000"  # far more than it will run
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # As in tests/cli/test_nothing_lost.py: Python's own SIGINT handler, as a terminal gives.
    boot = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
    cmd = [sys.executable, "-c", boot + "from uavnav.cli import main; main()", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    progress = [out / "train" / v / "checkpoints" / "progress.json" for v in VARIANTS.split(",")]
    deadline = time.monotonic() + 300
    while not all(p.is_file() for p in progress) and time.monotonic() < deadline:
        if proc.poll() is not None:
            break
        time.sleep(0.2)
    assert all(p.is_file() for p in progress), proc.communicate()
    workers = subprocess.run(
        ["pgrep", "-P", str(proc.pid)], capture_output=True, text=True, check=False
    ).stdout.split()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("interrupted")]
    assert len(lines) == 1 and "--resume" in lines[0] and str(out) in lines[0], err
    assert workers, "no worker processes were seen"
    for pid in workers:  # every worker (and multiprocessing's helper) ended with the command
        assert gone(int(pid)), pid
    for p in progress:
        assert json.loads(p.read_text())["episodes_done"] >= 10
