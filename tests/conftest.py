"""What the whole suite shares: JAX's persistent compilation cache, and a summary that names
every skip.

Many tests compile the same programs: ``make_train`` builds fresh ``jax.jit`` closures on every
call, so a config trained by two tests (or twice by one) is compiled twice in one process, and
every CLI subprocess, worker process and Ray trial starts with no compiled code at all. XLA's
compile time dominates these tiny runs. The persistent cache stores each compiled executable
under a key of its HLO, compiler options, XLA flags, devices and jax/jaxlib versions, so a hit
is the program that compiling would have given: results are unchanged, only the compile is
skipped.

The cache goes to ``$JAX_COMPILATION_CACHE_DIR`` when it is set (``.ci/run`` sets one for its
one session of both suites), else to a folder made for this session and removed at its
end. The environment variables are set here, before JAX is imported, so subprocesses (the CLI
runs, ``--workers``, Ray's workers) inherit them; every program is cached however small or
quick to compile.

The summary names every skipped test, its reason and what would run it. A skip prints as "s" and
counts only in the last line, so a machine without an extra (the map readers' ``uavnav[maps]``)
could pass for one that ran those tests. This hook lists each one after the run; the file
imports nothing of uavnav (tests/test_skips_are_named.py runs it alone).
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile

_DIR = "JAX_COMPILATION_CACHE_DIR"
_OWN_DIR = None if os.environ.get(_DIR) else tempfile.mkdtemp(prefix="uavnav-jax-cache-")
if _OWN_DIR is not None:
    os.environ[_DIR] = _OWN_DIR
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "-1")

import jax  # noqa: E402  (after the environment above, which JAX reads on import)

# In case a plugin imported JAX before this file: the same settings, from the environment.
jax.config.update("jax_compilation_cache_dir", os.environ[_DIR])
jax.config.update(
    "jax_persistent_cache_min_compile_time_secs",
    float(os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"]),
)
jax.config.update(
    "jax_persistent_cache_min_entry_size_bytes",
    int(os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"]),
)


def pytest_unconfigure() -> None:
    if _OWN_DIR is not None:
        shutil.rmtree(_OWN_DIR, ignore_errors=True)


#: The files that take longest (Ray sweeps, whole compare runs, fuzzing, big maps), collected
#: first: with ``--dist loadfile`` on two workers a file starts only when a worker is free, so a
#: long file started last would leave the other worker idle while it runs.
LONGEST_FIRST = (
    "tests/jobs/test_sweep.py",
    "tests/jobs/test_compare",
    "tests/maps/test_fuzz.py",
    "tests/learn/test_memory_at_scale.py",
)


def pytest_collection_modifyitems(config, items) -> None:
    def rank(item) -> int:
        return next(
            (i for i, start in enumerate(LONGEST_FIRST) if item.nodeid.startswith(start)),
            len(LONGEST_FIRST),
        )

    items.sort(key=rank)  # stable: within a rank, the collection's order


#: What installs a module a test imports only when present.
INSTALLS = {
    "plyfile": "pip install -e '.[maps]'",
    "laspy": "pip install -e '.[maps]'",
    "lazrs": "pip install -e '.[maps]'",
    "trimesh": "pip install -e '.[maps]'",
    "pyoctomap": "pip install -e '.[maps]'",
    "lzf": "pip install -e '.[maps]'",  # python-neo-lzf
    "ray": "pip install -e '.[ray]'",
    "rotorpy": "pip install rotorpy==3.0.0",
}


def _reason(report) -> str:
    longrepr = report.longrepr
    text = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
    text = text.removeprefix("Skipped: ")
    module = re.search(r"could not import '([\w.]+)'", text)
    install = INSTALLS.get(module.group(1).split(".")[0]) if module else None
    return f"{text} ({install})" if install else text


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    skipped = terminalreporter.stats.get("skipped", [])
    if not skipped:
        return
    terminalreporter.section(
        f"{len(skipped)} skipped: not run, so not passed", sep="-", yellow=True, bold=True
    )
    for report in skipped:
        where = report.nodeid if report.when != "collect" else ""
        if not where:  # importorskip at module level: the module was never collected
            where = f"{report.nodeid} (every test in it)"
        terminalreporter.line(f"SKIPPED {where}: {_reason(report)}")
