"""Up refined on whole planes: the floor's and each wall's plane fix up to a few thousandths of a
degree, where averaging local normals leaves it hundredths off."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from image2bim.options import OrientOptions
from image2bim.orient.axes import local_planes
from image2bim.orient.up_planes import refine_up, robust_plane


def _plane_points(rng, n, origin, u, v, noise=0.01):
    s = rng.uniform(0, 1, (n, 2))
    return np.asarray(origin) + s[:, :1] * np.asarray(u) + s[:, 1:] * np.asarray(v) + rng.normal(0, noise, (n, 3))


def _building(rng, floor_slope_deg=0.0, n=3000):
    """A 20 x 12 m box 6 m tall (true frame, z up): its walls' points and normals, and the floor's."""
    walls, normals = [], []
    for origin, u, nrm in (((0, 0, 0), (20, 0, 0), (0, 1, 0)), ((20, 0, 0), (0, 12, 0), (-1, 0, 0)),
                           ((20, 12, 0), (-20, 0, 0), (0, -1, 0)), ((0, 12, 0), (0, -12, 0), (1, 0, 0))):
        walls.append(_plane_points(rng, n, origin, u, (0, 0, 6)))
        normals.append(np.tile(nrm, (n, 1)).astype(float))
    slope = math.tan(math.radians(floor_slope_deg))
    floor = _plane_points(rng, n, (-10, -10, 0), (40, 0, 40 * slope), (0, 32, 0))
    return np.concatenate(walls), np.concatenate(normals), floor


def _frame_off_by(deg, axis=(1.0, 0.3, 0.0)):
    """A rotation taking the true frame to one whose z is ``deg`` off true up (as the first up is)."""
    axis = np.asarray(axis) / np.linalg.norm(axis)
    return Rotation.from_rotvec(math.radians(deg) * axis).as_matrix()


def _deg(a, b):
    return math.degrees(math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_a_plane_through_most_points_is_found_and_its_outliers_ignored():
    rng = np.random.default_rng(0)
    pts = _plane_points(rng, 2000, (0, 0, 0), (10, 0, 0.01), (0, 8, 0))
    stray = rng.uniform(-1, 1, (400, 3)) * [5, 4, 1] + [5, 4, 0]
    plane = robust_plane(np.concatenate([pts, stray]))
    true = np.cross([10, 0, 0.01], [0, 8, 0])
    assert _deg(plane.normal, true) < 0.01 or _deg(-plane.normal, true) < 0.01
    assert plane.sigma == pytest.approx(0.01, rel=0.15) and plane.count >= 2000


def test_up_off_by_a_tenth_of_a_degree_comes_back_within_a_few_thousandths():
    rng = np.random.default_rng(1)
    walls, normals, floor = _building(rng)
    rot = _frame_off_by(0.1)  # the frame the first up gives, in the true (here: sfm) frame
    up, used = refine_up(rot, walls, normals, [floor, np.zeros((0, 3))], OrientOptions())
    assert _deg(up, [0, 0, 1]) < 0.003
    assert used["wall_planes"] == 4 and used["flat_planes"] == 1
    assert used["refined_deg"] == pytest.approx(0.1, abs=0.002)


def test_walls_alone_decide_where_the_ground_slopes():
    rng = np.random.default_rng(2)
    walls, normals, floor = _building(rng, floor_slope_deg=2.0)
    rot = _frame_off_by(0.1)
    up, used = refine_up(rot, walls, normals, [floor], OrientOptions())
    assert _deg(up, [0, 0, 1]) < 0.02 and used.get("flat_set_aside") is True  # 4 walls: about 0.006 sd
    # A slope within level_max_deg still counts with the walls: up lands between the two.
    walls, normals, floor = _building(rng, floor_slope_deg=0.3)
    up, used = refine_up(rot, walls, normals, [floor], OrientOptions())
    assert "flat_set_aside" not in used and 0.02 < _deg(up, [0, 0, 1]) < 0.3


def test_a_refinement_farther_than_the_limit_or_with_too_little_is_not_taken():
    rng = np.random.default_rng(3)
    walls, normals, floor = _building(rng)
    rot = _frame_off_by(2.0)
    up, used = refine_up(rot, walls, normals, [floor], OrientOptions())
    assert used["refined_deg"] is None and used["not_taken_deg"] == pytest.approx(2.0, abs=0.01)
    assert _deg(up, rot.T @ [0, 0, 1]) < 1e-9  # the first up, as it was
    # Walls facing one way only and no floor fix one angle of up, not both.
    one_way = np.abs(normals[:, 1]) > 0.5
    up, used = refine_up(_frame_off_by(0.1), walls[one_way], normals[one_way], [], OrientOptions())
    assert used["refined_deg"] is None


def test_the_walls_local_planes_are_the_points_they_were_fitted_at():
    rng = np.random.default_rng(4)
    walls, normals, _ = _building(rng, n=600)
    at, found = local_planes(walls, OrientOptions(), np.random.default_rng(0))
    assert len(at) == len(found) > 0.9 * len(walls)
    index = {tuple(p): i for i, p in enumerate(walls)}
    true = normals[[index[tuple(p)] for p in at]]
    assert np.median(np.abs(np.sum(true * found, axis=1))) > 0.99


def test_the_plan_axes_turn_onto_the_walls_planes():
    from image2bim.orient.up_planes import refine_yaw

    rng = np.random.default_rng(5)
    walls, normals, _ = _building(rng)
    off = Rotation.from_rotvec([0.0, 0.0, math.radians(0.2)]).as_matrix()  # local normals' axes, 0.2 deg off
    rot, turn = refine_yaw(off, walls, normals, OrientOptions())
    assert turn == pytest.approx(0.2, abs=0.005)
    assert _deg(rot @ [1.0, 0, 0], [1.0, 0, 0]) < 0.005  # the walls run along x and y again
    wide = Rotation.from_rotvec([0.0, 0.0, math.radians(5.0)]).as_matrix()
    rot, turn = refine_yaw(wide, walls, normals, OrientOptions(plan_axis_window_deg=3.0))
    assert turn is None and np.allclose(rot, wide)
