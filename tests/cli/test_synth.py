"""``image2bim synth``: writes a scene folder and says how to run the pipeline on it."""

import json

import pytest

from image2bim.cli import main


def test_synth_writes_the_scene_and_a_json_summary(tmp_path, capsys):
    out = tmp_path / "scene"
    rc = main(["synth", "plain-room", "--out", str(out), "--seed", "2", "--images", "3", "--size", "64x48",
               "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["images"] == 3 and summary["camera_arg"] == "51.2,51.2,32,24"
    for sub, ext in (("images", "jpg"), ("masks", "png"), ("depth", "npy")):
        assert sorted(p.name for p in (out / sub).iterdir()) == [f"frame_{i:04d}.{ext}" for i in range(3)]
    for name in ("poses.json", "gt_bim.json", "scene.json"):
        assert (out / name).is_file()
    scene = json.loads((out / "scene.json").read_text())
    assert scene["kind"] == "plain-room" and scene["seed"] == 2 and (scene["width"], scene["height"]) == (64, 48)
    assert not list(out.rglob("*.tmp*"))  # every file was renamed into place


def test_synth_prints_the_run_command(tmp_path, capsys):
    assert main(["synth", "room", "--out", str(tmp_path), "--images", "1", "--size", "32x24",
                 "--mask-format", "paper-interior"]) == 0
    text = capsys.readouterr().out
    assert "1 frames" in text and "--camera 25.6,25.6,16,12" in text and "--labels paper-interior" in text


def test_synth_rejects_bad_arguments(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["synth", "room", "--out", str(tmp_path), "--size", "big"])
    assert exc.value.code == 2
    assert "size must look like 640x480" in capsys.readouterr().err
    assert main(["synth", "room", "--out", str(tmp_path / "x"), "--images", "0"]) == 2
    assert "--images must be at least 1" in capsys.readouterr().err
