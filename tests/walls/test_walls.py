"""Stage "walls": face lines from the wall points of a sparse cloud, within 1 cm and 1 degree."""

import json
import math

import numpy as np
import pytest

from _room_scenes import ANGLED, BOX, L_ROOM, box_room, make_scene, polygon_segments
from image2bim.errors import StageError
from image2bim.options import OrientOptions, WallOptions
from image2bim.artifacts.alignment import load_alignment
from image2bim.orient import orient_and_scale
from image2bim.stages import read_record
from image2bim.artifacts.walls import load_walls
from image2bim.walls import extract_walls
from image2bim.workspace import Workspace


def _run(scene, tmp_path, options=WallOptions()):
    ws = scene.write(Workspace(tmp_path).create())
    orient_and_scale(ws, OrientOptions(scale=1.0 / scene.a))
    return ws, extract_walls(ws, options)


def _true_in_estimate(scene, ws):
    """True face lines (start, end, normal) carried into the estimated world frame, plan metres."""
    m = load_alignment(ws).world_from_sfm
    out = []
    for s, e, n in scene.segments:
        pw = scene.sfm_from_world(np.array([[*s, 0.0], [*e, 0.0], [*(s + n), 0.0]])) @ m[:3, :3].T + m[:3, 3]
        out.append((pw[0, :2], pw[1, :2], (pw[2, :2] - pw[0, :2]) / np.linalg.norm(pw[2, :2] - pw[0, :2])))
    return out


def _match(walls, truth):
    """For each true wall, the estimated wall with the closest direction and offset."""
    pairs = []
    for s, e, n in truth:
        d = (e - s) / np.linalg.norm(e - s)

        def cost(w):
            wd = (np.array(w.end) - w.start) / w.length
            mid = (np.array(w.start) + w.end) / 2
            return (1 - abs(wd @ d)) * 100 + abs((mid - s) @ n) + 0.01 * abs((mid - (s + e) / 2) @ d)

        pairs.append((min(walls, key=cost), (s, e, n)))
    return pairs


def _check_faces(walls, truth, offset_m=0.01, angle_deg=1.0, corner_m=0.03):
    for w, (s, e, n) in _match(walls, truth):
        wd = (np.array(w.end) - w.start) / w.length
        d = (e - s) / np.linalg.norm(e - s)
        assert math.degrees(math.acos(min(1.0, abs(wd @ d)))) < angle_deg
        # Face line offset: both ends lie on the true face line.
        for p in (w.start, w.end):
            assert abs((np.array(p) - s) @ n) < offset_m
        # Corners closed: the ends are the true corners.
        ends = sorted([w.start, w.end], key=lambda p: (np.array(p) - s) @ d)
        assert np.linalg.norm(np.array(ends[0]) - s) < corner_m
        assert np.linalg.norm(np.array(ends[1]) - e) < corner_m
        # The normal points toward the cameras (into the room), on the left of start -> end.
        assert np.array(w.normal) @ n > 0.999
        assert wd[0] * w.normal[1] - wd[1] * w.normal[0] > 0.999


def test_box_room_walls_within_1_cm_and_1_degree(tmp_path):
    sc = box_room(seed=11)
    ws, res = _run(sc, tmp_path)
    assert not res.skipped and len(res.walls) == 4
    _check_faces(res.walls, _true_in_estimate(sc, ws))
    for w in res.walls:
        assert w.base_z == pytest.approx(0.0, abs=0.04) and w.height == pytest.approx(2.6, abs=0.06)
        assert 0.6 < w.confidence <= 1.0 and w.inlier_count > 500
    doc = json.loads(ws.walls_json.read_text())
    assert doc["frame"] == "world" and doc["units"] == "m"
    assert [w["id"] for w in doc["walls"]] == ["w0", "w1", "w2", "w3"]
    w0 = doc["walls"][0]
    assert set(w0) == {"id", "start", "end", "normal", "base_z", "height", "confidence", "inlier_count", "plane",
                       "height_from"}
    assert {w["height_from"] for w in doc["walls"]} == {"points"}  # no ceiling points here: the tops are the points'
    a, b, c, d = w0["plane"]
    assert c == 0.0 and [a, b] == w0["normal"]
    assert a * w0["start"][0] + b * w0["start"][1] + d == pytest.approx(0.0, abs=1e-9)
    assert load_walls(ws) == res.walls


def test_walls_reach_the_floor_and_ceiling_their_points_stop_short_of(tmp_path):
    # No wall points in the lowest and highest 0.2 m (skirting, shadow): the levels close the gap.
    sc = box_room(seed=19, ceiling=True, wall_band=(0.2, 2.4), outliers=0.0)
    ws, res = _run(sc, tmp_path)
    for w in res.walls:
        assert w.base_z == pytest.approx(0.0, abs=0.01) and w.height == pytest.approx(2.6, abs=0.01)
    _, raw = _run(sc, tmp_path / "paper", WallOptions(level_snap_m=0.0))
    for w in raw.walls:  # the paper's min/max z
        assert w.base_z > 0.15 and w.base_z + w.height < 2.45


def test_a_noisy_cloud_widens_the_face_band_to_its_measured_thickness(tmp_path):
    # With 5 cm noise the face band becomes about twice the measured thickness, and each run finds
    # each face once.
    sc = box_room(seed=21, noise=0.05)
    ws, res = _run(sc, tmp_path)
    assert 0.035 < res.counts["face_thickness_m"] < 0.05
    assert res.counts["face_band_m"] == pytest.approx(2.0 * res.counts["face_thickness_m"], abs=2e-4)
    assert res.counts["planes_found"] == res.counts["ransac_runs"] * 4
    assert res.counts["planes"] == 4 and len(res.walls) == 4
    _check_faces(res.walls, _true_in_estimate(sc, ws), offset_m=0.02, angle_deg=1.0, corner_m=0.05)


def test_a_noisy_cloud_in_the_fixed_band_gives_duplicate_planes_that_merge(tmp_path):
    # face_band_sigmas=0 keeps the 5 cm band: the points beyond it form more planes on the same
    # walls, and the runs' planes merge into one per face.
    sc = box_room(seed=21, noise=0.05)
    ws, res = _run(sc, tmp_path, WallOptions(face_band_sigmas=0.0))
    assert res.counts["face_band_m"] == 0.05
    assert res.counts["planes_found"] > res.counts["ransac_runs"] * 4
    assert res.counts["planes"] == 4 and len(res.walls) == 4
    _check_faces(res.walls, _true_in_estimate(sc, ws), offset_m=0.02, angle_deg=1.0, corner_m=0.05)


def test_l_room_gives_six_walls_with_closed_corners(tmp_path):
    sc = make_scene(polygon_segments(L_ROOM), L_ROOM, doors=[(1, 0.6, 0.9)], windows=[(4, 0.8, 1.2, 0.9, 2.1)],
                    seed=12)
    ws, res = _run(sc, tmp_path)
    assert len(res.walls) == 6
    _check_faces(res.walls, _true_in_estimate(sc, ws))
    # Each end meets another wall's end exactly: the footprint is a closed polygon.
    ends = [np.array(p) for w in res.walls for p in (w.start, w.end)]
    for i, p in enumerate(ends):
        others = [q for j, q in enumerate(ends) if j // 2 != i // 2]
        assert min(np.linalg.norm(q - p) for q in others) < 1e-6


def test_wall_off_square_is_found(tmp_path):
    sc = make_scene(polygon_segments(ANGLED), ANGLED, doors=[(0, 1.0, 0.9)], seed=13)
    ws, res = _run(sc, tmp_path)
    assert len(res.walls) == 4
    _check_faces(res.walls, _true_in_estimate(sc, ws))
    # The plan axes follow the square walls. Which of the four quarter turns is x is not fixed (the
    # dominant wall direction is found modulo 90 degrees; here it lies near 45 degrees in the sfm
    # frame, so a few hundredths of a degree of up decide), so each wall's angle off the nearer axis.
    angles = [math.degrees(math.acos(abs((np.array(w.end) - w.start) @ [1, 0]) / w.length)) for w in res.walls]
    off = [min(a, 90.0 - a) for a in angles]
    assert sorted(off)[:3] == pytest.approx([0.0, 0.0, 0.0], abs=0.5)
    assert sorted(off)[3] == pytest.approx(15.0, abs=1.0)  # the leaning one, 75 degrees off the others


def test_collinear_pieces_apart_are_separate_walls(tmp_path):
    # One facade line with a 3 m gap (say, a glazed hall between two wings): two walls.
    segs = [((0.0, 0.0), (5.0, 0.0), (0.0, -1.0)), ((8.0, 0.0), (13.0, 0.0), (0.0, -1.0)),
            ((0.0, 0.0), (0.0, 5.0), (-1.0, 0.0))]
    spots = [(x, -6.0) for x in np.linspace(-3.0, 12.0, 12)]
    sc = make_scene(segs, height=4.0, density=60, camera_spots=spots, seed=14)
    ws, res = _run(sc, tmp_path)
    truth = [(s, e, n) for s, e, n in _true_in_estimate(sc, ws)]
    assert len(res.walls) == 3
    for w, (s, e, n) in _match(res.walls, truth):
        assert w.length == pytest.approx(np.linalg.norm(e - s), abs=0.05)
        if abs(n[1]) > 0.9:  # the facade: every camera is in front of it
            assert np.array(w.normal) @ n > 0.999
    # The two wings share a line but not their ends.
    lengths = sorted(round(w.length, 1) for w in res.walls)
    assert lengths == [5.0, 5.0, 5.0]


def test_second_run_is_skipped(tmp_path):
    sc = box_room(seed=15)
    ws, first = _run(sc, tmp_path)
    mtime = ws.walls_json.stat().st_mtime_ns
    again = extract_walls(ws, WallOptions())
    assert again.skipped and again.walls == first.walls
    assert ws.walls_json.stat().st_mtime_ns == mtime
    assert read_record(ws, "walls")["counts"]["walls"] == 4
    assert not extract_walls(ws, WallOptions(corner_snap_m=0.2)).skipped


def test_no_wall_is_a_stage_error_and_writes_nothing(tmp_path):
    # Floor and doors only, no wall points.
    sc = make_scene([], BOX, camera_spots=[(3.0, 2.0), (2.0, 2.5), (4.0, 1.5)], seed=16, outliers=0.0)
    ws = sc.write(Workspace(tmp_path).create())
    orient_and_scale(ws, OrientOptions(scale=1.0 / sc.a))
    with pytest.raises(StageError, match="walls: no wall found"):
        extract_walls(ws)
    assert not ws.walls_json.exists()


def test_without_the_orient_stage_is_a_stage_error(tmp_path):
    sc = box_room(seed=17)
    ws = sc.write(Workspace(tmp_path).create())
    with pytest.raises(StageError, match="alignment.json"):
        extract_walls(ws)


def test_exterior_normals_point_out_toward_the_cameras_around_the_block(tmp_path):
    # Cameras circle a 10 x 8 m block; each also has far walls in its image, hidden behind near ones.
    block = [(0.0, 0.0), (10.0, 0.0), (10.0, 8.0), (0.0, 8.0)]
    segs = [(s, e, -n) for s, e, n in polygon_segments(block)]
    spots = [(5.0 + 14.0 * math.cos(t), 4.0 + 12.0 * math.sin(t)) for t in np.linspace(0, 2 * math.pi, 16)[:-1]]
    sc = make_scene(segs, height=6.0, density=40, camera_spots=spots, seed=18, doors=[(0, 4.0, 1.0)])
    ws, res = _run(sc, tmp_path)
    assert len(res.walls) == 4
    truth = _true_in_estimate(sc, ws)
    for w, (s, e, n) in _match(res.walls, truth):
        assert np.array(w.normal) @ n > 0.999  # outward


def test_walls_of_a_rendered_room_from_its_true_depth(tmp_path):
    """Points back-projected from the renderer's depth (what a perfect reconstruction would give)."""
    from image2bim.artifacts.cloud import LabelledCloud, write_cloud
    from image2bim.atomic import write_json
    from image2bim.geometry.camera import View, views_to_json
    from image2bim.synth.buildings import build_building
    from image2bim.synth.render import Renderer, intrinsics_for

    building = build_building("l-room", seed=3)
    K = intrinsics_for((160, 120))
    poses = building.camera_path(16)
    renderer = Renderer(building)
    rng = np.random.default_rng(0)
    pts, labels = [], []
    for pose in poses:
        frame = renderer.render(K, pose)
        idx = rng.choice(np.flatnonzero(np.isfinite(frame.depth.ravel())), 1200, replace=False)
        i, j = np.unravel_index(idx, frame.depth.shape)
        z = frame.depth[i, j]
        cam = np.stack([(j + 0.5 - K.cx) / K.fx * z, (i + 0.5 - K.cy) / K.fy * z, z], axis=1)
        pts.append((cam - pose.t) @ pose.R)
        labels.append(frame.labels[i, j])
    world = np.concatenate(pts) + rng.normal(0, 0.005, (len(poses) * 1200, 3))
    ws = Workspace(tmp_path).create()
    write_cloud(ws.cloud, LabelledCloud(world, np.zeros((len(world), 3), np.uint8), np.concatenate(labels),
                                        np.ones(len(world), np.float32)))
    write_json(ws.poses_json, views_to_json([View(f"f{k}", K, p) for k, p in enumerate(poses)], frame="world"))
    orient_and_scale(ws, OrientOptions(scale=1.0))
    res = extract_walls(ws)
    m = load_alignment(ws).world_from_sfm
    truth = []
    for w in building.gt["walls"]:
        p = np.array([[*w["start"], 0.0], [*w["end"], 0.0], [*(np.add(w["start"], w["normal"])), 0.0]])
        q = p @ m[:3, :3].T + m[:3, 3]
        truth.append((q[0, :2], q[1, :2], q[2, :2] - q[0, :2]))
    assert len(res.walls) == len(truth) == 6
    _check_faces(res.walls, truth, offset_m=0.01, angle_deg=1.0, corner_m=0.03)
    for w in res.walls:
        assert w.height == pytest.approx(building.gt["walls"][0]["height"], abs=0.05)


def test_the_same_cloud_gives_the_same_walls_json_byte_for_byte(tmp_path):
    sc = make_scene(polygon_segments(L_ROOM), L_ROOM, doors=[(1, 0.6, 0.9)], seed=31)
    first, _ = _run(sc, tmp_path / "a")
    second, _ = _run(sc, tmp_path / "b")
    assert first.walls_json.read_bytes() == second.walls_json.read_bytes()


def test_a_few_points_fewer_and_another_seed_move_no_wall_end_by_a_centimetre(tmp_path):
    """The stage's own stability: 2 % of the points dropped and another RANSAC seed, same frame."""
    from dataclasses import replace as dc_replace

    from image2bim.compare import compare_models
    from image2bim.artifacts.cloud import write_cloud

    for k, scene in enumerate([box_room(seed=41), make_scene(polygon_segments(L_ROOM), L_ROOM, seed=42),
                               make_scene(polygon_segments(ANGLED), ANGLED, seed=43)]):
        ws, base = _run(scene, tmp_path / f"base{k}")
        other = Workspace(tmp_path / f"other{k}").create()
        keep = np.random.default_rng(k).random(len(scene.cloud)) > 0.02
        write_cloud(other.cloud, scene.cloud.subset(keep))
        other.poses_json.write_bytes(ws.poses_json.read_bytes())
        other.alignment_json.write_bytes(ws.alignment_json.read_bytes())  # the same world frame
        moved = extract_walls(other, WallOptions(seed=7))
        diff = compare_models({"walls": [w.to_dict() for w in base.walls], "windows": [], "doors": []},
                              {"walls": [w.to_dict() for w in moved.walls], "windows": [], "doors": []})
        assert diff.same_layout, diff
        assert diff.wall_shift_m < 0.01, diff


def test_relief_standing_proud_of_a_wall_is_part_of_it(tmp_path):
    """A pilaster 0.2 m proud of the south wall holds a face of its own: it joins that wall, whose
    face stays on the wall's own line."""
    pilaster = ((2.0, 0.2), (3.0, 0.2), (0.0, 1.0))
    sc = make_scene(polygon_segments(BOX) + [pilaster], BOX, seed=44)
    ws, res = _run(sc, tmp_path)
    assert len(res.walls) == 4
    truth = _true_in_estimate(sc, ws)[:4]
    _check_faces(res.walls, truth)


def test_the_two_faces_of_a_thin_wall_seen_from_both_sides_are_one_wall_with_its_thickness(tmp_path):
    """A 0.15 m wall seen from both sides: one wall, its face on the better-seen side, the thickness
    between the faces (and relief rules never fold faces seen from opposite sides)."""
    faces = [((5.0, 0.0), (0.0, 0.0), (0.0, -1.0)), ((0.0, 0.15), (5.0, 0.15), (0.0, 1.0))]
    spots = [(x, y) for x in (1.0, 2.5, 4.0) for y in (-2.5, -1.5, 1.65, 2.65)]
    sc = make_scene(faces, None, camera_spots=spots, seed=45, outliers=0.0)
    ws, res = _run(sc, tmp_path)
    assert len(res.walls) == 1 and res.counts["paired"] == 1
    w = res.walls[0]
    assert w.thickness == pytest.approx(0.15, abs=0.01)
    # The other face lies a thickness behind this one, opposite the normal.
    truth = _true_in_estimate(sc, ws)
    kept = min(truth, key=lambda t: abs((np.array(w.start) - t[0]) @ t[2]))
    assert np.array(w.normal) @ kept[2] > 0.999
    assert w.length == pytest.approx(5.0, abs=0.1)


def test_a_real_like_stepped_facade_gives_its_faces_and_no_two_walls_that_cross(tmp_path):
    """Issue 13's real-photo check on a cloud like the Sceaux photos' (a public set we do not commit):
    a palace front with a pavilion standing 0.8 m proud of it, its two returns, the side walls; SfM
    noise that makes each face a slab about 10 cm thick (sigma 4 cm), 5 % stray points labelled
    wall, sparse returns, cameras only in front. There the walls used to cross each other."""
    from image2bim.evaluate.layout import crossing_walls

    front = [((0.0, 0.0), (5.0, 0.0)), ((5.0, -0.8), (9.0, -0.8)), ((9.0, 0.0), (14.0, 0.0))]
    returns = [((5.0, 0.0), (5.0, -0.8)), ((9.0, -0.8), (9.0, 0.0))]
    sides = [((0.0, 9.0), (0.0, 0.0)), ((14.0, 0.0), (14.0, 9.0))]
    segs = []
    for s, e in front + returns + sides:
        s, e = np.array(s), np.array(e)
        d = (e - s) / np.linalg.norm(e - s)
        segs.append((s, e, np.array([d[1], -d[0]])))  # outward: toward the cameras in front
    spots = [(x, -14.0 + 3.0 * math.sin(x)) for x in np.linspace(-4.0, 18.0, 12)]
    # Seed 73: without walls.layout.remove_crossings two of its walls cross (checked).
    sc = make_scene(segs, height=8.0, density=25, noise=0.04, outliers=0.05, camera_spots=spots, seed=73)
    ws, res = _run(sc, tmp_path)
    assert 0.03 < res.counts["face_thickness_m"] < 0.06  # the slab is measured, the band follows it
    doc = json.loads(ws.walls_json.read_text())
    assert crossing_walls(doc) == []
    # The three front faces, each on its true line within 3 cm and 1 degree. (Where a 0.8 m return
    # is too sparse to be found, the faces either side of it overshoot it by up to a metre and the
    # plan stays open there: four seeds of this scene lost 0, 1, 1 and 2 of the returns.)
    for w, (s, e, n) in _match(res.walls, _true_in_estimate(sc, ws)[:3]):
        d = (e - s) / np.linalg.norm(e - s)
        wd = (np.array(w.end) - w.start) / w.length
        assert math.degrees(math.acos(min(1.0, abs(wd @ d)))) < 1.0
        assert all(abs((np.array(p) - s) @ n) < 0.03 for p in (w.start, w.end))
