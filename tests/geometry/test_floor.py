"""Which background points are the floor, when the masks have no floor class (``geometry/floor.py``)."""

import numpy as np

from image2bim.geometry.floor import background_floor


def test_the_floor_is_the_fullest_level_below_the_cameras_not_a_table_or_the_lowest_point():
    rng = np.random.default_rng(0)
    floor = rng.normal(0.0, 0.004, 3000)            # the floor, at 0 (4 mm of SfM noise)
    table = rng.normal(0.75, 0.004, 800)            # a table top
    box = rng.uniform(0.0, 0.8, 400)                # a box's sides
    stray = np.array([-0.6, -0.4, 2.9])             # below the floor (a bad match), and the ceiling
    heights = np.concatenate([floor, table, box, stray])
    cameras = rng.normal(1.5, 0.05, 40)
    on = background_floor(heights, cameras, 50)
    assert on[:3000].mean() > 0.99                   # every floor point
    assert not on[3000:3800].any()                   # no table point
    assert on[3800:4200].mean() < 0.05               # the box's foot only
    assert not on[-3:].any()
    assert abs(np.median(heights[on])) < 0.002


def test_no_floor_without_enough_points_below_the_cameras():
    cameras = np.full(10, 1.5)
    assert background_floor(np.full(30, 0.0), cameras, 50) is None     # too few
    assert background_floor(np.full(300, 1.6), cameras, 50) is None    # all above the cameras
    assert background_floor(np.zeros(300), np.zeros(0), 50) is None    # no camera
