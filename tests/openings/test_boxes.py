"""An opening's box and depth (openings/boxes.py): the recess pooled over a wall's openings."""

import numpy as np
import pytest

from image2bim.openings.boxes import box_entry, on_floor, pooled_depths
from image2bim.openings.wall_face import WallFace
from image2bim.options import OpeningOptions

OPTS = OpeningOptions()  # min_depth_points 10, wall_depth_min_openings 2, min_depth_m 0.02


def test_an_opening_with_few_points_leans_on_its_walls_recess_and_one_with_none_takes_it():
    own = [(40, 0.12), (35, 0.13), (50, 0.11), (3, 0.30), (0, None)]
    depths = pooled_depths(own, OPTS)
    wall = 0.12  # the median of the three with ten points or more
    assert depths[0] == pytest.approx((40 * 0.12 + 10 * wall) / 50)
    assert depths[3] == pytest.approx((3 * 0.30 + 10 * wall) / 13)
    assert depths[4] == pytest.approx(wall)


def test_one_point_more_or_less_barely_moves_a_depth():
    """Around min_depth_points a cut reported the depth or nothing; the weights move it smoothly."""
    base = [(40, 0.12), (35, 0.125)]
    nine = pooled_depths(base + [(9, 0.18)], OPTS)[2]
    ten = pooled_depths(base + [(10, 0.18)], OPTS)[2]
    assert nine is not None and ten is not None
    assert abs(ten - nine) < 0.005  # the tenth point also puts it in the wall's median
    assert pooled_depths(base + [(9, 0.18)], OpeningOptions(wall_depth_prior=False))[2] is None
    assert pooled_depths(base + [(10, 0.18)], OpeningOptions(wall_depth_prior=False))[2] == 0.18


def test_without_two_measured_openings_each_keeps_its_own_points_alone():
    assert pooled_depths([(40, 0.12), (5, 0.2), (0, None)], OPTS) == [0.12, None, None]


def test_a_flush_wall_gives_its_openings_no_depth():
    assert pooled_depths([(40, 0.005), (30, 0.01), (0, None)], OPTS) == [None, None, None]


WALL = WallFace("w0", np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0]), 5.0, 0.0003, 2.7)


def _door(z0, z1, pixel=0.037, kind="door"):
    return box_entry(kind, WALL, 1.0, 1.9, z0, z1, 0.1, 0.9, pixel_m=pixel)


def test_a_door_on_the_floor_has_its_foot_on_its_walls_base():
    """Noise eats a door's lower edge where it meets the floor: seed 105's noisy house read 1.1 px high."""
    door = on_floor(_door(0.0399, 2.0219), WALL, OPTS)
    assert door["z_range"] == [0.0003, 2.0219] and door["height"] == pytest.approx(2.0216)
    # Its middle moves down with its foot; along and across the wall it stays.
    assert door["center"] == pytest.approx([1.45, -0.05, 0.5 * (0.0003 + 2.0219)], abs=1e-4)
    # A mask that bled onto the floor: the foot comes up to the base.
    assert on_floor(_door(-0.05, 2.05), WALL, OPTS)["z_range"] == [0.0003, 2.05]


def test_a_recessed_door_stands_on_the_floor_and_a_door_on_a_sill_keeps_its_foot():
    """A door set back in its wall reads its foot 2.9-5.1 cm high lifted onto the face (seeds 149 and
    150): 10 px, but within door_foot_fraction (5 %) of its height. A sill 15 cm up is more."""
    assert on_floor(_door(0.05, 2.10, pixel=0.005), WALL, OPTS)["z_range"] == [0.0003, 2.10]
    on_sill = _door(0.15, 2.05)
    assert on_floor(on_sill, WALL, OPTS) == on_sill
    # A door without a pixel size (dbscan, holes) has the share rule only.
    bare = box_entry("door", WALL, 1.0, 1.9, 0.08, 2.10, None, 0.9)
    assert on_floor(bare, WALL, OPTS)["z_range"] == [0.0003, 2.10]
    assert on_floor(bare, WALL, OpeningOptions(door_foot_fraction=0.02)) == bare


def test_a_window_low_on_its_wall_is_not_a_door():
    window = _door(0.03, 1.2, kind="window")
    assert on_floor(window, WALL, OPTS) == window
