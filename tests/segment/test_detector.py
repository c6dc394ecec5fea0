"""Letterbox, decoding, per-class thresholds and the merge rule of the YOLO-World detector."""

import numpy as np
import onnx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from image2bim.labels import DOOR, WALL, WINDOW
from image2bim.options import SegmentOptions
from image2bim.segment.detector import (Detection, Detector, box_iou, decode, letterbox, merge_boxes)
from image2bim.segment.models import OnnxModel
from tiny_models import detector_model, raw_detections

NAMES = {0: "wall", 1: "window", 2: "door"}
COLUMNS = {0: WALL, 1: WINDOW, 2: DOOR}
THRESHOLDS = {WALL: 0.1, WINDOW: 0.3, DOOR: 0.3}


def test_letterbox_of_320x240_scales_by_two_and_pads_80_rows_top_and_bottom():
    image = np.zeros((240, 320, 3), np.uint8)
    image[30:60, 100:140] = (255, 0, 0)
    tensor, lb = letterbox(image)
    assert tensor.shape == (1, 3, 640, 640) and tensor.dtype == np.float32
    assert (lb.scale_x, lb.scale_y, lb.pad_left, lb.pad_top) == (2.0, 2.0, 0, 80)
    red = tensor[0, 0] > 0.5
    ys, xs = np.nonzero(red)
    # the rectangle lands exactly where to_input says, to the pixel
    x1, y1, x2, y2 = lb.to_input([100, 30, 140, 60])[0]
    assert (xs.min(), xs.max() + 1, ys.min(), ys.max() + 1) == (x1, x2, y1, y2) == (200, 280, 140, 200)
    assert np.allclose(tensor[0, :, :80], 114 / 255) and np.allclose(tensor[0, :, 560:], 114 / 255)


@pytest.mark.parametrize("w,h", [(301, 173), (173, 301), (640, 640), (1000, 7), (97, 640)])
def test_letterbox_round_trip_is_exact(w, h):
    image = np.full((h, w, 3), 200, np.uint8)
    tensor, lb = letterbox(image)
    boxes = np.array([[0, 0, w, h], [w * 0.25, h * 0.1, w * 0.75, h * 0.9]])
    assert np.allclose(lb.to_image(lb.to_input(boxes)), boxes, atol=1e-9)
    # the whole image maps onto the non-grey region, to the pixel
    x1, y1, x2, y2 = lb.to_input(boxes[:1])[0]
    inside = np.abs(tensor[0, 0] - 200 / 255) < 1e-3
    ys, xs = np.nonzero(inside)
    assert (xs.min(), xs.max() + 1, ys.min(), ys.max() + 1) == (round(x1), round(x2), round(y1), round(y2))
    assert np.isclose(x2 - x1, round(x2 - x1)) and np.isclose(y2 - y1, round(y2 - y1))


def _lb(w=320, h=240):
    return letterbox(np.zeros((h, w, 3), np.uint8))[1]


def test_decode_maps_boxes_back_and_applies_per_class_thresholds():
    raw = raw_detections([
        (200, 300, 80, 60, {0: 0.15}),          # wall above the wall threshold 0.10
        (200, 300, 80, 60, {1: 0.25}),          # window below the opening threshold 0.30
        (400, 200, 40, 100, {2: 0.35}),         # door above it
        (100, 100, 10, 10, {0: 0.05}),          # wall below its threshold
        (100, 100, 10, 10, {0: 0.2, 1: 0.4}),   # best class window wins the anchor
    ])
    dets = decode(raw, COLUMNS, NAMES, _lb(), THRESHOLDS)
    got = {(d.label, round(d.confidence, 2)): d.box for d in dets}
    assert set(got) == {("wall", 0.15), ("door", 0.35), ("window", 0.4)}
    # input (160..240, 270..330) -> image: minus pad (0, 80), halved
    assert np.allclose(got[("wall", 0.15)], (80, 95, 120, 125))
    assert np.allclose(got[("door", 0.35)], (190, 35, 210, 85))


def test_decode_clips_to_the_image_and_drops_empty_boxes():
    raw = raw_detections([(320, 320, 700, 700, {0: 0.9}), (320, 20, 40, 30, {1: 0.9})])
    dets = decode(raw, COLUMNS, NAMES, _lb(), THRESHOLDS)  # the window lies in the grey padding only
    assert len(dets) == 1 and dets[0].box == (0.0, 0.0, 320.0, 240.0)


def test_columns_with_other_names_are_ignored():
    names = {0: "tree", 1: "Windows", 2: "door"}
    from image2bim.segment.detector import column_classes

    cols = column_classes(names)
    assert cols == {1: WINDOW, 2: DOOR}
    raw = raw_detections([(100, 300, 50, 50, {0: 0.9, 1: 0.5}), (300, 300, 50, 50, {1: 0.5})])
    dets = decode(raw, cols, names, _lb(), THRESHOLDS)
    assert [(d.class_id, d.label) for d in dets] == [(WINDOW, "Windows")]  # the tree anchor is no window


def _det(box, conf=0.5, cls=WINDOW):
    return Detection(cls, "window" if cls == WINDOW else "wall", conf, tuple(float(v) for v in box))


def test_two_overlapping_boxes_merge_into_their_confidence_weighted_mean():
    a, b = _det((0, 0, 100, 100), 0.75), _det((10, 0, 110, 100), 0.25)  # IoU 90/110 = 0.82
    (m,) = merge_boxes([a, b], 0.5, "weighted")
    assert np.allclose(m.box, (2.5, 0, 102.5, 100)) and m.confidence == 0.75 and m.merged == 2
    (u,) = merge_boxes([a, b], 0.5, "union")
    assert u.box == (0, 0, 110, 100)


def test_boxes_at_iou_half_or_of_other_classes_stay_apart():
    a, b = _det((0, 0, 100, 90)), _det((0, 30, 100, 120))  # IoU 60/120 = 0.5 exactly
    assert np.isclose(box_iou([a.box], [b.box])[0, 0], 0.5)
    assert len(merge_boxes([a, b], 0.5)) == 2
    wall = _det((0, 0, 100, 90), cls=WALL)
    assert len(merge_boxes([a, wall], 0.5)) == 2


def test_merging_is_transitive():
    # a~b and b~c overlap by more than 0.5, a and c do not: all three become one box
    a, b, c = _det((0, 0, 100, 100)), _det((30, 0, 130, 100)), _det((60, 0, 160, 100))
    assert box_iou([a.box], [c.box])[0, 0] < 0.5 < box_iou([a.box], [b.box])[0, 0]
    (m,) = merge_boxes([a, b, c], 0.5, "weighted")
    assert m.merged == 3 and np.allclose(m.box, (30, 0, 130, 100))
    (u,) = merge_boxes([a, b, c], 0.5, "union")
    assert u.box == (0, 0, 160, 100)


boxes_st = st.lists(st.tuples(st.floats(0, 200), st.floats(0, 200), st.floats(5, 120), st.floats(5, 120),
                              st.floats(0.05, 1.0)), min_size=1, max_size=25)


@settings(max_examples=60, deadline=None)
@given(boxes_st, st.sampled_from(["weighted", "union"]))
def test_after_merging_no_two_boxes_of_a_class_overlap_by_more_than_the_threshold(raw, mode):
    dets = [_det((x, y, x + w, y + h), c) for x, y, w, h, c in raw]
    merged = merge_boxes(dets, 0.5, mode)
    assert sum(m.merged for m in merged) == len(dets)
    b = np.array([m.box for m in merged])
    iou = box_iou(b, b)
    np.fill_diagonal(iou, 0)
    assert (iou <= 0.5 + 1e-12).all()
    assert max(m.confidence for m in merged) == pytest.approx(max(d.confidence for d in dets))


def test_detector_on_a_controllable_model_thresholds_then_merges(tmp_path):
    raw = raw_detections([
        (320, 320, 640, 480, {0: 0.12}), (330, 320, 640, 480, {0: 0.11}),  # two walls, merged
        (200, 300, 80, 60, {1: 0.9}), (204, 300, 80, 60, {1: 0.6}),         # two windows, merged
        (500, 300, 80, 60, {1: 0.29}),                                      # below 0.30
    ], n=50)
    path = tmp_path / "det.onnx"
    onnx.save(detector_model(raw), path)
    det = Detector(OnnxModel(path, "detector"), SegmentOptions(wall_confidence=0.1, opening_confidence=0.3))
    assert len(det.raw_detections(np.zeros((240, 320, 3), np.uint8))) == 4
    out = det.detect(np.zeros((240, 320, 3), np.uint8))
    assert [(d.label, d.merged) for d in out] == [("window", 2), ("wall", 2)]
    wx = (0.9 * 80 + 0.6 * 82) / 1.5  # weighted x1 of the windows in image pixels
    assert np.allclose(out[0].box, (wx, 95, wx + 40, 125))
    stricter = Detector(OnnxModel(path, "detector"), SegmentOptions(wall_confidence=0.115))
    assert [(d.label, d.merged) for d in stricter.detect(np.zeros((240, 320, 3), np.uint8))] == [
        ("window", 2), ("wall", 1)]
