"""Two bim.json documents of one input: identical, the same layout, and how far things moved."""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from image2bim.compare import compare_models

EXAMPLE = Path(__file__).resolve().parents[1] / "shared_schema" / "examples" / "valid_small_room.json"


@pytest.fixture()
def doc():
    return json.loads(EXAMPLE.read_text())


def test_a_document_is_identical_to_itself(doc):
    d = compare_models(doc, copy.deepcopy(doc))
    assert d.identical and d.same_layout
    assert d.wall_shift_m == 0.0 and d.opening_shift_m == 0.0 and d.scale_ratio == 1.0
    assert d.counts == {"walls": (4, 4), "windows": (2, 2), "doors": (1, 1)}


def test_a_wall_end_moved_by_2_cm_is_a_2_cm_shift_whichever_way_the_wall_runs(doc):
    other = copy.deepcopy(doc)
    w = other["walls"][1]
    w["start"], w["end"] = [w["end"][0] + 0.02, w["end"][1]], w["start"]  # reversed, one end moved
    d = compare_models(doc, other)
    assert not d.identical and d.same_layout
    assert d.wall_shift_m == pytest.approx(0.02, abs=1e-12)
    other["walls"][0]["height"] += 0.03  # the top moves 3 cm
    assert compare_models(doc, other).wall_shift_m == pytest.approx(0.03, abs=1e-12)


def test_an_opening_shift_bounds_the_move_of_its_outline(doc):
    other = copy.deepcopy(doc)
    other["windows"][0]["center"][0] += 0.01
    other["windows"][0]["width"] += 0.04  # each side moves 2 cm more
    assert compare_models(doc, other).opening_shift_m == pytest.approx(0.03, abs=1e-12)


def test_a_recess_depth_measured_in_one_run_only_is_a_depth_flip_not_a_move(doc):
    # center lies depth / 2 behind the face when a depth was measured: the outline on the face is
    # where it was, so that is no move; the depth is compared on its own.
    flush = copy.deepcopy(doc)
    win = flush["windows"][0]
    normal = np.asarray(next(w["normal"] for w in flush["walls"] if w["id"] == win["host_wall_id"]), float)
    del win["depth"]
    face = np.asarray(win["center"], float)

    def recessed(depth):
        other = copy.deepcopy(flush)
        o = other["windows"][0]
        o["depth"], o["center"] = depth, (face - 0.5 * depth * np.append(normal, 0.0)).tolist()
        return other

    d = compare_models(flush, recessed(0.12))
    assert d.opening_shift_m == pytest.approx(0.0, abs=1e-12) and d.depth_flips == 1
    d = compare_models(recessed(0.12), recessed(0.20))
    assert d.opening_shift_m == pytest.approx(0.0, abs=1e-12) and d.depth_flips == 0
    assert d.depth_change_m == pytest.approx(0.08, abs=1e-12) and d.to_dict()["depth_change_m"] == d.depth_change_m
    moved = recessed(0.12)
    moved["windows"][0]["center"][2] += 0.02  # the outline itself moves 2 cm
    assert compare_models(recessed(0.12), moved).opening_shift_m == pytest.approx(0.02, abs=1e-12)


def test_an_extra_or_missing_element_changes_the_layout(doc):
    other = copy.deepcopy(doc)
    other["walls"].append({**other["walls"][0], "id": "wall-5", "start": [8.0, 0.0], "end": [9.0, 0.0]})
    del other["doors"][0]
    d = compare_models(doc, other)
    assert not d.same_layout
    assert d.unmatched == {"walls": 1, "windows": 0, "doors": 1}
    assert d.counts["walls"] == (4, 5) and d.counts["doors"] == (1, 0)
    assert d.to_dict()["same_layout"] is False


def test_aligned_comparison_takes_out_another_frame_and_scale(doc):
    angle, scale, shift = math.radians(2.0), 1.004, np.array([0.05, -0.03])
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])

    def move(p):
        return (scale * R @ np.asarray(p[:2], float) + shift).tolist()

    other = copy.deepcopy(doc)
    for w in other["walls"]:
        w["start"], w["end"] = move(w["start"]), move(w["end"])
        w["base_z"], w["height"] = scale * w["base_z"], scale * w["height"]
        w["normal"] = (R @ np.asarray(w["normal"], float)).tolist()
    for kind in ("windows", "doors"):
        for o in other[kind]:
            o["center"] = move(o["center"]) + [scale * o["center"][2]]
            o["width"], o["height"] = scale * o["width"], scale * o["height"]
            if "depth" in o:
                o["depth"] *= scale
    raw = compare_models(doc, other)
    assert raw.wall_shift_m > 0.05
    aligned = compare_models(doc, other, aligned=True)
    assert aligned.same_layout and not aligned.identical
    assert aligned.wall_shift_m < 1e-9 and aligned.opening_shift_m < 1e-9
    assert aligned.scale_ratio == pytest.approx(1.0 / scale, rel=1e-9)


def test_a_wall_whose_free_end_moved_a_metre_is_the_same_wall_moved(doc):
    other = copy.deepcopy(doc)
    other["walls"][0]["end"] = [6.0, 0.0]  # 5 m long, now 6 m
    d = compare_models(doc, other)
    assert d.same_layout and d.wall_shift_m == pytest.approx(1.0)
    other["walls"][0]["start"], other["walls"][0]["end"] = [0.0, 0.5], [5.0, 0.5]  # another line
    assert compare_models(doc, other).unmatched["walls"] == 2


def test_elements_matched_under_another_id_are_counted_as_renamed(doc):
    assert compare_models(doc, copy.deepcopy(doc)).renamed == 0
    other = copy.deepcopy(doc)
    first, second = other["walls"][0]["id"], other["walls"][1]["id"]
    other["walls"][0]["id"], other["walls"][1]["id"] = second, first  # two walls swap ids
    for kind in ("windows", "doors"):
        for o in other[kind]:
            o["host_wall_id"] = {first: second, second: first}.get(o["host_wall_id"], o["host_wall_id"])
    hosted = sum(o["host_wall_id"] in (first, second) for k in ("windows", "doors") for o in doc[k])
    d = compare_models(doc, other)
    assert d.renamed == 2 + hosted and d.same_layout and d.wall_shift_m == 0.0
    assert d.to_dict()["renamed"] == d.renamed
