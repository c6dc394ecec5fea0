"""z = 0 without floor points: where the masks show the walls' foot (orient/ground.py).

A hand-made scene: two walls of a building on flat ground at z = 0, seen from a ring of cameras
(masks ray-cast, wall or background), with wall points that, as SfM's often do, stop 0.4 m above
the ground.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from image2bim.geometry.camera import Intrinsics, Pose, View, pixel_rays
from image2bim.labels import BACKGROUND, WALL
from image2bim.options import OrientOptions
from image2bim.orient.ground import ground_from_masks, level_of, levelling, resampled_sd

K = Intrinsics(300.0, 300.0, 160.0, 120.0, 320, 240)
#: Wall rectangles in plan: (start, end), each 6 m tall from z = 0.
WALLS = [((0.0, 0.0), (10.0, 0.0)), ((10.0, 0.0), (10.0, 8.0)), ((10.0, 8.0), (0.0, 8.0)), ((0.0, 8.0), (0.0, 0.0))]
HEIGHT = 6.0


def _render(view: View, bushes=()) -> np.ndarray:
    """Label mask: the first wall each pixel's ray meets, else background; ``bushes`` (x, y, top)
    are background posts 1 m wide in front of the walls, hiding their foot."""
    v, u = np.mgrid[0:K.height, 0:K.width]
    px = np.stack([u.ravel() + 0.5, v.ravel() + 0.5], axis=1)
    o, d = pixel_rays(K, view.pose, px)
    best = np.full(len(px), np.inf)
    label = np.full(len(px), BACKGROUND, np.uint8)
    for (a, b), kind, top in [(w, WALL, HEIGHT) for w in WALLS] + [
            (((x - 0.5, y), (x + 0.5, y)), BACKGROUND, t) for x, y, t in bushes]:
        a, b = np.array(a), np.array(b)
        e = b - a
        n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
        den = d[:, :2] @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((a - o[:, :2]) @ n) / den
        hit = o + t[:, None] * d
        s = (hit[:, :2] - a) @ e / (e @ e)
        ok = np.isfinite(t) & (t > 0) & (s >= 0) & (s <= 1) & (hit[:, 2] >= 0) & (hit[:, 2] <= top) & (t < best)
        best[ok], label[ok] = t[ok], kind
    return label.reshape(K.height, K.width)


def _scene(bushes=()):
    views, masks = [], {}
    for i, ang in enumerate(np.linspace(0, 2 * np.pi, 12, endpoint=False)):
        eye = (5.0 + 16.0 * np.cos(ang), 4.0 + 16.0 * np.sin(ang), 7.0)
        v = View(f"v{i}", K, Pose.look_at(eye, (5.0, 4.0, 2.0)))
        views.append(v)
        masks[v.name] = _render(v, bushes)
    rng = np.random.default_rng(0)
    pts = []
    for a, b in WALLS:
        a, b = np.array(a), np.array(b)
        s = rng.uniform(0, 1, 1500)
        z = rng.uniform(0.4, HEIGHT, 1500)  # SfM found nothing on the lowest 0.4 m
        xy = a + s[:, None] * (b - a) + rng.normal(0, 0.005, (1500, 2))
        pts.append(np.column_stack([xy, z]))
    return _Masks(views, masks), np.concatenate(pts)


def _Masks(views, by_name):
    """Stands in for ``MaskViews``: the views and their masks in memory."""
    return SimpleNamespace(views=views, mask=by_name.get, each=lambda vs: (by_name.get(v.name) for v in vs),
                           by_name=by_name)


def test_the_ground_is_where_the_masks_show_the_walls_foot_not_the_lowest_wall_point():
    masks, walls = _scene()
    ground = ground_from_masks(masks, walls, OrientOptions())
    assert walls[:, 2].min() > 0.39
    assert ground is not None and ground.views >= 10
    assert ground.z == pytest.approx(0.0, abs=0.01)
    # Its error is half a pixel's height at the feet (about 5 cm a pixel 15 m off with f = 300 px),
    # an edge every mask may draw alike; the views' spread is far below that.
    assert 0.02 < ground.se < 0.04 and abs(ground.z) < ground.se


def test_bushes_in_front_of_the_walls_do_not_lift_the_ground():
    # Background posts 1.2 m tall before every wall: their tops meet the wall 1.2 m up in many views.
    bushes = [(3.0, -1.0, 1.2), (7.0, -1.0, 1.2), (3.0, 9.0, 1.2), (7.0, 9.0, 1.2)]
    masks, walls = _scene(bushes)
    ground = ground_from_masks(masks, walls, OrientOptions())
    assert ground is not None
    assert ground.z == pytest.approx(0.0, abs=0.01)


def test_no_ground_without_enough_views_showing_the_foot():
    masks, walls = _scene()
    few = _Masks(masks.views[:2], masks.by_name)
    assert ground_from_masks(few, walls, OrientOptions()) is None
    assert ground_from_masks(masks, walls, OrientOptions(ground_min_views=13)) is None


def _perimeter_feet(slope, n=400, seed=0, view_offset_m=0.0):
    """Foot points around a 10 x 8 m footprint on the plane z = slope . xy, 1 mm noise, 5 % of them
    a bush's top 0.6 m up; and the view each was read in: four views on each wall, each with its own
    offset (its mask's edge grown or shrunk as a whole), ``view_offset_m`` standard deviation."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 36.0, n)  # metres along the perimeter from (0, 0), counter-clockwise
    along, cx, cy = [0, 10, 18, 28, 36], [0, 10, 10, 0, 0], [0, 0, 8, 8, 0]
    xy = np.column_stack([np.interp(t, along, cx), np.interp(t, along, cy)])
    views = 4 * np.clip(np.searchsorted(along, t, side="right") - 1, 0, 3) + rng.integers(0, 4, n)
    z = xy @ np.asarray(slope) + rng.normal(0, 0.001, n) + rng.normal(0, view_offset_m, 16)[views]
    z[rng.choice(n, n // 20, replace=False)] += 0.6
    return np.column_stack([xy, z]), views


def _angle_deg(n, slope):
    expected = np.array([-slope[0], -slope[1], 1.0]) / np.linalg.norm([-slope[0], -slope[1], 1.0])
    return np.degrees(np.arccos(min(1.0, float(n @ expected))))


def test_the_frame_is_levelled_on_the_plane_the_walls_feet_stand_on():
    slope = (0.002, -0.001)  # 0.13 degrees: what walls alone left on the palette facade
    n = level_of(*_perimeter_feet(slope), OrientOptions())
    assert _angle_deg(n, slope) < 0.005


def test_each_views_own_offset_does_not_tilt_the_ground():
    # Noisy masks shift a view's whole foot by a few pixels: 2 cm per view here, each view on one wall.
    slope = (0.002, -0.001)
    feet, views = _perimeter_feet(slope, view_offset_m=0.02)
    assert _angle_deg(level_of(feet, views, OrientOptions()), slope) < 0.01
    # Fitted through all the views as one, the offsets of the views on opposite walls tilt it.
    assert _angle_deg(level_of(feet, np.zeros(len(feet), int), OrientOptions()), slope) > 0.03


def test_feet_along_one_facade_level_it_only_along_the_facade():
    feet, views = _perimeter_feet((0.002, -0.001))
    on_line = np.abs(feet[:, 1]) < 1e-9  # the y = 0 wall's feet only
    line, line_views = feet[on_line], views[on_line]
    n = level_of(line, line_views, OrientOptions())
    assert n[0] == pytest.approx(-0.002, abs=1e-4)
    assert n[1] == 0.0  # across the facade the feet say nothing: left to the walls
    assert level_of(line[:5], line_views[:5], OrientOptions()) is None


def test_feet_far_from_the_walls_up_do_not_level_the_frame():
    """A plane of feet 0.11 degrees off the walls' up refines it; one 3.4 degrees off (ground laid to
    fall, or mask edges that are not the feet) is not level ground under plumb walls: the walls keep
    their up, and the tilt is reported."""
    gentle, steep = (0.002, 0.0), (0.06, 0.0)
    feet, views = _perimeter_feet(gentle)
    normal, tilt = levelling(SimpleNamespace(feet=feet, feet_views=views), OrientOptions())
    assert normal is not None and tilt == pytest.approx(0.115, abs=0.01)
    feet, views = _perimeter_feet(steep)
    normal, tilt = levelling(SimpleNamespace(feet=feet, feet_views=views), OrientOptions())
    assert normal is None and tilt == pytest.approx(3.43, abs=0.05)
    normal, _ = levelling(SimpleNamespace(feet=feet, feet_views=views), OrientOptions(level_max_deg=5.0))
    assert normal is not None


def test_the_grounds_error_counts_how_far_it_moves_when_the_views_change():
    """Rough masks: each of 6 views reads feet scattered over a metre or more, and which views fall in
    the lowest band hinges on one view; resampling the views moves the ground by decimetres. Views that
    agree to a millimetre barely move it."""
    rng = np.random.default_rng(1)
    rough = [list(rng.uniform(-3.5, -2.0, 4)) for _ in range(6)]
    assert resampled_sd(rough, 0.7, OrientOptions()) > 0.1
    clean = [list(rng.normal(0.0, 0.001, 4)) for _ in range(6)]
    assert resampled_sd(clean, 0.7, OrientOptions()) < 0.002
    assert resampled_sd(rough, 0.7, OrientOptions()) == resampled_sd(rough, 0.7, OrientOptions())
