"""An opening's box and depth (openings/boxes.py): the recess pooled over a wall's openings."""

import pytest

from image2bim.openings.boxes import pooled_depths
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
