"""Ctrl-C, whenever it comes, ends a run with exit 130 and one line: never lost inside a
garbage-collector callback (JAX registers one), never a crash when it lands inside JAX (the
first compile), and ``--resume`` continues the run."""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavnav.cli import options
from uavnav.errors import RunInterrupted


@pytest.fixture
def python_sigint():
    """Python's own SIGINT handler, as a terminal's Ctrl-C finds it (CI's shell may ignore it)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_a_ctrl_c_during_a_gc_callback_is_not_lost(tmp_path: Path, python_sigint) -> None:
    fired: list[int] = []

    def callback(phase: str, info: dict) -> None:
        if phase == "start" and not fired:
            fired.append(1)
            signal.raise_signal(signal.SIGINT)  # Python ignores what a gc callback raises

    gc.callbacks.append(callback)
    try:
        with pytest.raises(RunInterrupted), options.resumable(tmp_path):
            gc.collect()
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:  # the run going on, had the Ctrl-C been lost
                time.sleep(0.01)
    finally:
        gc.callbacks.remove(callback)
    assert fired


def test_a_ctrl_c_swallowed_in_a_weakref_callback_is_sent_again(
    tmp_path: Path, python_sigint
) -> None:
    """The handler raises in a weakref callback, where Python prints "Exception ignored" and
    goes on: the run must still stop (found after the report's tests left such callbacks)."""
    import weakref

    class Thing:
        pass

    fired: list[int] = []

    def callback(ref: object) -> None:
        fired.append(1)
        signal.raise_signal(signal.SIGINT)  # the handler runs here, inside the callback

    with pytest.raises(RunInterrupted), options.resumable(tmp_path):
        thing = Thing()
        keep = weakref.ref(thing, callback)
        del thing  # the callback runs now, and swallows what the handler raises in it
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:  # the run going on, had the Ctrl-C been lost
            time.sleep(0.01)
    assert fired and keep() is None


#: ``uavnav train`` with Ctrl-C sent from inside JAX, when the training's first backend compile
#: ends (the 12 s into a run where it used to end in a segmentation fault).
INTERRUPT_IN_FIRST_COMPILE = """
import signal, sys
import jax.monitoring
signal.signal(signal.SIGINT, signal.default_int_handler)
fired = []
def training():
    frame = sys._getframe()
    while frame is not None and frame.f_code.co_name != "run_chunks":
        frame = frame.f_back
    return frame is not None
def listener(event, duration, **kwargs):
    if "backend_compile" in event and not fired and training():
        fired.append(1)
        signal.raise_signal(signal.SIGINT)
jax.monitoring.register_event_duration_secs_listener(listener)
from uavnav.cli import main
main(sys.argv[1:])
"""


@pytest.mark.slow
def test_ctrl_c_in_the_first_compile_exits_130_and_resumes(tmp_path: Path) -> None:
    from .test_nothing_lost import grid, tiny_train

    map_file = grid("open", wall=False).save(tmp_path / "m.npz")
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"}
    # An empty compilation cache of its own: the suite's shared one may already hold this
    # training (test_nothing_lost trains the same tiny config), and a program loaded from the
    # cache is not compiled, so the Ctrl-C would never be sent inside a compile.
    env["JAX_COMPILATION_CACHE_DIR"] = str(tmp_path / "empty-jax-cache")
    args = tiny_train(map_file, out)
    cmd = [sys.executable, "-c", INTERRUPT_IN_FIRST_COMPILE, *args]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 130, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and "Fatal Python error" not in done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("interrupted")]
    assert len(lines) == 1 and "--resume" in lines[0], done.stderr
    resumed = subprocess.run(
        [sys.executable, "-m", "uavnav.cli", *args, "--resume"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert (out / "eval.json").is_file() and (out / "checkpoints" / "state.npz").is_file()


#: The console script (``sys.argv[0]`` is ``uavnav``) with Ctrl-C sent while it imports its
#: commands, seconds before any of them runs.
INTERRUPT_WHILE_IMPORTING = """
import signal, sys
sys.argv[0] = "uavnav"
signal.signal(signal.SIGINT, signal.default_int_handler)
class Interrupting:
    def find_spec(self, name, path=None, target=None):
        if name == "uavnav.jobs.compare":
            sys.meta_path.remove(self)
            signal.raise_signal(signal.SIGINT)
        return None
sys.meta_path.insert(0, Interrupting())
from uavnav.cli import main
main(sys.argv[1:])
"""


@pytest.mark.slow
def test_ctrl_c_while_the_console_script_starts_exits_130_in_one_line(tmp_path: Path) -> None:
    from .test_nothing_lost import grid, tiny_train

    map_file = grid("open", wall=False).save(tmp_path / "m.npz")
    out = tmp_path / "run"
    cmd = [sys.executable, "-c", INTERRUPT_WHILE_IMPORTING, *tiny_train(map_file, out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 130, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    assert done.stderr.strip() == "interrupted: nothing was left half-written"
    assert not out.exists()
