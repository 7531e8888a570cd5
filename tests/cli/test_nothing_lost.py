"""No command deletes or overwrites what it did not write: ``--force`` on foreign folders,
``--resume`` on another map, outputs onto existing files, Ctrl-C (exit 130, resumable)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavnav.learn.config import train_config
from uavnav.maps.grid import GridMap

from .test_errors import assert_usage_error, run_main

TINY = (
    "learner.buffer_size=256",
    "learner.batch_size=32",
    "learner.learning_starts=64",
    "learner.hidden=[16]",
    "mdp.max_steps=30",
)


def tiny_train(map_file: Path, out: Path, *extra: str) -> list[str]:
    args = ["train", str(map_file), "--variant", "dqn-er", "--episodes", "12", "--out", str(out)]
    for item in TINY:
        args += ["--set", item]
    return [*args, "--no-progress", *extra]


def grid(name: str, wall: bool) -> GridMap:
    occ = np.zeros((4, 4, 3), dtype=bool)
    if wall:
        occ[1, 1, :] = True
    return GridMap(occ, start=(0, 0, 0), goal=(3, 3, 2), name=name)


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("maps")
    return {
        "a": grid("same-name", wall=False).save(root / "a.npz"),
        "b": grid("same-name", wall=True).save(root / "b.npz"),  # same name, other cells
    }


@pytest.fixture(scope="module")
def trained(maps: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "train-a"
    with pytest.raises(SystemExit) as done:
        from uavnav.cli import main

        main(tiny_train(maps["a"], out))
    assert done.value.code in (0, None)
    return out


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_force_refuses_a_folder_that_is_not_a_run(maps, tmp_path: Path, capsys) -> None:
    own = tmp_path / "mine"
    own.mkdir()
    (own / "thesis.tex").write_text("years of work")
    line = assert_usage_error(*run_main(tiny_train(maps["a"], own, "--force"), capsys))
    assert "not a uavnav run folder" in line
    assert (own / "thesis.tex").read_text() == "years of work"


def test_force_refuses_the_current_folder_and_its_parents(
    maps, tmp_path: Path, capsys, monkeypatch
) -> None:
    here = tmp_path / "work" / "deep"
    here.mkdir(parents=True)
    (here / "a").write_text("a")
    monkeypatch.chdir(here)
    for out in (".", "..", str(tmp_path)):
        line = assert_usage_error(*run_main(tiny_train(maps["a"], Path(out), "--force"), capsys))
        assert "current folder or one of its parents" in line
    assert (here / "a").read_text() == "a"


@pytest.mark.slow
def test_force_keeps_foreign_files_inside_a_run(maps, trained: Path, capsys) -> None:
    (trained / "notes.txt").write_text("mine")
    try:
        before = snapshot(trained)
        line = assert_usage_error(*run_main(tiny_train(maps["a"], trained, "--force"), capsys))
        assert "notes.txt" in line
        assert snapshot(trained) == before
    finally:
        (trained / "notes.txt").unlink()


@pytest.mark.slow
def test_force_refuses_a_run_of_another_kind(maps, trained: Path, capsys) -> None:
    before = snapshot(trained)
    argv = ["fly", str(maps["a"]), "--out", str(trained), "--force"]
    line = assert_usage_error(*run_main(argv, capsys))
    assert "'train' run" in line and "'flight'" in line
    assert snapshot(trained) == before


@pytest.mark.slow
def test_force_replaces_a_run_of_its_own_kind(maps, tmp_path: Path, capsys) -> None:
    out = tmp_path / "again"
    for extra in ((), ("--force",)):
        code, _, err = run_main(tiny_train(maps["a"], out, *extra), capsys)
        assert code == 0, err
    assert json.loads((out / "manifest.json").read_text())["kind"] == "train"


@pytest.mark.slow
def test_resume_on_another_map_is_refused(maps, trained: Path, capsys) -> None:
    before = snapshot(trained)
    line = assert_usage_error(*run_main(tiny_train(maps["b"], trained, "--resume"), capsys))
    assert "another map" in line
    assert snapshot(trained) == before


@pytest.mark.slow
def test_resume_on_the_same_map_is_accepted(maps, trained: Path, capsys) -> None:
    code, _, err = run_main(tiny_train(maps["a"], trained, "--resume"), capsys)
    assert code == 0, err


@pytest.mark.slow
def test_compare_resume_on_another_map_keeps_the_references(maps, tmp_path: Path, capsys) -> None:
    out = tmp_path / "cmp"
    argv = ["compare", str(maps["a"]), "--variants", "dqn", "--episodes", "10", "--seeds", "1"]
    argv += ["--out", str(out), "--no-progress"]
    for item in TINY:
        argv += ["--set", item]
    references = out / "references.json"
    out.mkdir()
    (out / "manifest.json").write_text("{}")  # a damaged folder is not a run to resume
    line = assert_usage_error(*run_main([*argv, "--resume"], capsys))
    assert "'compare'" in line
    (out / "manifest.json").unlink()
    from uavnav.config import load_config, merged_into
    from uavnav.config.convert import to_dict
    from uavnav.jobs.compare import CompareConfig
    from uavnav.run_folder import open_run_folder

    cfg = merged_into(
        load_config(CompareConfig, None, list(TINY)),
        {"variants": ["dqn"], "episodes": 10, "seeds": [0]},
    )
    open_run_folder(out, to_dict(cfg.recorded()), kind="compare", grid=GridMap.load(maps["a"]))
    references.write_text('{"astar": "of map a"}')
    on_b = [argv[0], str(maps["b"]), *argv[2:], "--resume"]
    line = assert_usage_error(*run_main(on_b, capsys))
    assert "another map" in line
    assert references.read_text() == '{"astar": "of map a"}'


@pytest.mark.parametrize(
    ("argv", "existing"),
    [
        (["map", "convert", "{a}", "--out", "{dir}/x.npz"], ["x.npz"]),
        (["map", "show", "{a}", "--out", "{dir}/x.png"], ["x.png"]),
        (["trajectory", "{dir}/wp.csv", "--out", "{dir}"], ["mission.plan"]),
        (["evaluate", "{dir}", "--out", "{dir}/held.json"], ["held.png"]),
    ],
)
def test_outputs_onto_existing_files_need_force(
    argv: list[str], existing: list[str], maps, tmp_path: Path, capsys
) -> None:
    (tmp_path / "wp.csv").write_text("0,0,1\n1,0,1\n1,1,1\n")
    for name in existing:
        (tmp_path / name).write_text("keep me")
    args = [a.format(a=maps["a"], dir=tmp_path) for a in argv]
    line = assert_usage_error(*run_main(args, capsys))
    assert "--force" in line
    assert all((tmp_path / name).read_text() == "keep me" for name in existing)


@pytest.mark.slow
def test_a_run_record_is_never_an_output_even_with_force(trained: Path, capsys) -> None:
    before = snapshot(trained)
    for name in ("eval.json",):
        argv = ["evaluate", str(trained), "--out", str(trained / name), "--force"]
        line = assert_usage_error(*run_main(argv, capsys))
        assert "record of the run" in line
    argv = ["evaluate", str(trained), "--out", str(trained / "metrics.csv")]
    assert ".json" in assert_usage_error(*run_main(argv, capsys))
    assert snapshot(trained) == before


def test_variant_precedence_is_one_for_all(tmp_path: Path) -> None:
    """--set variant=dqn trains dqn's switches; an explicit --variant beats the --config file."""
    by_set = train_config(None, overrides=["variant=dqn"])
    assert by_set.variant == "dqn" and by_set.learner == train_config("dqn").learner
    file = tmp_path / "c.yaml"
    file.write_text("variant: dqn-er\nlearner:\n  gamma: 0.9\n")
    flag = train_config("dqn-rs", str(file))
    assert flag.variant == "dqn-rs" and flag.learner.reward_shaping and flag.learner.gamma == 0.9
    from_file = train_config(None, str(file))
    assert from_file.variant == "dqn-er" and from_file.learner.replay == "uniform"


@pytest.mark.slow
def test_ctrl_c_exits_130_and_says_how_to_resume(maps, tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    args = tiny_train(maps["a"], out, "--set", "checkpoint_every=10")
    args[args.index("--episodes") + 1] = "100000"  # far more than it will run
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # A shell that starts jobs in the background (CI's among them) ignores SIGINT for them, and
    # the child would inherit that; give it Python's own handler, as a terminal's Ctrl-C finds.
    boot = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
    cmd = [sys.executable, "-c", boot + "from uavnav.cli import main; main()", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    progress = out / "checkpoints" / "progress.json"
    deadline = time.monotonic() + 300
    while not progress.is_file() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert progress.is_file(), proc.communicate()
    proc.send_signal(signal.SIGINT)
    # Generous: on a loaded 2-core CI machine the chunk in flight and the exit can be slow.
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("interrupted")]
    assert len(lines) == 1 and "--resume" in lines[0] and str(out) in lines[0], err
    assert json.loads(progress.read_text())["episodes_done"] >= 10
    assert (out / "checkpoints" / "state.npz").is_file()


@pytest.mark.slow
def test_force_keeps_a_users_dotfile_but_clears_an_interrupted_write(maps, tmp_path, capsys):
    out = tmp_path / "dots"
    code, _, err = run_main(tiny_train(maps["a"], out), capsys)
    assert code == 0, err
    (out / ".notes.txt").write_text("mine")
    line = assert_usage_error(*run_main(tiny_train(maps["a"], out, "--force"), capsys))
    assert ".notes.txt" in line and (out / ".notes.txt").read_text() == "mine"
    (out / ".notes.txt").unlink()
    (out / ".metrics.k3j9x2ab.csv").write_text("half")  # left by a killed atomic write
    code, _, err = run_main(tiny_train(maps["a"], out, "--force"), capsys)
    assert code == 0, err
    assert not (out / ".metrics.k3j9x2ab.csv").exists()


@pytest.mark.parametrize(
    ("argv", "source"),
    [
        (["trajectory", "{dir}/trajectory.csv", "--out", "{dir}", "--force"], "trajectory.csv"),
        (["map", "convert", "{dir}/a.npz", "--out", "{dir}/a.npz", "--force"], "a.npz"),
        (["map", "show", "{dir}/h.png", "--out", "{dir}/./h.png", "--force"], "h.png"),
    ],
)
def test_an_output_onto_its_own_input_is_refused_even_with_force(
    argv: list[str], source: str, maps, tmp_path: Path, capsys
) -> None:
    (tmp_path / "trajectory.csv").write_text("0,0,1\n1,0,1\n1,1,1\n")
    (tmp_path / "a.npz").write_bytes(maps["a"].read_bytes())
    from PIL import Image

    Image.fromarray(np.array([[0, 255], [0, 0]], dtype=np.uint8)).save(tmp_path / "h.png")
    before = snapshot(tmp_path)
    args = [a.format(dir=tmp_path) for a in argv]
    line = assert_usage_error(*run_main(args, capsys))
    assert "input" in line and source in line, line
    assert snapshot(tmp_path) == before


def test_a_flight_refused_for_a_bad_setting_leaves_no_folder(tmp_path: Path, capsys) -> None:
    out = tmp_path / "flight"
    line = assert_usage_error(
        *run_main(["fly", "paper", "--out", str(out), "--set", "clearance=5"], capsys)
    )
    assert "flight.clearance" in line
    assert not out.exists()  # so the corrected retry needs no --force


def test_a_flight_refused_with_force_keeps_the_flight_it_would_replace(
    tmp_path: Path, capsys
) -> None:
    from uavnav.run_folder import open_run_folder

    out = tmp_path / "flight"
    open_run_folder(out, {"v_max": 1.0}, kind="flight", resumable=False)
    (out / "flight.json").write_text('{"flown": "before"}')
    before = snapshot(out)
    argv = ["fly", "paper", "--out", str(out), "--set", "clearance=5", "--force"]
    assert "flight.clearance" in assert_usage_error(*run_main(argv, capsys))
    assert snapshot(out) == before


def _refused_after_opening(*args, **kwargs):
    from uavnav.errors import ConfigError

    raise ConfigError("refused after the run folder was opened")


@pytest.mark.parametrize(
    ("argv", "target"),
    [
        (["train", "{a}", "--episodes", "10", "--no-progress"], "uavnav.jobs.train_run.make_train"),
        (
            ["compare", "{a}", "--variants", "dqn", "--episodes", "10", "--no-progress"],
            "uavnav.jobs.compare.references",
        ),
        (["train-generalist", "--episodes", "10"], "uavnav.jobs.train_generalist.generate_many"),
    ],
)
@pytest.mark.parametrize("existing", [False, True])
def test_a_run_refused_before_its_work_leaves_the_folder_as_it_found_it(
    argv, target, existing, maps, tmp_path: Path, capsys, monkeypatch
) -> None:
    out = tmp_path / "run"
    if existing:
        out.mkdir()  # an empty folder the user made for the run
    monkeypatch.setattr(target, _refused_after_opening)
    args = [a.format(a=maps["a"]) for a in argv] + ["--out", str(out)]
    line = assert_usage_error(*run_main(args, capsys))
    assert "refused after the run folder was opened" in line
    assert out.is_dir() == existing and (not existing or not any(out.iterdir()))
