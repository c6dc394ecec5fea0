"""An exterior wall's top from its top edge against the background in the masks (``lines.sky_tops``).

A wall face on y = 0 (normal -y, toward the cameras), its true top at z = 6.0 m; the SfM points
reached 5.93 m. Cameras stand 12-20 m in front at 1.6 m and 9 m (a drone above the top); each
view's sky contacts are the true top edge projected into it, to the nearest 1/4 pixel.
"""

from dataclasses import replace

import numpy as np

from image2bim.artifacts.walls import Wall
from image2bim.geometry.camera import Intrinsics, Pose, View, project
from image2bim.options import WallOptions
from image2bim.walls.lines import sky_tops

TOP = 6.0
K = Intrinsics(600.0, 600.0, 320.0, 240.0, 640, 480)


def _wall(top=5.93, height_from="points") -> Wall:
    return Wall("w0", (-5.0, 0.0), (5.0, 0.0), (0.0, -1.0), 0.0, top, 0.9, 800, (0.0, -1.0, 0.0, 0.0),
                height_from=height_from)


def _views():
    out = []
    for i, (x, y, z) in enumerate([(-3, -12, 1.6), (0, -15, 1.6), (3, -20, 1.6), (-2, -14, 9.0), (2, -18, 9.0)]):
        out.append(View(f"v{i}", K, Pose.look_at((x, y, z), (0.0, 0.0, 4.0))))
    return out


def _edge(view, top=TOP, xs=np.linspace(-4.5, 4.5, 200)):
    px, depth = project(np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, top)]), view.intrinsics, view.pose)
    return np.round(px[depth > 0] * 4.0) / 4.0


def test_a_wall_is_raised_to_its_top_edge_seen_against_the_sky_within_1_cm():
    views = _views()
    heads = {vi: {"sky": [_edge(v)]} for vi, v in enumerate(views)}
    (w,) = sky_tops([_wall()], views, heads, WallOptions())
    assert w.height_from == "sky"
    assert abs(w.base_z + w.height - TOP) < 0.01


def test_an_occluder_edge_below_the_points_does_not_lower_the_wall():
    # Most views see a tree's crown end at 4.5 m in front of the wall: its edge is a lower bound only.
    views = _views()
    heads = {vi: {"sky": [_edge(v, top=4.5)]} for vi, v in enumerate(views)}
    (w,) = sky_tops([_wall()], views, heads, WallOptions())
    assert w == _wall()


def test_a_top_from_a_ceiling_too_few_views_or_the_option_off_stays():
    views = _views()
    heads = {vi: {"sky": [_edge(v)]} for vi, v in enumerate(views)}
    assert sky_tops([_wall(height_from="ceiling")], views, heads, WallOptions()) == [_wall(height_from="ceiling")]
    two = {vi: h for vi, h in heads.items() if vi < 2}
    assert sky_tops([_wall()], views, two, WallOptions()) == [_wall()]
    assert sky_tops([_wall()], views, two, replace(WallOptions(), sky_min_views=2))[0].height_from == "sky"
    assert sky_tops([_wall()], views, heads, replace(WallOptions(), sky_tops=False)) == [_wall()]


def test_a_lower_bound_under_an_unlabelled_ceiling_rises_on_one_view_and_is_never_lowered():
    # A blank room in masks without a ceiling class: the wall's top is the highest wall pixel seen
    # ("wall_top"), and one view shows the wall meet the background above it.
    views = _views()
    one = {0: {"sky": [_edge(views[0])]}}
    low = _wall(top=5.2, height_from="wall_top")
    assert sky_tops([low], views, one, WallOptions()) == [low]  # not without lower_bounds
    (w,) = sky_tops([low], views, one, WallOptions(), lower_bounds=True)
    assert w.height_from == "sky" and abs(w.base_z + w.height - TOP) < 0.01
    under = {vi: {"sky": [_edge(v, top=4.5)]} for vi, v in enumerate(views)}  # every view, 0.7 m lower
    assert sky_tops([low], views, under, WallOptions(), lower_bounds=True) == [low]


def _thick_edge(view, thickness=0.3):
    """The edge a view sees against the background on a wall ``thickness`` thick: from above, the far
    side of its top surface; from below, the face's own top edge."""
    xs = np.linspace(-4.5, 4.5, 200)
    far = view.pose.center[2] > TOP
    pts = np.column_stack([xs, np.full_like(xs, thickness if far else 0.0), np.full_like(xs, TOP)])
    px, depth = project(pts, view.intrinsics, view.pose)
    return np.round(px[depth > 0] * 4.0) / 4.0


def test_the_views_looking_up_at_the_edge_decide_since_a_view_from_above_sees_the_far_side_of_the_top():
    low = [(-3, -12, 1.6), (0, -15, 1.6), (3, -20, 1.6)]
    high = [(-4, -14, 9.0), (-1, -15, 9.0), (2, -16, 9.0), (4, -18, 9.0)]
    views = [View(f"v{i}", K, Pose.look_at(c, (0.0, 0.0, 4.0))) for i, c in enumerate(low + high)]
    heads = {vi: {"sky": [_thick_edge(v)]} for vi, v in enumerate(views)}
    (w,) = sky_tops([_wall()], views, heads, WallOptions())
    assert abs(w.base_z + w.height - TOP) < 0.01
    # Drones alone: their edge is used (it beats the points), 0.3 m x tan(11 degrees) too high.
    drones = {vi: h for vi, h in heads.items() if vi >= len(low)}
    (w,) = sky_tops([_wall()], views, drones, WallOptions())
    assert w.height_from == "sky" and 0.04 < w.base_z + w.height - TOP < 0.08


def test_points_above_an_edge_that_many_views_agree_on_are_mislabelled_and_the_wall_is_lowered():
    many = [View(f"v{i}", K, Pose.look_at((x, -15.0, 1.6), (0.0, 0.0, 4.0))) for i, x in enumerate(range(-6, 6))]
    heads = {vi: {"sky": [_edge(v)]} for vi, v in enumerate(many)}
    (w,) = sky_tops([_wall(top=6.05)], many, heads, WallOptions())
    assert w.height_from == "sky" and abs(w.base_z + w.height - TOP) < 0.01
    # Seen in fewer views than sky_lower_min_views, a lower edge may be a tree: the points stand.
    few = {vi: h for vi, h in heads.items() if vi < 9}
    assert sky_tops([_wall(top=6.05)], many, few, WallOptions()) == [_wall(top=6.05)]
