"""The plan axes' quarter turn: plan +y is the wall direction the first photo faces."""

import math

import numpy as np
import pytest

from image2bim.geometry.camera import Intrinsics, Pose, View
from image2bim.options import OrientOptions
from image2bim.orient.axes import first_view_heading, plan_yaw

K = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)


def _walls_at(deg: float, n: int = 400) -> np.ndarray:
    """(2n, 3) horizontal unit wall normals of two wall families, one at ``deg`` degrees."""
    a = np.radians(deg + np.repeat([0.0, 90.0], n) + np.random.default_rng(0).normal(0.0, 0.5, 2 * n))
    return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)


def _heading(deg: float) -> np.ndarray:
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def _turned(heading_deg: float, yaw: float) -> float:
    """The heading's angle in the plan after the frame turns by -yaw, degrees in [0, 360)."""
    return (heading_deg - math.degrees(yaw)) % 360.0


def _view(eye, target) -> View:
    return View("v", K, Pose.look_at(eye, target))


@pytest.mark.parametrize("walls_deg", [0.0, 17.0, 44.9, 45.1, -30.0])
def test_a_photo_square_on_to_a_wall_looks_up_the_plan(walls_deg):
    for facing in (0.0, 90.0, 180.0, 270.0):
        yaw = plan_yaw(_walls_at(walls_deg), _heading(walls_deg + facing), OrientOptions())
        assert _turned(walls_deg + facing, yaw) == pytest.approx(90.0, abs=0.2)


def test_a_photo_into_a_corner_turns_the_plan_the_same_way_a_tenth_of_a_degree_either_side():
    # The walls at 45 degrees in the sfm frame, as when SfM starts from a photo into a corner: the
    # smallest turn hinges on a hundredth of a degree, the first photo's heading does not.
    for jitter in (-0.05, 0.0, 0.05):
        walls = _walls_at(45.0 + jitter)
        yaw = plan_yaw(walls, _heading(0.0 + jitter), OrientOptions())
        assert _turned(jitter, yaw) == pytest.approx(135.0, abs=0.3)
    old = OrientOptions(plan_up_from_first_view=False)
    yaws = {round(math.degrees(plan_yaw(_walls_at(45.0 + j), _heading(0.0), old))) for j in (-0.2, 0.2)}
    assert yaws == {-45, 45}  # the rule this replaces turned the model by a quarter


def test_the_split_between_two_walls_sits_halfway_between_square_on_and_a_corner():
    walls = _walls_at(0.0)
    opts = OrientOptions()
    # 20 degrees right of the wall ahead (heading 70): still that wall; 25 right: the next one on the right.
    assert _turned(70.0, plan_yaw(walls, _heading(70.0), opts)) == pytest.approx(70.0, abs=0.2)
    assert _turned(65.0, plan_yaw(walls, _heading(65.0), opts)) == pytest.approx(155.0, abs=0.2)
    wide = OrientOptions(plan_up_corner_split_deg=30.0)
    assert _turned(65.0, plan_yaw(walls, _heading(65.0), wide)) == pytest.approx(65.0, abs=0.2)


def test_without_a_heading_the_plan_takes_the_smallest_turn():
    yaw = plan_yaw(_walls_at(30.0), None, OrientOptions())
    assert math.degrees(yaw) == pytest.approx(30.0, abs=0.2)


def test_the_heading_is_the_level_direction_a_camera_faces_pitched_or_straight_down():
    level = first_view_heading([_view([0, 0, 1.5], [3, 4, 1.5])], np.eye(3))
    assert level == pytest.approx([0.6, 0.8], abs=1e-9)
    pitched = first_view_heading([_view([0, 0, 1.5], [3, 4, -2.0])], np.eye(3))
    assert pitched == pytest.approx([0.6, 0.8], abs=1e-9)
    # A drone photo straight down with image-up along +x faces +x.
    down = View("d", K, Pose(np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), np.zeros(3)))
    assert first_view_heading([down], np.eye(3)) == pytest.approx([1.0, 0.0], abs=1e-9)
    assert first_view_heading([], np.eye(3)) is None


def test_the_heading_is_read_in_the_frame_it_is_given():
    # The same camera in an sfm frame turned 90 degrees about z: its heading turned back.
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    view = _view([0, 0, 1.5], [1, 0, 1.5])
    assert first_view_heading([view], turn) == pytest.approx([0.0, 1.0], abs=1e-9)
