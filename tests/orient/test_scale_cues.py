"""Each scale cue on data with a known answer: its factor within its reported error."""

import math

import numpy as np
import pytest

from image2bim.artifacts.walls import Wall
from image2bim.geometry.camera import Pose, View, views_from_json
from image2bim.labels import CEILING, FLOOR, WALL
from image2bim.options import OrientOptions
from image2bim.orient.ceiling import ceiling_cue, level
from image2bim.orient.geo import enu, gps_cue, metric_poses_cue, read_gps, robust_similarity
from image2bim.orient.known import known_distance_cue, known_length_cue


def _room_points(rng, a=0.37, height=2.7, n=3000, clutter=300):
    """Floor and ceiling points of a room (sfm units: ``a`` per metre), with clutter labelled floor."""
    floor = np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 4, n), rng.normal(0, 0.01, n)])
    ceiling = np.column_stack([rng.uniform(0, 5, n), rng.uniform(0, 4, n), rng.normal(height, 0.01, n)])
    chairs = np.column_stack([rng.uniform(1, 2, clutter), rng.uniform(1, 2, clutter), rng.uniform(0.3, 0.8, clutter)])
    pts = np.concatenate([floor, ceiling, chairs]) * a
    labels = np.concatenate([np.full(n, FLOOR), np.full(n, CEILING), np.full(clutter, FLOOR)]).astype(np.uint8)
    return pts, labels


def test_ceiling_height_gives_the_scale_and_clutter_does_not_pull_the_floor():
    pts, labels = _room_points(np.random.default_rng(1))
    cue, why = ceiling_cue(pts, labels, 2.7, OrientOptions())
    assert why == "" and cue.name == "ceiling_height"
    assert cue.factor == pytest.approx(1 / 0.37, rel=0.001)
    # Many points: the error is the flatness floor, 5 mm per level over 2.7 m.
    assert cue.relative_uncertainty == pytest.approx(math.hypot(0.005, 0.005) / 2.7, rel=0.02)
    assert cue.detail["floor_points"] == 3000  # the chairs are not floor
    z, se, n = level(np.array([0.0, 0.01, -0.01, 0.02, 5.0]))
    assert abs(z) < 0.01 and n == 4


def test_no_ceiling_points_is_one_line_naming_the_cue():
    pts, labels = _room_points(np.random.default_rng(2))
    labels[labels == CEILING] = WALL
    cue, why = ceiling_cue(pts, labels, 2.7, OrientOptions())
    assert cue is None and why.startswith("ceiling height: 3300 floor and 0 ceiling points")


def _wall(wid, start, end, normal):
    return Wall(wid, start, end, normal, 0.0, 2.6, 0.9, 300, (normal[0], normal[1], 0.0, 0.0))


def test_known_length_and_distance_measured_on_the_walls():
    """Walls in world units of 2 per sfm unit; the room is really 6.2 m by 4.4 m: in world units 6.0 x 4.0."""
    walls = [_wall("w0", (0.0, 0.0), (6.0, 0.0), (0.0, 1.0)), _wall("w1", (6.0, 0.0), (6.0, 4.0), (-1.0, 0.0)),
             _wall("w2", (6.0, 4.0), (0.0, 4.0), (0.0, -1.0)), _wall("w3", (0.0, 4.0), (0.0, 0.0), (1.0, 0.0))]
    opts = OrientOptions()
    cue, lines = known_length_cue(walls, (("w0", 6.2), ("W9", 3.0)), 2.0, opts)
    assert cue.factor == pytest.approx(6.2 / 3.0) and lines[0].startswith("known length: no wall 'W9'")
    assert cue.relative_uncertainty == pytest.approx(math.hypot(0.005, math.sqrt(2) * 0.01) / 6.2)
    cue, lines = known_distance_cue(walls, (("w0", "w2", 4.4), ("w0", "w1", 6.0)), 2.0, opts)
    assert cue.factor == pytest.approx(4.4 / 2.0) and "not parallel" in lines[0]
    assert cue.detail["measured"][0]["walls"] == ["w0", "w2"]


def _similarity_views(rng, a, R, t, n=30):
    """Views whose centres are x_sfm = a R x_metric + t of a helix of metric centres."""
    k = np.linspace(0, 4 * np.pi, n)
    metric = np.column_stack([10 * np.cos(k), 10 * np.sin(k), 2 + k])
    sfm = a * metric @ R.T + t
    from image2bim.geometry.camera import Intrinsics

    K = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)
    return metric, [View(f"frame_{i:04d}", K, Pose(np.eye(3), -c)) for i, c in enumerate(sfm)]


def test_a_capture_apps_metric_poses_give_the_scale(tmp_path):
    import json

    from scipy.spatial.transform import Rotation

    from image2bim.synth.extras import metric_transforms

    rng = np.random.default_rng(3)
    R = Rotation.random(random_state=4).as_matrix()
    metric, views = _similarity_views(rng, 0.37, R, np.array([1.0, -2.0, 0.5]))
    path = tmp_path / "transforms.json"
    poses = [Pose(np.eye(3), -c) for c in metric]
    path.write_text(json.dumps(metric_transforms([v.name for v in views], poses, rng)))
    cue, why = metric_poses_cue(views, path, OrientOptions())
    assert why == "" and cue.detail["used"] == 30
    assert abs(cue.factor * 0.37 - 1.0) < 2 * cue.relative_uncertainty  # 1 cm noise on a 10 m helix
    assert cue.relative_uncertainty < 0.001


def test_gps_exif_round_trips_and_gives_the_scale_and_a_georeference(tmp_path):
    from PIL import Image
    from scipy.spatial.transform import Rotation

    from image2bim.synth.extras import GPS_ORIGIN, gps_exif

    rng = np.random.default_rng(5)
    R = Rotation.random(random_state=6).as_matrix()
    metric, views = _similarity_views(rng, 0.05, R, np.zeros(3), n=60)
    exifs, heading = gps_exif([Pose(np.eye(3), -c) for c in metric], rng)
    images = {}
    for v, exif in zip(views, exifs):
        images[v.name] = tmp_path / f"{v.name}.jpg"
        Image.new("RGB", (8, 8)).save(images[v.name], exif=exif)
    lat, lon, alt = read_gps(images[views[0].name])
    back = enu([read_gps(p) for p in images.values()], GPS_ORIGIN)
    c, s = math.cos(math.radians(heading)), math.sin(math.radians(heading))
    true_enu = metric @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    assert np.sqrt(np.mean(np.sum((back - true_enu) ** 2, axis=1))) < 4.0  # 1, 1, 2 m of noise
    cue, why, georef = gps_cue(views, images, OrientOptions())
    assert why == "" and cue.name == "gps"
    assert abs(cue.factor * 0.05 - 1.0) < 2 * cue.relative_uncertainty
    assert georef["origin"]["lat"] == pytest.approx(lat) and np.asarray(georef["enu_from_sfm"]).shape == (4, 4)
    few, why, _ = gps_cue(views, {views[0].name: images[views[0].name]}, OrientOptions())
    assert few is None and why.startswith("gps: 1 of 60 registered photos carry a GPS position")


def test_a_similarity_fit_sets_aside_a_wild_position():
    rng = np.random.default_rng(7)
    src = rng.normal(0, 5, (20, 3))
    dst = 2.0 * src + 1.0 + rng.normal(0, 0.01, (20, 3))
    dst[4] += 30.0
    fit = robust_similarity(src, dst)
    assert not fit.kept[4] and fit.kept.sum() == 19 and fit.scale == pytest.approx(2.0, rel=1e-3)


def test_printed_markers_in_a_rendered_room_give_the_scale(tmp_path):
    """Markers of 0.25 m rendered on the walls, seen by the true cameras (the "sfm" frame is the
    world: factor 1): the scale within twice its reported error."""
    from image2bim.orient.markers import marker_cue
    from image2bim.synth import render_scene

    res = render_scene("room", tmp_path / "scene", seed=8, images=24, size=(640, 480), markers=4, marker_size_m=0.25)
    views = views_from_json(__import__("json").loads(res.poses_json.read_text()))
    images = {p.stem: p for p in res.images}
    cue, why = marker_cue(views, images, 0.25, OrientOptions())
    assert why == "" and len(cue.detail["markers"]) >= 2
    assert abs(cue.factor - 1.0) < 2 * cue.relative_uncertainty and cue.relative_uncertainty < 0.01
    none, why = marker_cue(views, images, 0.25, OrientOptions(marker_dictionary="DICT_6X6_250"))
    assert none is None and why == "marker: no DICT_6X6_250 marker found in 24 views"


def _antialiased_marker(cells, centre, side_px, angle, shape=(90, 90), supersample=4):
    """A grey image of a marker (``cells`` as ``synth.extras.marker_cells``, white margin included)
    whose black square is ``side_px`` wide, turned by ``angle`` radians, each pixel the mean of
    ``supersample``² point samples as a camera's pixel integrates light; and the black square's true
    corners (COLMAP pixels, centres at +0.5)."""
    n = len(cells)
    sheet = side_px * n / (n - 2)
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    acc = np.zeros(shape)
    for k in range(supersample ** 2):
        dx, dy = (k % supersample + 0.5) / supersample, (k // supersample + 0.5) / supersample
        xx, yy = np.meshgrid(np.arange(shape[1]) + dx, np.arange(shape[0]) + dy)
        q = (np.stack([xx.ravel() - centre[0], yy.ravel() - centre[1]]).T @ rot) / sheet * n + n / 2
        inside = (q >= 0).all(axis=1) & (q < n).all(axis=1)
        value = np.full(len(q), 138.0)  # the wall around the sheet
        cell = np.clip(np.floor(q[inside]).astype(int), 0, n - 1)
        value[inside] = np.where(cells[cell[:, 1], cell[:, 0]] > 0, 206.0, 11.0)
        acc += value.reshape(shape)
    square = (np.array([[1, 1], [n - 1, 1], [n - 1, n - 1], [1, n - 1]], float) - n / 2) / n * sheet
    return (acc / supersample ** 2 + 0.5).astype(np.uint8), square @ rot.T + centre


def test_a_small_blurred_marker_is_measured_at_its_edges_not_inside_them():
    """16 px per edge, antialiased, turned up to 0.3 rad: the edges found give the square's size
    within 0.15 % in every view and its worst corner within 0.12 px in the median (profiles laid
    once across OpenCV's inward corners read 0.7 % small, corners 0.29 px off; profiles half a cell
    long over the middle 60 % of each side, 0.21 % and 0.16 px)."""
    from image2bim.orient.markers import detect
    from image2bim.synth.extras import marker_cells

    rng = np.random.default_rng(3)
    errors, corner_errors = [], []
    for _ in range(12):
        img, truth = _antialiased_marker(marker_cells(0), 45 + rng.uniform(-1, 1, 2), 16.0, rng.uniform(-0.3, 0.3))
        found = detect(img, "DICT_4X4_50").get(0)
        if found is None:  # OpenCV's own detection misses some small turned markers
            continue
        truth = truth[[int(np.argmin(np.linalg.norm(truth - c, axis=1))) for c in found]]
        side = np.mean([np.linalg.norm(found[(k + 1) % 4] - found[k]) for k in range(4)])
        true_side = np.mean([np.linalg.norm(truth[(k + 1) % 4] - truth[k]) for k in range(4)])
        errors.append(side / true_side - 1.0)
        corner_errors.append(np.max(np.linalg.norm(found - truth, axis=1)))
    assert len(errors) >= 8 and np.max(np.abs(errors)) < 0.0015 and np.median(corner_errors) < 0.12
