"""The door-height cue measured on the walls' lifted doors (``orient.lifted``).

A run at 0.5 metres per sfm unit lifted doors 2.05 m tall (so 4.1 sfm units) onto its walls; the
true height is 2.10 m, so the right scale is 2.10 / 4.1 = 0.5122 metres per unit.
"""

import math

import pytest

from image2bim.options import OrientOptions
from image2bim.orient.doors import MEDIAN_SE_FACTOR
from image2bim.orient.lifted import lifted_door_cue


def _door(i, height, pixel=0.004):
    return {"id": f"door{i}", "height": height, "pixel_m": pixel}


def test_the_scale_is_the_known_height_over_the_lifted_doors_median_in_sfm_units():
    cue = lifted_door_cue([_door(0, 2.05), _door(1, 2.06), _door(2, 2.04)], 0.5, 2.10, OrientOptions())
    assert cue.name == "door_height"
    assert cue.factor == pytest.approx(2.10 / 4.1)
    assert [d["height_sfm"] for d in cue.detail["doors"]] == pytest.approx([4.10, 4.12, 4.08])
    assert cue.detail["doors"][1]["height_m"] == pytest.approx(4.12 * 2.10 / 4.1, abs=1e-4)
    # The doors' spread (a median's standard error) and half a pixel at each of the two edges.
    spread = MEDIAN_SE_FACTOR * 0.01 / 2.05 / math.sqrt(3)
    bias = math.sqrt(2) * 0.5 * 0.004 / 2.05
    assert cue.relative_uncertainty == pytest.approx(math.hypot(spread, bias), rel=1e-6)


def test_a_door_seen_in_part_is_listed_but_not_used():
    cue = lifted_door_cue([_door(0, 2.05), _door(1, 0.17), _door(2, 2.05)], 0.5, 2.10, OrientOptions())
    assert [d["used"] for d in cue.detail["doors"]] == [True, False, True]
    assert cue.factor == pytest.approx(2.10 / 4.1)


def test_one_door_keeps_the_error_of_its_edges_and_no_door_is_no_cue():
    one = lifted_door_cue([_door(0, 2.05, pixel=0.02)], 0.5, 2.10, OrientOptions())
    assert one.relative_uncertainty == pytest.approx(math.sqrt(2) * 0.5 * 0.02 / 2.05)
    assert lifted_door_cue([], 0.5, 2.10, OrientOptions()) is None
    assert lifted_door_cue([{"id": "door0", "height": 0.0}], 0.5, 2.10, OrientOptions()) is None


def test_two_doors_that_disagree_both_count_and_their_spread_is_the_error():
    # 2.05 and 1.20 are both more than door_outlier_ratio off their median (1.625).
    cue = lifted_door_cue([_door(0, 2.05), _door(1, 1.20)], 0.5, 2.10, OrientOptions())
    assert [d["used"] for d in cue.detail["doors"]] == [True, True]
    assert cue.factor == pytest.approx(2.10 / 3.25)
    assert cue.relative_uncertainty > 0.3


def test_a_door_without_its_pixel_size_is_left_out_rather_than_given_no_edge_error():
    old = {"id": "door9", "height": 2.05}  # openings.json from before the lift wrote pixel_m
    cue = lifted_door_cue([old, _door(1, 2.07)], 0.5, 2.10, OrientOptions())
    assert [d["id"] for d in cue.detail["doors"]] == ["door1"]
    # door1 alone: its edges' half-pixel bias, not the 0 door9 would have brought.
    assert cue.relative_uncertainty > 0
    assert cue.relative_uncertainty == pytest.approx(math.sqrt(2) * 0.5 * 0.004 / 2.07, rel=1e-6)
    assert lifted_door_cue([old], 0.5, 2.10, OrientOptions()) is None


def test_a_door_whose_views_disagree_carries_their_spread():
    """Noisy masks move each view's edge by pixels: one door's top and foot read 2 cm apart across
    views (``edge_se_m`` from the lift) err by that, more than the half pixel of the edges' bias."""
    door = dict(_door(0, 2.05), edge_se_m=[None, None, 0.012, 0.009])
    cue = lifted_door_cue([door], 0.5, 2.10, OrientOptions())
    bias = math.sqrt(2) * 0.5 * 0.004 / 2.05
    assert cue.relative_uncertainty == pytest.approx(math.hypot(bias, 0.015 / 2.05), rel=1e-6)
    # An edge one view alone measured (its foot here) errs as one of the door's 5 views does at its
    # other edges: 0.9 cm x sqrt(5). Counted as exact, a plain room's door said 0.36 % and was 1.71 % off.
    alone = dict(_door(0, 2.05), edge_se_m=[None, None, None, 0.009], views=5)
    one_view = 0.009 * math.sqrt(5)
    assert lifted_door_cue([alone], 0.5, 2.10, OrientOptions()).relative_uncertainty == pytest.approx(
        math.hypot(bias, math.hypot(0.009, one_view) / 2.05), rel=1e-6)
    # No edge with a spread of its own: the bias is all.
    bare = dict(_door(0, 2.05), edge_se_m=[None] * 4, views=5)
    assert lifted_door_cue([bare], 0.5, 2.10, OrientOptions()).relative_uncertainty == pytest.approx(bias)
