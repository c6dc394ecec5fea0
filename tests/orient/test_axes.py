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


def test_a_blank_walled_room_takes_its_plan_axes_from_the_floors_outline():
    """Too few wall normals to fold (a plain room's 25-57): the floor points' outline turns the plan,
    so another seed's SfM frame, turned about up, gives the same plan (it fell back to SfM's own)."""
    from image2bim.orient.axes import floor_outline_angle

    rng = np.random.default_rng(0)
    room = rng.uniform([-3.0, -2.0], [3.0, 2.0], (5000, 2))  # a 6 x 4 m floor seen all over
    few = _walls_at(0.0, n=10)
    for turn in (30.0, -12.0, 44.0):
        a = math.radians(turn)
        floor = room @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
        assert math.degrees(floor_outline_angle(floor, OrientOptions())) == pytest.approx(turn, abs=0.3)
        yaw = plan_yaw(few, _heading(turn + 90.0), OrientOptions(), floor)
        assert _turned(turn + 90.0, yaw) == pytest.approx(90.0, abs=0.3)
    assert floor_outline_angle(room[:10], OrientOptions()) is None


def test_the_origin_is_the_floors_middle_where_the_walls_have_too_few_points():
    from image2bim.labels import FLOOR, WALL
    from image2bim.orient.axes import origin_of

    rng = np.random.default_rng(1)
    floor = np.column_stack([rng.uniform(-3, 3, 2000), rng.uniform(-2, 2, 2000), np.zeros(2000)]) + [10, 20, 0]
    walls = np.array([[13.0, 18.0, 1.0]] * 20 + [[7.0, 22.0, 1.5]] * 5)  # a blank room's few, in two clumps
    pts = np.concatenate([floor, walls])
    labels = np.array([FLOOR] * len(floor) + [WALL] * len(walls))
    assert origin_of(pts, labels, OrientOptions())[:2] == pytest.approx([10.0, 20.0], abs=0.05)
