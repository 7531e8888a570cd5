"""``uavnav.workers``: jobs in spawned processes, longest first; a failure stops the others."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

import uavnav
from uavnav.errors import ConfigError, RunFolderError
from uavnav.workers import (
    SINGLE_THREAD_XLA,
    Job,
    WorkerFailed,
    check_workers,
    longest_first,
    run_jobs,
)


# Job functions: module level, so a spawned worker imports them by name.
def record(path: str, *, report) -> None:  # type: ignore[no-untyped-def]
    """Write what a worker sees: its XLA flags and the uavnav it imports."""
    import uavnav

    report(1)
    Path(path).write_text("\n".join([os.environ.get("XLA_FLAGS", ""), uavnav.__file__]))


def fail(kind: str, after: str | None = None, *, report) -> None:  # type: ignore[no-untyped-def]
    """Raise; with ``after``, only once that file exists (the other worker has started)."""
    deadline = time.monotonic() + 30
    while after is not None and not Path(after).is_file() and time.monotonic() < deadline:
        time.sleep(0.05)
    if kind == "user":
        raise RunFolderError("checkpoint x is not a readable .npz archive")
    raise ZeroDivisionError("forced in a worker")


def sleep(path: str, *, report) -> None:  # type: ignore[no-untyped-def]
    Path(path + ".tmp").write_text(str(os.getpid()))
    os.replace(path + ".tmp", path)  # whole, before the other worker may fail
    time.sleep(120)


def test_workers_must_be_a_positive_count() -> None:
    assert check_workers(3) == 3
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ConfigError, match="workers must be an integer ≥ 1"):
            check_workers(bad)  # type: ignore[arg-type]


def test_longest_first_keeps_the_order_of_ties() -> None:
    jobs = [Job(k, record, (), cost=c) for k, c in [("a", 1), ("b", 3), ("c", 1), ("d", 2)]]
    assert [j.key for j in longest_first(jobs)] == ["b", "d", "a", "c"]


def test_workers_run_every_job_on_one_xla_thread_with_the_callers_path(tmp_path: Path) -> None:
    jobs = [Job(f"j{i}", record, (str(tmp_path / f"j{i}"),), cost=i) for i in range(3)]
    seconds = run_jobs(jobs, 2)
    assert set(seconds) == {"j0", "j1", "j2"}
    for i in range(3):
        flags, package = (tmp_path / f"j{i}").read_text().split("\n")
        assert SINGLE_THREAD_XLA in flags
        assert package == uavnav.__file__  # the caller's uavnav, not another install
    assert SINGLE_THREAD_XLA not in os.environ.get("XLA_FLAGS", "")  # the caller's is unchanged


def test_a_failure_stops_the_other_workers(tmp_path: Path) -> None:
    jobs = [
        Job("slow", sleep, (str(tmp_path / "pid"),), cost=2),
        Job("broken", fail, ("bug", str(tmp_path / "pid")), cost=1),  # once the sleeper runs
    ]
    start = time.monotonic()
    with pytest.raises(WorkerFailed, match=r"broken failed .*ZeroDivisionError: forced in a"):
        run_jobs(jobs, 2)
    assert time.monotonic() - start < 60  # the sleeper (120 s) was not waited for
    pid = int((tmp_path / "pid").read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_a_users_error_in_a_worker_keeps_its_type() -> None:
    with pytest.raises(RunFolderError, match="not a readable"):
        run_jobs([Job("a", fail, ("user",)), Job("b", fail, ("user",))], 2)


def test_no_jobs_is_nothing_to_do() -> None:
    assert run_jobs([], 4) == {}
