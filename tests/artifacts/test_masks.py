"""``masks/NAME.png``: one reader for every stage that reads a frame's label-id mask."""

import cv2
import numpy as np
import pytest

from image2bim.artifacts.masks import read_mask, read_masks
from image2bim.errors import InputError
from image2bim.workspace import Workspace


@pytest.fixture()
def ws(tmp_path):
    ws = Workspace(tmp_path).create()
    ws.masks.mkdir(parents=True, exist_ok=True)
    return ws


def test_a_frame_without_a_mask_has_none_and_a_mask_reads_as_its_class_ids(ws):
    assert read_mask(ws, "frame_0000") is None
    ids = np.zeros((4, 6), np.uint8)
    ids[1:3, 2:5] = 1
    cv2.imwrite(str(ws.mask_path("frame_0000")), ids)
    assert np.array_equal(read_mask(ws, "frame_0000", (6, 4)), ids)


def test_a_colour_image_or_a_mask_of_another_size_is_an_input_error_naming_the_file(ws):
    cv2.imwrite(str(ws.mask_path("rgb")), np.zeros((4, 6, 3), np.uint8))
    with pytest.raises(InputError, match=r"rgb\.png: not a single-channel label-id mask"):
        read_mask(ws, "rgb")
    cv2.imwrite(str(ws.mask_path("small")), np.zeros((4, 6), np.uint8))
    assert read_mask(ws, "small").shape == (4, 6)  # no size asked: any size
    with pytest.raises(InputError, match=r"small\.png: mask is 6x4 but the camera of small is 640x480"):
        read_mask(ws, "small", (640, 480))


def test_masks_read_in_turn_come_in_the_order_asked_and_a_bad_one_stops_where_it_stands(ws):
    for i in range(5):
        cv2.imwrite(str(ws.mask_path(f"f{i}")), np.full((4, 6), i, np.uint8))
    wanted = [("f3", (6, 4)), ("none", None), ("f0", None), ("f4", (6, 4))]
    got = list(read_masks(ws, wanted))
    assert got[1] is None and [int(m[0, 0]) for m in (got[0], got[2], got[3])] == [3, 0, 4]
    assert list(read_masks(ws, [])) == []
    seen = []
    with pytest.raises(InputError, match=r"f2\.png: mask is 6x4 but the camera of f2 is 640x480"):
        for mask in read_masks(ws, [("f0", None), ("f1", None), ("f2", (640, 480)), ("f3", None)]):
            seen.append(int(mask[0, 0]))
    assert seen == [0, 1]
    # A reader left early lets go of its thread.
    first = read_masks(ws, [("f0", None), ("f1", None)])
    assert int(next(first)[0, 0]) == 0
    first.close()
