"""Walls from where the label masks meet the floor and the ceiling (issue 14), with known answers.

A box room's masks (``box_room.py``: 6 x 4 x 2.7 m, exact projections) and a plain room rendered by
the project's renderer (``image2bim.synth``) with its true poses: blank walls, so the cloud holds no
wall points and every wall must come from the masks.
"""

import json
import math
import shutil
from dataclasses import replace

import cv2
import numpy as np
import pytest

import box_room as br
from image2bim.artifacts.cloud import LabelledCloud, write_cloud
from image2bim.artifacts.walls import Wall, load_floor_lines, load_fusion, load_walls
from image2bim.atomic import write_json
from image2bim.geometry.camera import Pose, View, views_to_json
from image2bim.geometry.plan import footprint, overlap_cells
from image2bim.labels import CEILING, FLOOR, WALL
from image2bim.options import WallOptions
from image2bim.walls import extract_walls
from image2bim.geometry.contacts import contact_pixels
from image2bim.walls.boundaries import lift
from image2bim.walls.fuse import fuse_walls
from image2bim.workspace import Workspace

#: A cupboard against wall w1 (x = 6), label 0: it hides w1's foot over y 2.6-3.4.
CUPBOARD = ((5.4, 2.6, 0.0), (5.9, 3.4, 0.8))


def _floor_cloud(poly, n=400, seed=0) -> LabelledCloud:
    """Floor points only (blank walls give SfM none), world frame."""
    rng = np.random.default_rng(seed)
    lo, hi = np.min(poly, axis=0), np.max(poly, axis=0)
    xy = rng.uniform(lo + 0.3, hi - 0.3, (n, 2))
    pts = np.column_stack([xy, rng.normal(0.0, 0.005, n)])
    return LabelledCloud(pts, np.full((n, 3), 128, np.uint8), np.full(n, FLOOR, np.uint8), np.ones(n, np.float32))


def _box_faces(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    c = np.array([[x, y, z] for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)], float)
    return [c[[0, 1, 3, 2]], c[[4, 5, 7, 6]], c[[0, 1, 5, 4]], c[[2, 3, 7, 6]], c[[0, 2, 6, 4]], c[[1, 3, 7, 5]]]


def _box_workspace(tmp_path, cloud: LabelledCloud, cupboard=False, extra_views=()):
    ws = Workspace(tmp_path).create()
    m = br.similarity()
    br.write_alignment(ws, m)
    views = br.world_views() + list(extra_views)
    write_json(ws.poses_json, views_to_json([br.to_sfm_view(v, m) for v in views]))
    write_cloud(ws.cloud, cloud.transformed(np.linalg.inv(m)))
    ws.masks.mkdir(parents=True, exist_ok=True)
    for v in views:
        mask = br.render_mask(v)
        if cupboard:
            for face in _box_faces(*CUPBOARD):
                br._fill(mask, face, v, 0)
        cv2.imwrite(str(ws.mask_path(v.name)), mask)
    return ws, views


def _offset_errors(walls, truth):
    """Per true wall (start, end, inward normal): |offset error| of the parallel found face, metres."""
    out = []
    for s, e, n in truth:
        s, n = np.array(s, float), np.array(n, float)
        cands = [w for w in walls if np.array(w.normal) @ n > math.cos(math.radians(1.0))]
        assert cands, f"no wall found along {s.tolist()} -> {np.array(e).tolist()}"
        out.append(min(abs(float((0.5 * (np.array(w.start) + np.array(w.end)) - s) @ n)) for w in cands))
    return np.array(out)


def test_blank_box_room_walls_from_the_floor_line(tmp_path):
    ws, _ = _box_workspace(tmp_path, _floor_cloud(np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float)))
    res = extract_walls(ws)
    walls = load_walls(ws)
    assert len(walls) == 4
    err = _offset_errors(walls, [(s, e, n) for _, s, e, n in br.WALLS])
    assert err.max() < 0.01, err
    for w in walls:
        assert "floor_line" in w.sources and "points" not in w.sources
        assert w.views >= 2 and 0.0 < w.offset_se < 0.01
        # Corners closed on the true corners (exact masks: within 2 cm).
        for p in (w.start, w.end):
            assert min(math.dist(p, c) for c in ((0, 0), (6, 0), (6, 4), (0, 4))) < 0.02
        # The head seen against the ceiling gives the height.
        if w.height_from == "ceiling_line":
            assert abs(w.height - br.ROOM_H) < 0.02
    assert sum(w.height_from == "ceiling_line" for w in walls) >= 3
    assert res.counts["sources"]["floor_line"] == 4 and res.counts["sources"]["points"] == 0
    assert res.counts["boundaries"]["seconds"] > 0
    # Each view's floor contacts are kept for plan.png: every one lies on a wall of the box (exact masks).
    lines = load_floor_lines(ws)
    assert len(lines) >= 8
    for a, b in lines:
        for p in (a, b):
            assert min(abs(p[0]), abs(p[0] - 6), abs(p[1]), abs(p[1] - 4)) < 0.02, (a, b)


def _with_seams(ws, views):
    """Each view's mask with 2 pixels of background between every wall and the ceiling, one taken from
    each side (what separate detectors' masks leave)."""
    ring = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    for v in views:
        mask = cv2.imread(str(ws.mask_path(v.name)), cv2.IMREAD_UNCHANGED)
        wall, other = (mask == WALL).astype(np.uint8), (mask == CEILING).astype(np.uint8)
        mask[((wall > 0) & (cv2.dilate(other, ring) > 0)) | ((other > 0) & (cv2.dilate(wall, ring) > 0))] = 0
        cv2.imwrite(str(ws.mask_path(v.name)), mask)


def test_a_thin_seam_of_background_under_the_ceiling_still_gives_the_walls_heads(tmp_path):
    ws, views = _box_workspace(tmp_path, _floor_cloud(np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float)))
    _with_seams(ws, views)
    # No wall pixel touches a ceiling pixel any more: every top is the ceiling plane of the cloud
    # (none here), or a lower bound.
    extract_walls(ws, replace(WallOptions(), boundary_seam_share=0.0))
    assert not any(w.height_from == "ceiling_line" for w in load_walls(ws))
    extract_walls(ws)  # 1 % of 240 px: seams up to 2.4 pixels wide are closed
    walls = load_walls(ws)
    err = _offset_errors(walls, [(s, e, n) for _, s, e, n in br.WALLS])
    assert len(walls) == 4 and err.max() < 0.01, err  # 4 mm here
    assert sum(w.height_from == "ceiling_line" for w in walls) >= 3
    for w in walls:
        assert abs(w.height - br.ROOM_H) < 0.01, (w.id, w.height)


def test_a_palette_without_a_floor_class_reads_the_feet_over_background_and_not_a_cupboards_top(tmp_path):
    # The paper's interior palette: floor, ceiling and the cupboard against w1 are all background. The
    # cloud's floor points are background too; the cupboard's top edge against w1 lifts onto the floor
    # behind w1, and its views see it through w1.
    from image2bim.artifacts.frames import Frame, FrameList, write_frames
    from image2bim.labels import BACKGROUND

    poly = np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float)
    cloud = _floor_cloud(poly)
    cloud = LabelledCloud(cloud.points, cloud.colors, np.full(len(cloud), BACKGROUND, np.uint8), cloud.confidence)
    ws, views = _box_workspace(tmp_path, cloud, cupboard=True)
    for v in views:
        mask = cv2.imread(str(ws.mask_path(v.name)), cv2.IMREAD_UNCHANGED)
        mask[np.isin(mask, (FLOOR, CEILING))] = BACKGROUND
        cv2.imwrite(str(ws.mask_path(v.name)), mask)
    frames = [Frame(v.name, tmp_path / f"{v.name}.jpg", br.K.width, br.K.height) for v in views]
    write_frames(ws, FrameList(frames, str(tmp_path), "folder", str(ws.masks), "paper-interior"))
    res = extract_walls(ws)
    walls = load_walls(ws)
    err = _offset_errors(walls, [(s, e, n) for _, s, e, n in br.WALLS])
    assert len(walls) == 4 and err.max() < 0.01, err
    assert res.counts["boundaries"]["floor_z"] == pytest.approx(0.0, abs=0.005)  # the background floor's
    assert res.counts["boundaries"]["behind_walls"] >= 1
    for w in walls:  # closed on the true corners: the cupboard's top did not end w1 at the cupboard
        for p in (w.start, w.end):
            assert min(math.dist(p, c) for c in ((0, 0), (6, 0), (6, 4), (0, 4))) < 0.03, (w.id, p)


def test_a_palette_room_whose_points_left_out_an_oblique_face_reads_the_feet_over_background(tmp_path):
    """Seed 0's angled room in the paper's palette: its slanted wall had too few points to be kept as
    an oblique face and the floor class that would show its foot does not exist, so it came out open
    (IoU 0). A face left out that way makes the walls read the feet over background, as a blank
    room's do; any other drop, or masks with a floor class, keep the floor label."""
    from image2bim.artifacts.alignment import load_world_cloud, load_world_views
    from image2bim.artifacts.frames import Frame, FrameList, write_frames
    from image2bim.labels import BACKGROUND
    from image2bim.walls import _foot_label
    from image2bim.walls.layout import OFF_DIRECTIONS

    floor = _floor_cloud(np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float))
    cloud = LabelledCloud(floor.points, floor.colors, np.full(len(floor), BACKGROUND, np.uint8), floor.confidence)
    ws, views = _box_workspace(tmp_path, cloud)
    frames = [Frame(v.name, tmp_path / f"{v.name}.jpg", br.K.width, br.K.height) for v in views]
    walls = [Wall("w0", (0.0, 0.0), (6.0, 0.0), (0.0, 1.0), 0.0, 2.5, 0.9, 500, (0.0, 1.0, 0.0, 0.0))]
    oblique = [{"start": [6.0, 0.0], "end": [5.0, 4.0],
                "reason": f"direction 76.0 degrees {OFF_DIRECTIONS} and its faces hold fewer than ..."}]
    other = [{"start": [0.0, 4.0], "end": [1.0, 4.0], "reason": "lower than min_wall_height_m"}]
    world, seen, none = load_world_cloud(ws), load_world_views(ws), np.zeros((0, 3))
    for label_format, dropped, expected in (("paper-interior", oblique, BACKGROUND), ("paper-interior", other, FLOOR),
                                            ("paper-interior", [], FLOOR), ("ids", oblique, FLOOR)):
        write_frames(ws, FrameList(frames, str(tmp_path), "folder", str(ws.masks), label_format))
        foot, under = _foot_label(ws, world, seen, walls, none, WallOptions(), dropped)
        assert foot == expected, (label_format, dropped)
        if foot == BACKGROUND:  # the background points on the floor give its level
            assert len(under) == len(cloud) and np.abs(under[:, 2]).max() < 0.03


def test_occluded_foot_is_no_contact(tmp_path):
    ws, views = _box_workspace(tmp_path, _floor_cloud(np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float)),
                               cupboard=True)
    options = WallOptions()
    near_cupboard = 0
    for v in views:
        mask = cv2.imread(str(ws.mask_path(v.name)), cv2.IMREAD_UNCHANGED)
        px, _ = contact_pixels(mask, v, WALL, FLOOR, options.boundary_clear_px, options.boundary_max_tilt_deg)
        if not len(px):
            continue
        # No contact has a pixel of another label within boundary_clear_px.
        other = (mask != WALL) & (mask != FLOOR)
        dist = cv2.distanceTransform((~other).astype(np.uint8), cv2.DIST_L2, 3)
        r = np.clip(np.floor(px).astype(int), 0, [mask.shape[1] - 1, mask.shape[0] - 1])
        assert dist[r[:, 1], r[:, 0]].min() > options.boundary_clear_px - 1
        xy, sigma = lift(v, px, 0.0, options)
        near_cupboard += int(np.sum((np.abs(xy[:, 0] - 6.0) < 0.05) & (xy[:, 1] > 2.6) & (xy[:, 1] < 3.4)))
        # Every contact lies on a true wall's foot within its pixel's footprint on the floor (exact
        # masks; sigma is half a pixel's): 1 cm near, 6 cm at 4.5 m.
        d = np.min([np.abs((xy - np.array(s)) @ np.array(n)) for _, s, _, n in br.WALLS], axis=0)
        assert np.all(d <= 2.0 * sigma + 1e-3)
    assert near_cupboard == 0
    extract_walls(ws)
    err = _offset_errors(load_walls(ws), [(s, e, n) for _, s, e, n in br.WALLS])
    assert err.max() < 0.01, err


def test_rolled_camera_reads_the_contact_along_its_up():
    # Looking at w0 with the camera rolled 90 degrees: world up is the image's -x, so the contacts
    # come from horizontal neighbours; a naive top-to-bottom scan would find none.
    view = View("rolled", br.K, Pose.look_at((3.0, 3.0, 1.4), (3.0, 0.0, 1.2), up=(1.0, 0.0, 0.0)))
    upright = View("upright", br.K, Pose.look_at((3.0, 3.0, 1.4), (3.0, 0.0, 1.2)))
    options = WallOptions()
    counts = {}
    for v in (view, upright):
        mask = br.render_mask(v)
        px, _ = contact_pixels(mask, v, WALL, FLOOR, options.boundary_clear_px, options.boundary_max_tilt_deg)
        xy, _ = lift(v, px, 0.0, options)
        on_w0 = np.abs(xy[:, 1]) < 0.02
        counts[v.name] = int(on_w0.sum())
        assert on_w0.mean() > 0.99
    assert counts["rolled"] > 100 and counts["upright"] > 100


def test_a_ceiling_contact_seen_from_above_and_a_floor_contact_seen_from_below_are_no_contacts():
    """A drone over a flat roof sees the roof meet the parapet's inner face: no wall head, no wall."""
    h, w = br.K.height, br.K.width
    head = np.full((h, w), WALL, np.uint8)
    head[: h // 2] = CEILING  # a ceiling-over-wall edge across the image's middle row
    foot = np.full((h, w), FLOOR, np.uint8)
    foot[: h // 2] = WALL
    up = View("up", br.K, Pose.look_at((3.0, 3.0, 1.4), (3.0, 0.0, 2.6)))  # the middle row's rays rise
    down = View("down", br.K, Pose.look_at((3.0, 3.0, 4.0), (3.0, 0.0, 2.8)))  # they fall
    options = WallOptions()

    def count(mask, v, upper, lower, looking):
        return len(contact_pixels(mask, v, upper, lower, options.boundary_clear_px, options.boundary_max_tilt_deg,
                                  looking)[0])

    assert count(head, up, CEILING, WALL, 1) == count(head, up, CEILING, WALL, 0) > w // 2
    assert count(head, down, CEILING, WALL, 1) == 0 < count(head, down, CEILING, WALL, 0)
    assert count(foot, down, WALL, FLOOR, -1) == count(foot, down, WALL, FLOOR, 0) > w // 2
    assert count(foot, up, WALL, FLOOR, -1) == 0


def _wall(rho, se, n=(0.0, 1.0), x=(0.0, 4.0), sources=("floor_line",), views=5, height_from="ceiling"):
    n = np.array(n, float)
    a, b = np.array([x[0], rho]), np.array([x[1], rho])
    return Wall("", tuple(a), tuple(b), tuple(n), 0.0, 2.6, 0.9, 500, (n[0], n[1], 0.0, -rho), None,
                sources, views, se, height_from)


def test_fusion_by_inverse_variance_and_the_smaller_error_when_they_disagree():
    rng = np.random.default_rng(0)
    # Point face at y = 1.000 with 2,000 points of 1 cm scatter: se 0.01 / sqrt(2000) = 0.22 mm, so
    # the boundary_min_se_m floor (3 mm) holds.
    pts = np.column_stack([rng.uniform(0, 4, 2000), 1.0 + rng.normal(0, 0.01, 2000), rng.uniform(0, 2.5, 2000)])
    point = Wall("", (0.0, 1.0), (4.0, 1.0), (0.0, 1.0), 0.0, 2.6, 0.9, 2000, (0.0, 1.0, 0.0, -1.0))
    options = WallOptions()
    walls, records = fuse_walls([point], [_wall(1.006, 0.003, x=(-0.5, 4.0))], pts, options)
    assert len(walls) == 1 and records[0]["kept"] == "both"
    w = walls[0]
    # Equal errors: the mean of 1.000 and 1.006, error 3 mm / sqrt(2).
    assert abs(-w.plane[3] - 1.003) < 2e-4 and abs(w.offset_se - 0.003 / math.sqrt(2)) < 1e-4
    assert w.sources == ("points", "floor_line") and w.views == 5
    assert abs(w.start[0] + 0.5) < 1e-9  # the mask line's extent
    # 9 cm apart with 3 mm errors: 21 sigmas; the smaller error is kept.
    walls, records = fuse_walls([point], [_wall(1.09, 0.002)], pts, options)
    assert records[0]["kept"] == "lines" and abs(-walls[0].plane[3] - 1.09) < 1e-9
    assert records[0]["sigmas"] > 15
    # A face of the other side, or another line, is not fused: both kept.
    walls, records = fuse_walls([point], [_wall(3.0, 0.003)], pts, options)
    assert len(walls) == 2 and not records


def test_a_foot_the_masks_saw_on_the_floor_is_the_fused_walls_foot():
    """An L-room's inner wall whose points stop 0.48 m above the floor (beyond level_snap_m): its floor
    line stands it on the floor, and its ceiling line gives its head. Without a floor line the points'
    foot stays."""
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 4, 500), 1.0 + rng.normal(0, 0.01, 500), rng.uniform(0.48, 2.3, 500)])
    point = Wall("", (0.0, 1.0), (4.0, 1.0), (0.0, 1.0), 0.48, 1.82, 0.9, 500, (0.0, 1.0, 0.0, -1.0), offset_se=0.003)
    seen = _wall(1.002, 0.003, sources=("floor_line", "ceiling_line"), height_from="ceiling_line")
    (w,), _ = fuse_walls([point], [replace(seen, height=2.8)], pts, WallOptions())
    assert w.base_z == 0.0 and abs(w.height - 2.8) < 1e-9
    (w,), _ = fuse_walls([point], [replace(seen, height=2.8, sources=("ceiling_line",))], pts, WallOptions())
    assert w.base_z == 0.48 and abs(w.height - 2.32) < 1e-9


def test_textured_box_room_unchanged_by_the_lines(tmp_path):
    walls_cloud = br.labelled_cloud_world(seed=1, far_cluster=False)
    floor = _floor_cloud(np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float), n=300, seed=2)
    cloud = LabelledCloud(*(np.concatenate([getattr(walls_cloud, k), getattr(floor, k)])
                            for k in ("points", "colors", "labels", "confidence")))
    ws_a, _ = _box_workspace(tmp_path / "a", cloud)
    ws_b = Workspace(tmp_path / "b")
    shutil.copytree(ws_a.root, ws_b.root)
    extract_walls(ws_a, WallOptions(boundaries=False))
    extract_walls(ws_b)
    a, b = load_walls(ws_a), load_walls(ws_b)
    assert len(a) == len(b) == 4
    assert all("points" in w.sources and "floor_line" in w.sources for w in b)
    assert len(load_fusion(ws_b)) == 4

    def outline(ws_walls):
        return footprint(np.array([w.start for w in ws_walls]), np.array([w.end for w in ws_walls])).polygons

    n_a, n_b, n_ab, _ = overlap_cells(outline(a), outline(b), 0.005, 20_000_000)
    assert n_a > 0 and n_ab / (n_a + n_b - n_ab) >= 0.999
    # Both within 1 cm of the truth; the fused ones no farther off than 5 mm more.
    truth = [(s, e, n) for _, s, e, n in br.WALLS]
    ea, eb = _offset_errors(a, truth), _offset_errors(b, truth)
    assert eb.max() < 0.01 and (eb - ea).max() < 0.005, (ea, eb)


def test_a_blank_room_with_points_on_one_wall_finds_the_walls_square_to_it(tmp_path):
    """Only w0 has points (its face is the only point face, and its direction the only one the points
    give); the other walls are blank. The masks' walls across w0 are found too: given only w0's
    direction, their floor lines had none to snap to, and the room came out open (a plain room with
    noisy masks: two walls, IoU 0)."""
    walls_cloud = br.labelled_cloud_world(seed=1, far_cluster=False)
    on_w0 = (walls_cloud.labels == WALL) & (np.abs(walls_cloud.points[:, 1]) < 0.05)
    floor = _floor_cloud(np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float), n=300, seed=2)
    cloud = LabelledCloud(*(np.concatenate([getattr(walls_cloud, k)[on_w0], getattr(floor, k)])
                            for k in ("points", "colors", "labels", "confidence")))
    ws, _ = _box_workspace(tmp_path, cloud)
    res = extract_walls(ws)
    walls = load_walls(ws)
    assert res.counts["sources"]["points"] == 1 and len(walls) == 4
    err = _offset_errors(walls, [(s, e, n) for _, s, e, n in br.WALLS])
    assert err.max() < 0.01, err


def test_rendered_plain_room_every_wall_from_the_masks(plain_room, tmp_path):
    gt = json.loads((plain_room.out_dir / "gt_bim.json").read_text())
    ws = Workspace(tmp_path).create()
    shutil.copy(plain_room.out_dir / "poses.json", ws.poses_json)  # true poses, world frame
    shutil.copytree(plain_room.out_dir / "masks", ws.masks)
    br.write_alignment(ws, np.eye(4))
    poly = np.array([w["start"] for w in gt["walls"]], float)
    write_cloud(ws.cloud, _floor_cloud(poly))
    res = extract_walls(ws)
    walls = load_walls(ws)
    truth = [(w["start"], w["end"], w["normal"]) for w in gt["walls"]]
    err = _offset_errors(walls, truth)
    assert len(walls) == len(gt["walls"]) == 4
    assert err.max() < 0.005, err  # true poses and masks: under a millimetre here
    # The corners closed where the lines meet, within 3 cm; in 16 frames the foot of one wall is
    # hidden for 2.2 m next to a corner (furniture, the door), more than corner_extend_m, so that
    # end stays where the wall was last seen.
    corners = [np.array(w["start"]) for w in gt["walls"]]
    at_corner = [min(math.dist(p, c) for c in corners) for w in walls for p in (w.start, w.end)]
    assert sum(d < 0.03 for d in at_corner) >= 7, at_corner
    for w in walls:
        assert w.views >= 2 and w.offset_se < 0.01
    assert res.counts["boundaries"]["floor_pieces"] >= 8


def test_thin_wall_point_face_turned_to_the_side_the_masks_see():
    # A partition 0.10 m thick at x = 0 .. 0.10: its points from both sides fitted one face at x = 0.10
    # facing -x; the masks see x = 0 from the -x side and x = 0.10 from the +x side.
    rng = np.random.default_rng(1)
    pts = np.column_stack([0.10 + rng.normal(0, 0.01, 500), rng.uniform(0, 4, 500), rng.uniform(0, 2.5, 500)])
    point = Wall("", (0.10, 4.0), (0.10, 0.0), (-1.0, 0.0), 0.0, 2.6, 0.9, 500, (-1.0, 0.0, 0.0, 0.10))
    left = _wall(0.0, 0.003, n=(-1.0, 0.0))
    left = replace(left, start=(0.0, 4.0), end=(0.0, 0.0), plane=(-1.0, 0.0, 0.0, 0.0))
    right = replace(_wall(0.10, 0.003, n=(1.0, 0.0)), start=(0.10, 0.0), end=(0.10, 4.0), plane=(1.0, 0.0, 0.0, -0.10))
    walls, records = fuse_walls([point], [left, right], pts, WallOptions())
    assert records[0]["kept"] == "lines" and "other side" in records[0]["why"]
    faces = sorted((round(w.normal[0]), round(-w.plane[3] * w.normal[0], 4), w.sources) for w in walls)
    # The turned point face fused with the +x side's line; the -x side's line stays its own face.
    assert faces == [(-1, 0.0, ("floor_line",)), (1, pytest.approx(0.10, abs=0.004), ("points", "floor_line"))]


def test_an_end_trimmed_onto_a_line_is_no_crossing():
    # b starts a rounding error past a's line: trimming it there changes nothing, so it must not count
    # as a crossing (0 < u < 1 did: remove_crossings looped for ever on the apartment).
    a = Wall("a", (-5.0, -3.2079), (5.0928, -3.212), (0.0, 1.0), 0.0, 2.6, 0.9, 900, (0.0, 1.0, 0.0, 3.21))
    on_a = np.array(a.start) + 0.49 * (np.array(a.end) - np.array(a.start))
    start = on_a - np.array([0.0, 1e-15])
    b = Wall("b", tuple(start), (float(start[0]), 3.2108), (1.0, 0.0), 0.0, 2.6, 0.9, 800, (1.0, 0.0, 0.0, 0.07))
    r, q = np.array(a.end) - np.array(a.start), np.array(b.end) - start
    u = float(((start - np.array(a.start))[0] * r[1] - (start - np.array(a.start))[1] * r[0])
              / (r[0] * q[1] - r[1] * q[0]))
    assert 0.0 < u < 1e-9  # what the old test took for a crossing
    from image2bim.walls.layout import _crossing, remove_crossings
    assert _crossing(a, b) is None
    walls, dropped = remove_crossings([a, b], WallOptions())
    assert len(walls) == 2 and not dropped
    assert _crossing(a, replace(b, start=(float(start[0]), -3.5))) is not None


def test_boundary_walls_are_repeatable(tmp_path):
    poly = np.array([[0, 0], [6, 0], [6, 4], [0, 4]], float)
    ws_a, _ = _box_workspace(tmp_path / "a", _floor_cloud(poly))
    ws_b, _ = _box_workspace(tmp_path / "b", _floor_cloud(poly))
    extract_walls(ws_a)
    extract_walls(ws_b)
    assert ws_a.walls_json.read_bytes() == ws_b.walls_json.read_bytes()


def test_rendered_plain_room_with_mask_noise(plain_room, tmp_path):
    # The bench's mask noise 0.2: wall regions eroded or dilated by up to 2 px here (320 x 240) in each
    # view, openings missed, false blobs. The views whose foot moved farthest are set aside.
    from image2bim.segment.noise import degrade_mask_folder

    gt = json.loads((plain_room.out_dir / "gt_bim.json").read_text())
    ws = Workspace(tmp_path).create()
    shutil.copy(plain_room.out_dir / "poses.json", ws.poses_json)
    degrade_mask_folder(plain_room.out_dir / "masks", ws.masks, 0.2, seed=0)
    br.write_alignment(ws, np.eye(4))
    write_cloud(ws.cloud, _floor_cloud(np.array([w["start"] for w in gt["walls"]], float)))
    extract_walls(ws)
    walls = load_walls(ws)
    truth = [(w["start"], w["end"], w["normal"]) for w in gt["walls"]]
    err = _offset_errors(walls, truth)
    assert len(walls) == 4 and err.max() < 0.015, err  # 7 mm at most here
    # Each wall's standard error covers its true error (3 sigma).
    for (s, e, n), d in zip(truth, err):
        w = min(walls, key=lambda w: -np.array(w.normal) @ np.array(n))
        assert d <= 3.0 * w.offset_se, (d, w.offset_se)


def test_a_ceiling_ray_past_a_walls_free_end_meets_the_wall_behind_not_that_end():
    """An L-room's inner corner: a view sees past the inner wall's end to the far wall's ceiling line.
    Within the margin beyond that end the ray passes the inner wall's plane 0.8 m lower; it is the far
    wall's (an inner wall took its head from such rays, 0.70 m low). A ray that meets no face within
    its extent still takes the nearest within the margin (a face whose pieces stop short of its end)."""
    from image2bim.geometry.camera import Intrinsics, project
    from image2bim.walls.lines import Face, face_hits

    K = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)
    view = View("v", K, Pose.look_at((0.0, -2.0, 1.5), (0.0, 3.0, 1.5)))
    inner = Face(np.array([0.0, -1.0]), 0.0, 0.01, 0.0, 3.0, [])  # y = 0 over x -3..0, its free end at x = 0
    far = Face(np.array([0.0, -1.0]), -3.0, 0.01, -3.0, 1.0, [])  # y = 3 over x -1..3
    contacts = np.array([[0.2, 3.0, 2.8], [-1.0, 0.0, 2.8]])  # the far wall's ceiling line; the inner wall's
    px, _ = project(contacts, K, view.pose)
    (inner_hits, far_hits) = face_hits([inner, far], [view], {0: [px]}, margin=0.4)
    assert [z.round(3).tolist() for _, z in inner_hits] == [[2.8]]
    assert [z.round(3).tolist() for _, z in far_hits] == [[2.8]]
    # Without the far wall the first ray is the inner wall's after all (0.08 m past its end, 2.02 m up).
    ((_, z),) = face_hits([inner], [view], {0: [px]}, margin=0.4)[0]
    assert sorted(z.round(2).tolist()) == [2.02, 2.8]
