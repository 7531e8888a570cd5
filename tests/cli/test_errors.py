"""Every command, driven through the real entry point ``uavnav.cli.main`` with the slips a new
user makes: a missing argument, an unknown option, a bad number and an ``--out`` that cannot be
written. Each must exit 2 with one error line and no traceback, before any work starts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavnav.cli import main
from uavnav.maps.grid import GridMap


def run_main(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run ``uavnav ARGV`` in this process; return (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as exited:
        main(argv)
    out, err = capsys.readouterr()
    code = exited.value.code
    return (0 if code is None else int(code)), out, err


def error_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.lower().startswith("error")]


def assert_usage_error(code: int, out: str, err: str) -> str:
    """Exit 2, exactly one ``error`` line on stderr, no traceback anywhere; returns the line."""
    assert code == 2, (code, out, err)
    assert "Traceback" not in out + err
    lines = error_lines(err)
    assert len(lines) == 1, err
    return lines[0]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("cli")
    occ = np.zeros((4, 4, 3), dtype=bool)
    blocker = root / "a-file"
    blocker.write_text("not a folder\n")
    waypoints = root / "wp.csv"
    waypoints.write_text("x,y,z\n0,0,1\n1,0,1\n1,1,1\n")
    sweep = root / "sweep.yaml"
    sweep.write_text("variants: [dqn]\nseeds: [0]\nmaps: [paper]\nepisodes: 10\n")
    return {
        "map": GridMap(occ, start=(0, 0, 0), goal=(3, 3, 2), name="tiny").save(root / "m.npz"),
        "unwritable": blocker / "out",  # a path through a regular file
        "waypoints": waypoints,
        "sweep": sweep,
        "root": root,
    }


#: Per command: arguments that are valid up to the slip, then one slip per case. ``{map}``,
#: ``{wp}``, ``{sweep}``, ``{bad}`` (an unwritable path) and ``{root}`` are filled in.
MISSING_ARGUMENT = {
    "evaluate": ["evaluate", "--out", "{root}/x.json"],
    "fly": ["fly", "--out", "{root}/f"],
    "map check": ["map", "check"],
    "map show": ["map", "show", "--out", "{root}/x.png"],
    "map convert": ["map", "convert", "--out", "{root}/x.npz"],
    "navigate": ["navigate", "--out", "{root}/n"],
    "plan": ["plan"],
    "report": ["report"],
    "sweep": ["sweep", "--out", "{root}/s"],
    "train": ["train", "{map}"],  # --out is required
    "train-generalist": ["train-generalist"],
    "trajectory": ["trajectory", "--out", "{root}/t"],
}
UNKNOWN_OPTION = {
    "compare": ["compare", "{map}", "--out", "{root}/c", "--bogus"],
    "config": ["config", "train", "--bogus"],
    "evaluate": ["evaluate", "{root}", "--out", "{root}/x.json", "--bogus"],
    "fly": ["fly", "{map}", "--out", "{root}/f", "--bogus"],
    "navigate": ["navigate", "{map}", "--out", "{root}/n", "--bogus"],
    "map check": ["map", "check", "{map}", "--bogus"],
    "plan": ["plan", "{map}", "--bogus"],
    "report": ["report", "{root}", "--bogus"],
    "sweep": ["sweep", "{sweep}", "--out", "{root}/s", "--bogus"],
    "train": ["train", "{map}", "--out", "{root}/r", "--bogus"],
    "train-generalist": ["train-generalist", "--out", "{root}/g", "--bogus"],
    "trajectory": ["trajectory", "{wp}", "--out", "{root}/t", "--bogus"],
    "unknown command": ["fly-away"],
}
BAD_NUMBER = {
    "compare": ["compare", "{map}", "--out", "{root}/c", "--seeds", "three"],
    "evaluate": ["evaluate", "{root}", "--out", "{root}/x.json", "--count", "many"],
    "fly": ["fly", "{map}", "--out", "{root}/f", "--set", "v_max=fast"],
    "map show": ["map", "show", "{map}", "--out", "{root}/x.png", "--elev", "high"],
    "navigate": ["navigate", "{map}", "--out", "{root}/n", "--seeds", "few"],
    "plan": ["plan", "{map}", "--clearance", "wide"],
    "report": ["report", "{root}", "--set", "smoothing_window=wide"],
    "sweep": ["sweep", "{sweep}", "--out", "{root}/s", "--set", "learner.gamma=most"],
    "train": ["train", "{map}", "--out", "{root}/r", "--episodes", "abc"],
    "train-generalist": ["train-generalist", "--out", "{root}/g", "--train-maps", "lots"],
    "trajectory": ["trajectory", "{wp}", "--out", "{root}/t", "--rate", "often"],
}
UNWRITABLE_OUT = {
    "compare": ["compare", "{map}", "--episodes", "10", "--out", "{bad}", "--no-progress"],
    "evaluate": ["evaluate", "{root}", "--out", "{bad}.json"],
    "fly": ["fly", "{map}", "--out", "{bad}"],
    "map show": ["map", "show", "{map}", "--out", "{bad}.png"],
    "map convert": ["map", "convert", "{map}", "--out", "{bad}.npz"],
    "navigate": ["navigate", "{map}", "--out", "{bad}"],
    "sweep": ["sweep", "{sweep}", "--out", "{bad}"],
    "train": ["train", "{map}", "--episodes", "10", "--out", "{bad}", "--no-progress"],
    "train-generalist": ["train-generalist", "--out", "{bad}", "--episodes", "10"],
    "trajectory": ["trajectory", "{wp}", "--out", "{bad}"],
}


def filled(template: list[str], files: dict[str, Path]) -> list[str]:
    values = {
        "map": files["map"],
        "wp": files["waypoints"],
        "sweep": files["sweep"],
        "bad": files["unwritable"],
        "root": files["root"],
    }
    return [part.format(**{k: str(v) for k, v in values.items()}) for part in template]


@pytest.mark.parametrize("name", sorted(MISSING_ARGUMENT))
def test_missing_argument(name: str, files: dict[str, Path], capsys) -> None:
    line = assert_usage_error(*run_main(filled(MISSING_ARGUMENT[name], files), capsys))
    assert "Missing" in line


@pytest.mark.parametrize("name", sorted(UNKNOWN_OPTION))
def test_unknown_option_or_command(name: str, files: dict[str, Path], capsys) -> None:
    line = assert_usage_error(*run_main(filled(UNKNOWN_OPTION[name], files), capsys))
    assert "--bogus" in line or "fly-away" in line


@pytest.mark.parametrize("name", sorted(BAD_NUMBER))
def test_bad_number(name: str, files: dict[str, Path], capsys) -> None:
    argv = filled(BAD_NUMBER[name], files)
    line = assert_usage_error(*run_main(argv, capsys))
    assert argv[-1] in line or "integer" in line or "number" in line, line


@pytest.mark.parametrize("name", sorted(UNWRITABLE_OUT))
def test_unwritable_out_is_refused_before_work(name: str, files: dict[str, Path], capsys) -> None:
    line = assert_usage_error(*run_main(filled(UNWRITABLE_OUT[name], files), capsys))
    assert "a-file" in line and ("not a folder" in line or "is a file" in line), line
    assert files["unwritable"].parent.read_text() == "not a folder\n"


#: The same commands with ``--out`` in a folder that exists but admits no new file (Linux's
#: /proc, which even root cannot write), so a permission check alone lets it through.
UNWRITABLE_FOLDER = {
    "compare": ["compare", "{map}", "--episodes", "10", "--out", "/proc/uavnav-x", "--no-progress"],
    "evaluate": ["evaluate", "{root}", "--out", "/proc/uavnav-x.json"],
    "fly": ["fly", "{map}", "--out", "/proc/uavnav-x"],
    "map show": ["map", "show", "{map}", "--out", "/proc/uavnav-x.png"],
    "map convert": ["map", "convert", "{map}", "--out", "/proc/uavnav-x.npz"],
    "navigate": ["navigate", "{map}", "--out", "/proc/uavnav-x"],
    "sweep": ["sweep", "{sweep}", "--out", "/proc/uavnav-x"],
    "train": ["train", "{map}", "--episodes", "10", "--out", "/proc/uavnav-x", "--no-progress"],
    "train-generalist": ["train-generalist", "--out", "/proc/uavnav-x", "--episodes", "10"],
    "trajectory": ["trajectory", "{wp}", "--out", "/proc/uavnav-x"],
}


def _proc_refuses_files() -> bool:
    try:
        Path("/proc/uavnav-probe").touch()
    except OSError:
        return Path("/proc").is_dir()
    return False


@pytest.mark.skipif(not _proc_refuses_files(), reason="needs Linux's /proc (unwritable)")
@pytest.mark.parametrize("name", sorted(UNWRITABLE_FOLDER))
def test_an_out_in_a_folder_that_admits_no_file_is_refused_naming_it(
    name: str, files: dict[str, Path], capsys, monkeypatch
) -> None:
    def evaluated(*args, **kwargs):
        raise AssertionError("the evaluation ran before --out was checked")

    monkeypatch.setattr("uavnav.jobs.held_out.evaluate_checkpoint", evaluated)
    argv = filled(UNWRITABLE_FOLDER[name], files)
    line = assert_usage_error(*run_main(argv, capsys))
    out = argv[argv.index("--out") + 1]
    assert out in line and ("No such file" in line or "denied" in line), line


def test_no_arguments_prints_help_and_exits_2(capsys) -> None:
    code, out, err = run_main([], capsys)
    assert code == 2 and "Usage" in out + err and "Traceback" not in out + err


def test_every_command_is_covered() -> None:
    """A command added later must join the tables above."""
    from uavnav.cli import app

    names = {c.name for c in app.registered_commands} | {g.name for g in app.registered_groups}
    covered = {n.split()[0] for table in (MISSING_ARGUMENT, UNKNOWN_OPTION) for n in table}
    assert names - {"map"} <= covered and "map" in covered
