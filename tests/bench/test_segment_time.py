"""The segment timing bench: boxes from true masks, its table, and what it refuses."""

import json

import numpy as np
import pytest

from image2bim.bench.segment_time import format_segment_timing, segment_timing, truth_boxes
from image2bim.errors import InputError
from image2bim.labels import DOOR, WALL, WINDOW


def test_truth_boxes_are_one_per_connected_region_of_each_class_and_skip_specks():
    mask = np.zeros((100, 200), np.uint8)
    mask[:, :120] = WALL
    mask[:, 130:] = WALL  # a second wall, apart from the first
    mask[20:40, 30:60] = WINDOW
    mask[50:95, 150:170] = DOOR
    mask[0, 199] = WINDOW  # one pixel: no detector would give it a box
    boxes = truth_boxes(mask)
    assert [c for c, _ in boxes] == [WALL, WALL, WINDOW, DOOR]
    assert boxes[0][1] == (0.0, 0.0, 120.0, 100.0) and boxes[2][1] == (30.0, 20.0, 60.0, 40.0)
    assert boxes[3][1] == (150.0, 50.0, 170.0, 95.0)


def test_the_table_gives_each_size_and_marks_random_weights():
    row = {"sam_size": "tiny", "detector": "yolov8x-worldv2", "sam": "sam2.1_hiera_tiny", "provider": "CPUExecutionProvider",
           "boxes_from": "true masks", "unusable": True, "boxes_per_frame": 9.0, "per_frame_s": 4.0, "per_frame_min_s": 3.5,
           "steps_min_s": {"read": 0.01, "detect": 0.5, "sam_encode": 2.5, "sam_decode": 0.3, "sam_masks": 0.1,
                       "paint": 0.01, "write": 0.02}, "segment_over_poses": 1.75}
    report = {"machine": {"cpus": 2, "load_average": [1.0, 1.0, 1.0], "platform": "Linux"},
              "sizes": [{"size": "640x480", "segment": [row],
                         "poses": {"poses_per_frame_s": 2.0, "poses_seconds": 32.0, "frames": 16,
                                   "registered": 16, "colmap_seconds": 30.0}}]}
    text = format_segment_timing(report)
    line = next(li for li in text.splitlines() if li.startswith("640x480"))
    assert "sam2.1_hiera_tiny*" in line and line.split()[-3:] == ["3.50", "2.00", "1.75"]
    assert "UNUSABLE for real segmentation" in text and "true masks" in text
    assert "16 registered" in text
    # A longer SAM name widens its column: the numbers still line up under their heads.
    big = dict(row, sam="sam2.1_hiera_base_plus", sam_size="base_plus")
    report["sizes"][0]["segment"].append(big)
    lines = format_segment_timing(report).splitlines()
    head = next(li for li in lines if li.startswith("input"))
    rows = [li for li in lines if li.startswith("640x480")]
    assert len(rows) == 2 and all(len(r) == len(head) for r in rows)
    assert all(r.index("3.50") == rows[0].index("3.50") for r in rows)


def test_a_missing_models_config_is_named(tmp_path):
    with pytest.raises(InputError, match="nope.json: models config not found"):
        segment_timing(tmp_path, tmp_path / "nope.json")
    cfg = tmp_path / "models.json"
    cfg.write_text(json.dumps({"detector": "d.onnx"}))
    with pytest.raises(InputError, match="at least 2 frames"):
        segment_timing(tmp_path, cfg, frames=1)
