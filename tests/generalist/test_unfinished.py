"""`uavnav evaluate` refuses runs whose training did not finish, and broken run folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from uavnav.errors import RunFolderError
from uavnav.jobs.held_out import evaluate_checkpoint
from uavnav.jobs.train_generalist import train_generalist
from uavnav.learn.generalist import generalist_config
from uavnav.learn.policy import load_policy

from .conftest import TINY

#: Trains generalists and runs: `make test-slow` (and .ci/run) runs these.
pytestmark = pytest.mark.slow

#: The tiny generalist's settings (conftest), as config overrides.
TINY_SETS = [TINY[i + 1] for i in range(0, len(TINY), 2)]


@pytest.fixture(scope="module")
def killed_generalist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny generalist's config (30 episodes, 2 seeds, 4 maps), killed after 10 episodes."""
    out = tmp_path_factory.mktemp("killed") / "run"
    cfg = generalist_config(
        overrides=TINY_SETS, train_maps=4, train={"episodes": 30, "seeds": [0, 1]}
    )
    with pytest.raises(KeyboardInterrupt):
        train_generalist(cfg, out, progress=False, stop_after=10)
    assert (out / "checkpoints" / "state.npz").is_file()
    assert not (out / "metrics.csv").exists()
    return out


def test_a_killed_generalist_is_refused_with_its_progress(killed_generalist: Path) -> None:
    with pytest.raises(RunFolderError) as info:
        evaluate_checkpoint(killed_generalist, None, 2)
    message = str(info.value)
    assert "unfinished `uavnav train-generalist` run (10 of 30 episodes trained" in message
    assert f"`uavnav train-generalist --out {killed_generalist} --resume`" in message
    with pytest.raises(RunFolderError, match="10 of 30 episodes"):
        load_policy(killed_generalist)


def test_a_run_killed_before_its_metrics_is_refused(tiny_generalist: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(tiny_generalist, run)
    (run / "metrics.csv").unlink()
    with pytest.raises(RunFolderError, match=r"30 of 30 episodes trained; it has no metrics\.csv"):
        load_policy(run)


def test_the_checkpoint_has_the_final_word(
    tiny_generalist: Path, killed_generalist: Path, tmp_path: Path
) -> None:
    """Progress record and metrics of a finished run beside a checkpoint of 10 episodes."""
    forged = tmp_path / "forged"
    shutil.copytree(killed_generalist, forged)
    shutil.copy(tiny_generalist / "metrics.csv", forged / "metrics.csv")
    shutil.copy(
        tiny_generalist / "checkpoints" / "progress.json", forged / "checkpoints" / "progress.json"
    )
    with pytest.raises(RunFolderError, match=r"10 of 30 episodes trained; its checkpoint"):
        load_policy(forged)


def test_a_killed_train_run_is_refused_as_baseline(tiny_generalist: Path, tmp_path: Path) -> None:
    from uavnav.jobs.train_run import train_run
    from uavnav.learn.config import train_config
    from uavnav.maps.generate import RandomMapConfig, generate

    cfg = train_config(
        "dqn-er",
        overrides=["learner.buffer_size=256", "learner.batch_size=16", "mdp.max_steps=20"],
        episodes=10,
    )
    grid = generate(RandomMapConfig(shape=(6, 6, 3), density=0.1), 3)
    killed = tmp_path / "coords"
    with pytest.raises(KeyboardInterrupt):
        train_run(grid, cfg, killed, progress=False, stop_after=4)
    with pytest.raises(RunFolderError) as info:
        evaluate_checkpoint(tiny_generalist, None, 2, baseline=killed)
    message = str(info.value)
    assert (
        "unfinished `uavnav train` run (4 of 10 episodes trained; it has no eval.json)" in message
    )
    assert f"`uavnav train MAP --out {killed} --resume`" in message


def test_cli_evaluate_of_a_killed_run_prints_one_line(
    killed_generalist: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from uavnav.cli import main

    out = tmp_path / "eval.json"
    with pytest.raises(SystemExit) as info:
        main(["evaluate", str(killed_generalist), "--count", "2", "--out", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "10 of 30 episodes" in err and "--resume" in err
    assert len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("name", "content", "pattern"),
    [
        ("manifest.json", "{not json", r"manifest\.json is not valid JSON"),
        ("manifest.json", "[1, 2]", r"manifest\.json must hold a JSON object"),
        ("config.yaml", "maps: [unclosed\n", r"config\.yaml is not valid YAML"),
        ("config.yaml", b"\xff\xfe\x00garbage", r"config\.yaml (is not UTF-8|cannot be read)"),
        ("config.yaml", "no_such_field: 1\n", r"config\.yaml.*no_such_field"),
        ("checkpoints/state.npz", b"PK\x03\x04truncated", r"state\.npz is not a readable"),
    ],
)
def test_a_corrupt_file_is_named(
    tiny_generalist: Path, tmp_path: Path, name: str, content: str | bytes, pattern: str
) -> None:
    run = tmp_path / "run"
    shutil.copytree(tiny_generalist, run)
    if isinstance(content, bytes):
        (run / name).write_bytes(content)
    else:
        (run / name).write_text(content)
    with pytest.raises(RunFolderError, match=pattern):
        evaluate_checkpoint(run, None, 2)


def test_a_truncated_checkpoint_is_named(tiny_generalist: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(tiny_generalist, run)
    ckpt = run / "checkpoints" / "state.npz"
    data = ckpt.read_bytes()
    ckpt.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunFolderError, match=r"state\.npz is not a readable \.npz archive"):
        load_policy(run)
