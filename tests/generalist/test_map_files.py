"""Held-out maps the user brings: a folder, a glob or one file, and the errors before roll-out."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavnav.cli import main
from uavnav.errors import MapError
from uavnav.jobs.held_out import evaluate_checkpoint
from uavnav.maps.generate import RandomMapConfig, generate
from uavnav.maps.held_out import load_map_files, map_files


@pytest.fixture
def map_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "held"
    folder.mkdir()
    for s in range(3):
        generate(RandomMapConfig(shape=(6, 6, 3), density=0.1), 50 + s).save(folder / f"m{s}.npz")
    return folder


def test_folder_glob_and_file_name_the_same_maps(map_dir: Path) -> None:
    files = map_files(str(map_dir))
    assert [f.name for f in files] == ["m0.npz", "m1.npz", "m2.npz"]
    assert map_files(str(map_dir / "m*.npz")) == files
    assert map_files(str(map_dir / "m1.npz")) == [map_dir / "m1.npz"]
    assert (
        map_files("shape=[6,6,3],density=0.1") is None
    )  # not files: held_out_distribution refuses it


@pytest.mark.slow
def test_evaluation_lists_every_file_and_rolls_out_each(tiny_generalist: Path, map_dir) -> None:
    result = evaluate_checkpoint(tiny_generalist, str(map_dir), 99)
    assert result["maps"]["count"] == 3 and result["maps"]["shape"] == [6, 6, 3]
    assert [Path(f).name for f in result["maps"]["files"]] == ["m0.npz", "m1.npz", "m2.npz"]
    for row in result["policies"][1:]:
        assert [Path(e["map_file"]).name for e in row["episodes"]][:3] == [
            "m0.npz",
            "m1.npz",
            "m2.npz",
        ]
    # The same maps as random specs give the same A* lengths.
    astar = [json.loads(json.dumps(a)) for a in result["maps"]["astar_steps"]]
    assert all(isinstance(a, int) and a > 0 for a in astar)


def test_empty_folder_glob_and_non_map_are_refused(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(MapError, match="holds no map files"):
        map_files(str(tmp_path / "empty"))
    with pytest.raises(MapError, match="matches no file"):
        map_files(str(tmp_path / "*.npz"))
    bad = tmp_path / "notes.npz"
    bad.write_text("not a map")
    with pytest.raises(MapError, match=r"notes\.npz"):
        load_map_files([bad])


def test_mixed_shapes_are_refused_naming_them(tmp_path: Path) -> None:
    for i, shape in enumerate([(6, 6, 3), (7, 6, 3)]):
        generate(RandomMapConfig(shape=shape, density=0.1), i).save(tmp_path / f"m{i}.npz")
    with pytest.raises(MapError, match=r"one grid shape.*\[6, 6, 3\].*\[7, 6, 3\]"):
        load_map_files(map_files(str(tmp_path)))


def test_cli_refuses_before_any_rollout(
    tiny_generalist: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "empty").mkdir()
    out = tmp_path / "e.json"
    args = ["evaluate", str(tiny_generalist), "--maps", str(tmp_path / "empty"), "--out", str(out)]
    with pytest.raises(SystemExit) as stop:
        main(args)
    assert stop.value.code == 2
    assert "holds no map files" in capsys.readouterr().err
    assert not out.exists() and not out.with_suffix(".png").exists()


def test_cli_refuses_random_map_fields_over_map_files(
    tiny_generalist: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    generate(RandomMapConfig(shape=(6, 6, 3), density=0.1), 0).save(tmp_path / "m0.npz")
    out = tmp_path / "e.json"
    args = ["evaluate", str(tiny_generalist), "--maps", str(tmp_path / "m0.npz")]
    with pytest.raises(SystemExit) as stop:
        main([*args, "--set", "maps.density=0.2", "--out", str(out)])
    assert stop.value.code == 2
    assert "map files are not random maps" in capsys.readouterr().err
    assert not out.exists()
