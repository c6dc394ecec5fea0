"""``walls.layout.remove_crossings``: no two face lines cross except at a join, and it always ends."""

import math

import numpy as np
import pytest

from image2bim.artifacts.walls import Wall
from image2bim.options import WallOptions
from image2bim.walls.layout import remove_crossings


def wall(wid, start, end, points=1000):
    d = np.subtract(end, start) / np.linalg.norm(np.subtract(end, start))
    return Wall(wid, tuple(start), tuple(end), (-float(d[1]), float(d[0])), 0.0, 2.5, 0.9, points, (0, 0, 0, 0))


def test_an_end_overshooting_a_wall_by_a_little_is_trimmed_onto_it():
    walls, dropped = remove_crossings([wall("a", (0.0, 0.0), (5.0, 0.0)), wall("b", (2.0, -0.1), (2.0, 3.0))],
                                      WallOptions())
    assert dropped == [] and np.allclose(walls[1].start, (2.0, 0.0)) and walls[1].end == (2.0, 3.0)


def test_an_oblique_end_overshooting_by_a_little_is_trimmed_once_at_any_offset():
    # Oblique lines whose crossing point is not representable exactly, at 50 offsets. (This passed
    # on the code that looped too; the regression of that loop is the apartment test below.)
    a = wall("a", (0.1, 0.3), (7.3, 2.9))
    for k in range(50):
        shift = 1e-3 * k
        walls, dropped = remove_crossings([a, wall("b", (3.3 + shift, 1.3), (2.1 + shift, 4.7))], WallOptions())
        assert len(walls) == 2 and dropped == []
        assert 0.1 < np.hypot(*np.subtract(walls[1].start, (3.3 + shift, 1.3))) < 0.2  # trimmed, once


def test_two_walls_crossing_in_their_middles_drop_the_weaker_with_the_reason():
    walls, dropped = remove_crossings([wall("a", (0.0, 0.0), (5.0, 0.0), 900),
                                       wall("b", (2.5, -2.0), (2.5, 2.0), 300)], WallOptions())
    assert [w.id for w in walls] == ["a"]
    assert len(dropped) == 1 and "crosses a stronger wall (900 points against 300)" in dropped[0]["reason"]


# The apartment's walls after the corners were closed (seed 3, rescaled by its ceiling height): the
# partition's end lies 3e-5 m from the south wall's line, and remove_crossings looped on it for ever.
APARTMENT_WALLS = [
    ((-5.2145115790489935, -3.281199478326277), (5.210718083059143, -3.2853640542626255), (0.00039947087393194235, 0.9999999202115073), 3239, None),
    ((-0.0773661607760436, -3.283251618459767), (-0.07474309507941594, 3.2830981669872363), (-0.9999999202115073, 0.00039947087393222565), 2398, None),
    ((5.213341148755771, 3.2809857311843778), (-5.211888513352365, 3.2851503071207264), (-0.00039947087393194235, -0.9999999202115073), 2320, None),
    ((-0.07592367533035002, 0.3277383803869452), (5.212160568504837, 0.32562594458408656), (0.00039947087393194235, 0.9999999202115073), 3404, 0.10496885631443749),
    ((-5.211888513352365, 3.2851503071207264), (-5.2145115790489935, -3.281199478326277), (0.9999999202115073, -0.00039947087393222565), 1682, None),
    ((5.210718083059143, -3.2853640542626255), (5.213341148755771, 3.2809857311843778), (-0.9999999202115073, 0.00039947087393222565), 872, None),
]


def test_an_end_a_rounding_error_past_a_wall_ends_the_search():
    import threading

    walls = [Wall(f"w{i}", s, e, n, 0.0, 2.7, 0.9, pts, (0, 0, 0, 0), t)
             for i, (s, e, n, pts, t) in enumerate(APARTMENT_WALLS)]
    result = []
    worker = threading.Thread(target=lambda: result.append(remove_crossings(walls, WallOptions())), daemon=True)
    worker.start()
    worker.join(30.0)
    assert result, "remove_crossings did not finish in 30 s"
    kept, dropped = result[0]
    assert len(kept) == 6 and dropped == []


# --- drop_crossing_faces: on faces, before they are measured --------------------------------------

def face_points(a, b, n_points, z=(0.0, 3.0)):
    """Points along the plan segment a-b, at heights spread over z."""
    t = np.linspace(0.0, 1.0, n_points)
    xy = np.asarray(a, float) + t[:, None] * (np.asarray(b, float) - np.asarray(a, float))
    return np.column_stack([xy, np.linspace(*z, n_points)])


def face(points, a=None, b=None):
    """A face of ``points`` on the plan line through a and b (default: its first and last point)."""
    from image2bim.walls.faces import Face

    a = points[0, :2] if a is None else np.asarray(a, float)
    b = points[-1, :2] if b is None else np.asarray(b, float)
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    return Face(n, float(a @ n), points, np.ones(len(points)))


def along(f):
    """The sorted positions of a face's points along its line."""
    return np.sort(f.points[:, :2] @ f.u)


def test_a_face_crossing_a_stronger_one_gives_it_the_points_that_continue_it():
    from image2bim.walls.layout import drop_crossing_faces

    # A front face x = 0 from y = 0 to 4 (200 points), and a plane 6 degrees off it that crosses it at
    # y = 2: 30 points of its own (off the front face's band) and 40 of the front face's beyond its end
    # (y 4.2 to 6), the way a RANSAC plane through two faces' points takes them.
    front = face(face_points((0.0, 0.0), (0.0, 4.0), 200))
    tilt = math.tan(math.radians(6.0))
    own = face_points((tilt * -1.7, 0.3), (tilt * -1.0, 1.0), 30)
    beyond = face_points((0.0, 4.2), (0.0, 6.0), 40)
    tilted = face(np.concatenate([own, beyond]), (0.0, 2.0), (tilt, 3.0))
    faces, dropped = drop_crossing_faces([front, tilted], WallOptions())
    assert len(faces) == 1 and len(faces[0].points) == 240
    assert abs(along(faces[0])[[0, -1]]).tolist() == pytest.approx([0.0, 6.0])  # now y from 0 to 6
    assert np.allclose(faces[0].n, front.n) and abs(faces[0].rho) < 1e-9      # on its line still
    assert len(dropped) == 1
    assert "crosses a stronger face (200 points against 70)" in dropped[0]["reason"]
    assert "40 of its points joined" in dropped[0]["reason"]


def test_points_beyond_a_gap_wider_than_max_gap_do_not_join():
    from image2bim.walls.layout import drop_crossing_faces

    front = face(face_points((0.0, 0.0), (0.0, 4.0), 200))
    cross = face_points((-1.0, 1.0), (-0.3, 1.7), 30)   # on a 45-degree line through the face's middle
    near = face_points((0.0, 4.3), (0.0, 4.8), 30)     # on the face's line 0.3 m past its end
    far = face_points((0.0, 6.0), (0.0, 7.0), 30)      # 1.2 m past those
    faces, dropped = drop_crossing_faces([front, face(np.concatenate([cross, near, far]), (-1.0, 1.0), (1.0, 3.0))],
                                         WallOptions(max_gap_m=1.0))
    assert len(faces[0].points) == 230 and along(faces[0])[-1] == pytest.approx(4.8)
    assert "30 of its points joined" in dropped[0]["reason"]


def test_faces_meeting_at_a_corner_and_collinear_pieces_are_left_as_they_are():
    from image2bim.walls.layout import drop_crossing_faces

    # An L corner whose faces overshoot each other by 0.2 m (within corner_snap_m), and a collinear
    # piece beyond a gap: nothing crosses away from the ends.
    a = face(face_points((-0.2, 0.0), (5.0, 0.0), 300))
    b = face(face_points((0.0, -0.2), (0.0, 4.0), 250))
    c = face(face_points((6.5, 0.0), (9.0, 0.0), 100))
    faces, dropped = drop_crossing_faces([a, b, c], WallOptions())
    assert dropped == [] and len(faces) == 3 and all(f is g for f, g in zip(faces, [a, b, c]))


def test_the_weakest_crossing_face_goes_first_and_it_always_ends():
    from image2bim.walls.layout import drop_crossing_faces

    # Three faces each crossing the others in their middles: the weakest goes, then the next.
    a = face(face_points((0.0, 0.0), (6.0, 0.0), 300))
    b = face(face_points((3.0, -3.0), (3.0, 3.0), 200))
    c = face(face_points((0.0, -2.0), (6.0, 2.0), 100))
    faces, dropped = drop_crossing_faces([c, b, a], WallOptions())
    assert len(faces) == 1 and np.allclose(faces[0].n, a.n) and len(faces[0].points) >= 300
    assert len(dropped) == 2 and "against 100)" in dropped[0]["reason"] and "(30" in dropped[1]["reason"]
