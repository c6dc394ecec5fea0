"""The repeatability bench: the same input run again from scratch gives the same bim.json, byte for byte."""

import pytest

from image2bim.errors import InputError
from image2bim.bench.repeat import RepeatInput, first_difference, format_repeatability, photo_set, repeat_input


def test_a_photo_set_is_images_masks_and_optional_run_arguments(tmp_path):
    (tmp_path / "images").mkdir()
    with pytest.raises(InputError, match=r"photo set needs masks/"):
        photo_set(tmp_path)
    (tmp_path / "masks").mkdir()
    (tmp_path / "args.txt").write_text("--camera 100,100,50,40  --scale 5\n")
    item = photo_set(tmp_path)
    assert item.name == tmp_path.name and item.truth is None
    assert item.args == (str(tmp_path / "images"), "--masks", str(tmp_path / "masks"),
                         "--camera", "100,100,50,40", "--scale", "5")


def test_a_malformed_photo_set_is_refused_before_any_scene_is_rendered(tmp_path):
    from image2bim.bench.repeat import repeatability

    (tmp_path / "set" / "images").mkdir(parents=True)
    with pytest.raises(InputError, match=r"photo set needs masks/"):
        repeatability(tmp_path / "out", scenes=("room",), photos=(tmp_path / "set",))
    assert not (tmp_path / "out").exists()


def test_the_first_artifact_that_differs_names_the_stage_where_runs_part(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        (d / "frames.json").write_text("{}")
        (d / "bim.json").write_text("{}")
    assert first_difference([a, b]) is None
    (b / "walls.json").write_text("[]")  # present in one run only
    (b / "bim.json").write_text("{ }")
    assert first_difference([a, b]) == "walls.json"


@pytest.mark.slow
def test_two_runs_from_scratch_are_identical_and_the_varied_run_keeps_the_layout(small_room, tmp_path):
    scene = small_room
    item = RepeatInput("small-room", (str(scene.out_dir / "images"), "--masks", str(scene.out_dir / "masks"),
                                      "--camera", scene.camera_arg, "--door-height", str(scene.door_height_m)),
                       scene.out_dir / "gt_bim.json")
    report = repeat_input(item, tmp_path, repeats=2)
    assert [r["name"] for r in report["runs"]] == ["run1", "run2", "varied"]
    assert not any("error" in r for r in report["runs"])
    assert report["identical"] is True, report.get("first_difference")
    assert report["repeat"]["wall_shift_m"] == 0.0 and report["repeat"]["same_layout"]
    varied = report["varied_aligned"]
    assert varied["same_layout"], varied
    assert varied["wall_shift_m"] < 0.02 and varied["opening_shift_m"] < 0.02
    assert len(report["metrics"]) == 3 and report["metrics"][0]["iou"] > 0.95
    text = format_repeatability({"repeats": 2, "varied_args": ["--seed", "1", "--threads", "1"],
                                 "inputs": [report]})
    assert "small-room" in text and "yes" in text and "same" in text
    assert max(len(line) for line in text.splitlines()) <= 105


def test_a_photo_set_name_longer_than_the_first_column_widens_it_for_every_row():
    run = {"walls": 4, "windows": 3, "doors": 2}
    entry = {"identical": True, "runs": [run] * 3, "repeat": {"wall_shift_m": 0.0, "opening_shift_m": 0.0},
             "varied": {"same_layout": True, "wall_shift_m": 0.001, "opening_shift_m": 0.002, "counts": {}},
             "varied_aligned": {"wall_shift_m": 0.001, "opening_shift_m": 0.002, "scale_ratio": 1.0}}
    name = "sceaux-noise-0.2-masks"
    text = format_repeatability({"repeats": 2, "varied_args": ["--seed", "1"],
                                 "inputs": [dict(entry, name=name), dict(entry, name="room")]})
    header, rule, long_row, short_row = text.splitlines()[2:6]
    assert len(header) == len(rule) == len(long_row) == len(short_row) == 93 + len(name) + 1
    iou_end = len(name) + 1 + 7  # the IoU column (7 wide, "-" without a truth) ends here in every row
    assert header[:iou_end].endswith("IoU") and long_row[:iou_end].endswith(" -") and short_row[:iou_end].endswith(" -")
    assert long_row.startswith(name + " ") and short_row.startswith("room ")
