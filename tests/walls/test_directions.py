"""``walls.layout.square_frame`` and ``snap_directions``: faces go onto the building's square frame or
an oblique direction held by enough points, decided on groups of faces, not face by face."""

import math

import numpy as np

from image2bim.options import WallOptions
from image2bim.walls.faces import Face
from image2bim.walls.layout import snap_directions, square_frame


def face(angle_deg, points, offset=0.0, length=8.0):
    """A face whose plan normal points at ``angle_deg``, ``points`` evenly along ``length`` metres."""
    a = math.radians(angle_deg)
    n = np.array([math.cos(a), math.sin(a)])
    u = np.array([n[1], -n[0]])
    t = np.linspace(-0.5 * length, 0.5 * length, points)
    xy = offset * n + t[:, None] * u
    return Face(n, offset, np.column_stack([xy, np.linspace(0.0, 3.0, points)]), np.ones(points))


def directions(faces):
    return [round(math.degrees(math.atan2(f.n[1], f.n[0])) % 180.0, 2) for f in faces]


def test_the_square_frame_is_not_pulled_by_a_face_near_the_snap_angle():
    main = [face(0.5, 600), face(90.3, 600, 5.0), face(179.6, 500, 10.0)]
    plain = (600 * 0.5 + 600 * 0.3 - 500 * 0.4) / 1700
    assert abs(square_frame(main, WallOptions()) - plain) < 0.01
    # A plain mean moves by 129 x 4.9 / 1829 = 0.35 degrees with it; the frame by under 0.01.
    assert abs(square_frame(main + [face(4.9, 129, 2.0)], WallOptions()) - plain) < 0.01
    assert square_frame([face(30.0, 300)], WallOptions()) == 0.0  # no face near the axes: they stay


def test_bent_faces_on_either_side_of_the_snap_angle_make_one_oblique_direction():
    """One facade's two runs: its bent faces at 4.9 and 6.4 degrees, then 5.2 and 5.9. Face by face,
    the first run snapped one and dropped the other; the second made them an oblique wall."""
    main = [face(0.0, 700), face(90.0, 700, 5.0)]
    for bent in ([face(4.9, 129, 2.0), face(6.4, 156, 3.0)], [face(5.2, 158, 2.0), face(5.9, 129, 3.0)]):
        out, dropped = snap_directions(main + bent, WallOptions())
        assert dropped == [] and directions(out)[:2] == [0.0, 90.0]
        (a, b) = directions(out)[2:]
        assert a == b and 5.4 < a < 5.8


def test_a_group_whose_mean_is_near_the_frame_goes_onto_it_whole():
    main = [face(0.0, 700), face(90.0, 700, 5.0)]
    out, dropped = snap_directions(main + [face(4.0, 300, 2.0), face(6.0, 100, 3.0)], WallOptions())
    frame = directions(out)[0]  # the 4-degree face has a little weight in it
    assert dropped == [] and directions(out) == [frame, frame + 90.0, frame, frame] and frame < 0.2


def test_a_weak_lone_off_face_is_dropped_and_a_strong_oblique_wall_kept():
    main = [face(0.0, 700), face(90.0, 700, 5.0)]
    out, dropped = snap_directions(main + [face(6.0, 100, 2.0)], WallOptions())
    assert directions(out) == [0.0, 90.0] and len(dropped) == 1
    assert dropped[0]["reason"].startswith("direction 6.0 degrees is off the plan's directions")
    out, dropped = snap_directions(main + [face(30.0, 400, 2.0), face(31.0, 100, 4.0)], WallOptions())
    assert dropped == [] and directions(out) == [0.0, 90.0, 30.2, 30.2]
    # A face at 2 degrees, nearer the frame than the oblique direction, stays on the frame.
    out, _ = snap_directions(main + [face(30.0, 400, 2.0), face(2.0, 100, 4.0)], WallOptions())
    frame = directions(out)[0]
    assert directions(out) == [frame, frame + 90.0, 30.0, frame] and 0.0 < frame < 0.2
