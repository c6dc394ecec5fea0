"""A blank-walled room's plan axes and middle, read off the masks where its walls meet the floor."""

import json
import math
import shutil

import numpy as np
import pytest

from image2bim.geometry.camera import views_from_json
from image2bim.options import OrientOptions
from image2bim.orient.door_masks import MaskViews
from image2bim.orient.floor_lines import floor_lines
from image2bim.workspace import Workspace


def test_the_walls_foot_lines_give_the_plan_axes_and_the_rooms_middle_in_any_frame(plain_room, tmp_path):
    gt = json.loads((plain_room.out_dir / "gt_bim.json").read_text())
    ws = Workspace(tmp_path).create()
    shutil.copytree(plain_room.out_dir / "masks", ws.masks, dirs_exist_ok=True)
    views = views_from_json(json.loads((plain_room.out_dir / "poses.json").read_text()))
    corners = np.array([w["start"] for w in gt["walls"]], float)
    s, e = np.array(gt["walls"][0]["start"]), np.array(gt["walls"][0]["end"])
    true_deg = math.degrees(math.atan2(*(e - s)[::-1]))
    for turn in (0.0, 23.0, -40.0):  # the frame SfM started from, turned about up
        a = math.radians(turn)
        rot = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
        angle, feet = floor_lines(MaskViews(ws, views, rot), 0.0, OrientOptions())
        off = (math.degrees(angle) - (true_deg + turn) + 45.0) % 90.0 - 45.0
        assert abs(off) < 0.05, off
        # The feet's extent along the walls' own axes is the room's.
        back = np.array([[math.cos(angle), math.sin(angle)], [-math.sin(angle), math.cos(angle)]])
        lo, hi = np.percentile(feet[:, :2] @ back.T, [1.0, 99.0], axis=0)
        room = (corners @ rot[:2, :2].T) @ back.T
        assert 0.5 * (lo + hi) == pytest.approx(0.5 * (room.min(axis=0) + room.max(axis=0)), abs=0.03)
    assert np.allclose(feet[:, 2], 0.0)
