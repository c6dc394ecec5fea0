"""Stage "openings": windows and doors of a synthetic box room, by both methods, with hosts.

The room (tests/box_room.py) has four windows and a door on three walls; its workspace files are in
an "sfm" frame 0.5 x smaller and rotated off z, so the stage must apply ``world_from_sfm``.
"""

import json
import shutil

import cv2
import numpy as np
import pytest

import box_room as br
from image2bim.atomic import write_json
from image2bim.artifacts.cloud import write_cloud
from image2bim.errors import InputError, StageError
from image2bim.openings import extract_openings
from image2bim.options import OpeningOptions
from image2bim.stages import read_record
from image2bim.workspace import Workspace

DBSCAN = OpeningOptions(method="dbscan")


@pytest.fixture(scope="module")
def lift_ws(tmp_path_factory):
    ws = Workspace(tmp_path_factory.mktemp("lift"))
    br.write_lift_workspace(ws)
    return ws


@pytest.fixture(scope="module")
def lift_result(lift_ws):
    return extract_openings(lift_ws)


@pytest.fixture(scope="module")
def dbscan_ws(tmp_path_factory):
    ws = Workspace(tmp_path_factory.mktemp("dbscan"))
    br.write_dbscan_workspace(ws)
    return ws


@pytest.fixture(scope="module")
def dbscan_result(dbscan_ws):
    return extract_openings(dbscan_ws, DBSCAN)


def test_lift_finds_every_opening_on_its_wall_within_5_cm_and_none_false(lift_result):
    found = lift_result.windows + lift_result.doors
    pairs, extra = br.match(found, br.OPENINGS, tol=0.05, on_face=True)
    assert len(pairs) == len(br.OPENINGS) and extra == []
    for entry, op in pairs:
        assert entry["id"].startswith(f"{entry['host_wall_id']}-" + ("win" if op.kind == "window" else "door"))
        assert np.linalg.norm(np.array(entry["center"]) - op.face_center) < 0.05
        assert entry["width"] == pytest.approx(op.u1 - op.u0, abs=0.05)
        assert entry["height"] == pytest.approx(op.z1 - op.z0, abs=0.05)
        assert "depth" not in entry  # masks say nothing about the recess and there is no cloud
        assert entry["views"] >= 2 and 0 < entry["confidence"] <= 1


def test_lift_partial_views_do_not_shrink_edges(lift_result):
    """Window 1 on w0 is cut by the image border in 3 of its 5 views; whole views set its edges."""
    op = br.OPENINGS[1]
    entry = next(e for e in lift_result.windows if e["host_wall_id"] == "w0" and e["u_range"][0] > 3)
    assert entry["views"] > entry["full_views"] >= 2
    assert np.allclose(entry["u_range"], [op.u0, op.u1], atol=0.03)
    assert np.allclose(entry["z_range"], [op.z0, op.z1], atol=0.03)
    # The door is seen only cut at the top and bottom from up close, yet its height comes out right.
    door = lift_result.doors[0]
    assert door["edges_measured"] == 4
    assert door["z_range"] == pytest.approx([0.0, 2.1], abs=0.03)
    # Each edge's standard error from the views that measured it (exact masks: within a few mm).
    measured = [se for se in door["edge_se_m"] if se is not None]
    assert measured and all(0.0 <= se < 0.01 for se in measured)


def test_lift_drops_a_blob_seen_in_one_view(lift_result):
    assert [d["reason"] for d in lift_result.dropped] == ["seen in 1 view(s), min_views is 2"]
    assert lift_result.dropped[0]["kind"] == "window"


def test_lift_ids_and_file(lift_ws, lift_result):
    doc = json.loads(lift_ws.openings_json.read_text())
    assert doc["method"] == "lift"
    # Each counted on its host wall: one opening more or fewer renumbers only that wall's.
    assert [w["id"] for w in doc["windows"]] == ["w0-win0", "w0-win1", "w1-win0", "w2-win0"]
    assert [d["id"] for d in doc["doors"]] == ["w2-door0"]
    assert read_record(lift_ws, "openings")["counts"] == {"windows": 4, "doors": 1, "dropped": 1}


def test_second_run_is_skipped_and_a_changed_option_reruns(lift_ws, lift_result):
    again = extract_openings(lift_ws)
    assert again.skipped and again.windows == lift_result.windows
    stricter = extract_openings(lift_ws, OpeningOptions(min_views=6))
    assert not stricter.skipped
    assert len(stricter.windows) + len(stricter.doors) < 5  # only the door has 6 views


def test_lift_measures_depth_from_the_labelled_cloud(lift_ws, tmp_path):
    """With cloud.ply, recessed windows get their depth and a box centre behind the face."""
    ws = Workspace(tmp_path / "with_cloud")
    shutil.copytree(lift_ws.root, ws.root)
    write_cloud(ws.cloud, br.labelled_cloud_world().transformed(np.linalg.inv(br.similarity())))
    res = extract_openings(ws)
    assert not res.skipped  # the cloud is a new input
    pairs, extra = br.match(res.windows + res.doors, br.OPENINGS, tol=0.05)
    assert len(pairs) == len(br.OPENINGS) and extra == []
    for entry, op in pairs:
        if op.depth:
            assert entry["depth"] == pytest.approx(op.depth, abs=0.02)
        else:
            assert "depth" not in entry
        assert np.linalg.norm(np.array(entry["center"]) - op.center) < 0.05


def test_lift_opening_on_a_missing_wall_is_dropped_not_moved(tmp_path):
    """Without wall w1 in walls.json, its window's rays meet no wall: reported, not put elsewhere."""
    ws = Workspace(tmp_path)
    br.write_lift_workspace(ws, skip_walls=("w1",), spurious_blob=False)
    res = extract_openings(ws)
    assert len(res.windows) == 3 and len(res.doors) == 1
    assert all(w["host_wall_id"] != "w1" for w in res.windows)
    truth = [op for op in br.OPENINGS if op.wall != "w1"]
    pairs, extra = br.match(res.windows + res.doors, truth, tol=0.05, on_face=True)
    assert len(pairs) == 4 and extra == []
    assert any(d["kind"] == "window" and "meets no wall" in d["reason"] for d in res.dropped)


def test_dbscan_finds_every_opening_with_depth_and_drops_the_far_cluster(dbscan_result):
    found = dbscan_result.windows + dbscan_result.doors
    pairs, extra = br.match(found, br.OPENINGS, tol=0.05)
    assert len(pairs) == len(br.OPENINGS) and extra == []
    for entry, op in pairs:
        assert entry["width"] == pytest.approx(op.u1 - op.u0, abs=0.05)
        assert entry["height"] == pytest.approx(op.z1 - op.z0, abs=0.05)
        assert entry["confidence"] == pytest.approx(0.8)
        if op.depth:  # recessed glass 12 cm behind the face
            assert entry["depth"] == pytest.approx(op.depth, abs=0.03)
        else:  # flush door: no depth, centre on the face
            assert "depth" not in entry
    assert len(dbscan_result.dropped) == 1
    far = dbscan_result.dropped[0]
    assert far["kind"] == "window" and far["points"] == 80 and "2.00 m" in far["reason"]


def test_dbscan_paper_core_sizes_find_nothing_in_a_sparse_cloud(dbscan_ws):
    """Why the defaults differ from the paper: 60 points within 0.32 m is a dense-cloud density."""
    res = extract_openings(dbscan_ws, OpeningOptions(method="dbscan", window_min_points=60,
                                                     door_min_points=25))
    assert res.windows == []


def test_missing_inputs_and_bad_masks_are_clear_errors(tmp_path):
    ws = Workspace(tmp_path).create()
    with pytest.raises(StageError, match="walls.json does not exist"):
        extract_openings(ws)
    br.write_lift_workspace(ws, spurious_blob=False)
    name = br.world_views()[3].name
    cv2.imwrite(str(ws.mask_path(name)), np.zeros((100, 100), np.uint8))
    with pytest.raises(InputError, match=f"{name}.png: mask is 100x100"):
        extract_openings(ws)
    with pytest.raises(InputError, match="unknown method"):
        extract_openings(ws, OpeningOptions(method="hough"))
    assert not ws.openings_json.exists()


def test_lift_on_a_rendered_room_with_true_poses_is_within_2_cm(small_room, tmp_path):
    """The synth renderer's masks (recessed openings, reveals, open3d ray casting) and true poses."""
    scene = small_room.out_dir
    ws = Workspace(tmp_path).create()
    shutil.copy(scene / "poses.json", ws.poses_json)
    shutil.copytree(scene / "masks", ws.masks)
    gt = json.loads((scene / "gt_bim.json").read_text())
    write_json(ws.walls_json, {"walls": gt["walls"]})
    write_json(ws.alignment_json, {"world_from_sfm": np.eye(4).tolist(), "up_sfm": [0, 0, 1],
                                   "scale": {"method": "ground_truth", "factor": 1.0, "relative_uncertainty": 0}})
    res = extract_openings(ws)
    walls = {w["id"]: w for w in gt["walls"]}
    for kind in ("windows", "doors"):
        found = getattr(res, kind)
        assert len(found) == len(gt[kind])
        for true in gt[kind]:
            normal = np.array(walls[true["host_wall_id"]]["normal"] + [0.0])
            face_center = np.array(true["center"]) + normal * true.get("depth", 0.0) / 2
            best = min((f for f in found if f["host_wall_id"] == true["host_wall_id"]),
                       key=lambda f: np.linalg.norm(np.array(f["center"]) - face_center))
            assert np.linalg.norm(np.array(best["center"]) - face_center) < 0.02
            assert best["width"] == pytest.approx(true["width"], abs=0.03)
            assert best["height"] == pytest.approx(true["height"], abs=0.03)


def test_lift_sizes_on_a_rendered_room_with_true_poses_are_unbiased(small_room, tmp_path):
    """Each view's edge is its outline's median over pixel-wide strips, not the outermost pixel
    corner: with the extreme, every opening came out 1.4-1.9 cm too wide and too tall here (about
    a pixel at 320 x 240), more on far walls."""
    scene = small_room.out_dir
    ws = Workspace(tmp_path).create()
    shutil.copy(scene / "poses.json", ws.poses_json)
    shutil.copytree(scene / "masks", ws.masks)
    gt = json.loads((scene / "gt_bim.json").read_text())
    write_json(ws.walls_json, {"walls": gt["walls"]})
    write_json(ws.alignment_json, {"world_from_sfm": np.eye(4).tolist(), "up_sfm": [0, 0, 1],
                                   "scale": {"method": "ground_truth", "factor": 1.0, "relative_uncertainty": 0}})
    res = extract_openings(ws)
    widths, heights = [], []
    for kind in ("windows", "doors"):
        for true in gt[kind]:
            best = min((f for f in getattr(res, kind) if f["host_wall_id"] == true["host_wall_id"]),
                       key=lambda f: np.linalg.norm(np.subtract(f["center"][:2], true["center"][:2])))
            widths.append(best["width"] - true["width"])
            heights.append(best["height"] - true["height"])
    assert len(widths) == 5
    assert max(map(abs, widths)) < 0.005 and max(map(abs, heights)) < 0.006
    assert abs(np.mean(widths)) < 0.002 and abs(np.mean(heights)) < 0.003


def test_outline_box_takes_each_edge_through_the_staircase_of_an_aslant_edge():
    """A 1.0 x 2.0 m opening whose edges run aslant in the image: each row's last pixel square ends
    up to half a pixel beyond or short of the true edge. The extreme is half a pixel out; the
    median over strips is on the edge. A door's lowest strip gives its foot (the leaf is set back,
    the jambs reach the face)."""
    from image2bim.openings.lift import outline_box

    px = 0.01  # one pixel's footprint on the wall, metres
    rows = np.arange(0.0, 2.0, px) + px / 2  # z of each pixel row's centre
    step = (np.arange(len(rows)) * 0.173) % 1.0 - 0.5  # each row's staircase offset, in pixels
    cols = np.arange(0.0, 1.0, px) + px / 2
    lo, hi = [], []
    for z, e in zip(rows, step):  # the row's first and last pixel squares (left and right edge)
        for left in (0.0 - e * px, 1.0 + e * px - px):
            lo.append((left, z - px / 2))
            hi.append((left + px, z + px / 2))
    for u, e in zip(cols, step):  # the column's bottom and top pixel squares
        for bottom in (0.0 - e * px, 2.0 + e * px - px):
            lo.append((u - px / 2, bottom))
            hi.append((u + px / 2, bottom + px))
    lo, hi = np.array(lo), np.array(hi)
    box = outline_box(lo, hi, np.array([px, px]))
    assert box == pytest.approx([0.0, 1.0, 0.0, 2.0], abs=0.1 * px)
    assert lo[:, 0].min() < -0.4 * px and hi[:, 0].max() > 1.0 + 0.4 * px  # the extremes
    door = outline_box(np.vstack([lo, [[0.0, -0.03]]]), np.vstack([hi, [[px, -0.03 + px]]]), np.array([px, px]),
                       lowest_bottom=True)
    assert door[2] == pytest.approx(-0.03) and door[3] == pytest.approx(2.0, abs=0.1 * px)


def test_an_edge_is_measured_by_the_outline_at_it_not_by_an_edge_beyond_it():
    """A door 0.8 m wide and 2.15 m tall seen aslant, the image's border cutting it along
    u = 0.214 z: its top shows from u 0.46 to 0.8. Most strips' tops lie on the cut, so the box's top
    comes out 0.27 m low. Its real top edge lies above that along 60 % of the box's width, and
    counted as measuring it, the door's height took the scale 18 % off (seed 151's plain room, noisy
    masks): only pixels near the edge found count. Its foot and its far jamb, uncut, are measured."""
    from image2bim.openings.lift import edge_measured, outline_box

    px = 0.01
    pts, border = [], []
    for z in np.arange(0.0, 2.15, px):
        pts += [(0.214 * z, z), (0.8 - px, z)]  # the border's cut, the jamb
        border += [True, False]
    for u in np.arange(0.0, 0.8, px):
        top = min(u / 0.214, 2.15 - px)
        pts += [(u, top), (u, 0.0)]  # the column's top (the cut, or the door's top) and its foot
        border += [top < 2.15 - px, False]
    lo = np.array(pts)
    uz, border, fp = lo + 0.5 * px, np.array(border), np.array([px, px])
    box = outline_box(lo, lo + px, fp, lowest_bottom=True)
    assert 1.8 < box[3] < 1.95  # the cut's median
    assert [edge_measured(uz, border, box, fp, e) for e in range(4)] == [False, True, True, False]


def test_first_wall_hit_is_occlusion_aware():
    """A ray meets the nearest face in front of the camera whose extent it hits, never one behind."""
    from image2bim.openings.wall_face import WallFace, first_wall_hit

    near = WallFace.from_dict({"id": "near", "start": [1, 2], "end": [3, 2], "normal": [0, -1],
                               "base_z": 0, "height": 2.5})
    far = WallFace.from_dict({"id": "far", "start": [-5, 6], "end": [5, 6], "normal": [0, -1],
                              "base_z": 0, "height": 2.5})
    behind = WallFace.from_dict({"id": "behind", "start": [-5, -1], "end": [5, -1], "normal": [0, 1],
                                 "base_z": 0, "height": 2.5})
    origins = np.zeros((3, 3)) + [0, 0, 1.5]
    dirs = np.array([[2, 2, 0], [0, 1, 0], [2, 2, 2]], float)  # through near; beside it; over it
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    hit, t = first_wall_hit([far, behind, near], origins, dirs, margin=0.0)
    assert hit.tolist() == [2, 0, -1]  # the third ray passes over near (z 3.5) and above far (z 7.5)
    assert t[0] == pytest.approx(np.hypot(2, 2))


def test_past_a_corner_the_neighbour_wall_margin_does_not_capture_a_ray():
    """A ray to a window near the corner of facade A crosses wall B's plane 13 cm past B's end."""
    from image2bim.openings.wall_face import WallFace, first_wall_hit

    a = WallFace.from_dict({"id": "A", "start": [0, 0], "end": [6, 0], "normal": [0, -1], "base_z": 0, "height": 3})
    b = WallFace.from_dict({"id": "B", "start": [0, 4], "end": [0, 0], "normal": [-1, 0], "base_z": 0, "height": 3})
    origin = np.array([[-2.0, -1.0, 1.5]])
    d = np.array([[0.3, 0.0, 1.5]]) - origin
    hit, _ = first_wall_hit([b, a], origin, d / np.linalg.norm(d), margin=0.25)
    assert hit.tolist() == [1]
    # Beyond A's end a margin hit is still taken when nothing is hit within an extent.
    d = np.array([[6.1, 0.0, 1.5]]) - origin
    hit, _ = first_wall_hit([b, a], origin, d / np.linalg.norm(d), margin=0.25)
    assert hit.tolist() == [1]


def _paint_on_wall(ws, view, wall, u0, u1, z0, z1, label):
    """Paint a rectangle of the wall face (world frame, metres) into ``view``'s mask as ``label``."""
    mask = cv2.imread(str(ws.mask_path(view.name)), cv2.IMREAD_UNCHANGED)
    layer = np.zeros_like(mask)
    br._fill(layer, br.Opening("window", wall, u0, u1, z0, z1, 0.0).face_corners(), view, 1)
    assert layer.any()
    mask[layer > 0] = label
    cv2.imwrite(str(ws.mask_path(view.name)), mask)


def test_lift_drops_a_false_blob_seen_by_too_few_of_the_views_that_show_its_place(tmp_path):
    """A false window lines up on w0 in 2 of the 4 views that show its place: half of them."""
    ws = Workspace(tmp_path)
    views = br.write_lift_workspace(ws, spurious_blob=False)
    for i in (0, 2):
        _paint_on_wall(ws, views[i], "w0", 2.6, 3.1, 0.3, 0.6, 2)
    lenient = extract_openings(ws, OpeningOptions(min_view_fraction=0.0))
    assert len(lenient.windows) == 5  # the blob passes min_views
    strict = extract_openings(ws, OpeningOptions(min_view_fraction=0.6))
    pairs, extra = br.match(strict.windows + strict.doors, br.OPENINGS, tol=0.05, on_face=True)
    assert len(pairs) == len(br.OPENINGS) and extra == []
    (drop,) = strict.dropped
    assert drop["kind"] == "window" and drop["views"] == 2
    assert drop["reason"] == "seen in 2 of the 4 views that show its place, min_view_fraction is 0.6"


def test_a_rectangle_joining_two_windows_does_not_found_a_group_that_swallows_them():
    """One view's mask bled over the wall between two windows: its rectangle is whole and the
    largest, but agrees with no other view, so the views that agree found the two groups; it
    overlaps both, so it measures neither and stays alone (dropped later: one view)."""
    from image2bim.openings.grouping import group_rects
    from image2bim.openings.lift import Rect

    def rect(view, box, area_px):
        return Rect(view, "window", 0, np.array(box, float), np.ones(4, bool), area_px)

    left = [rect(v, [1.0 + 0.01 * v, 2.2, 0.9, 2.1], 8000) for v in range(4)]
    right = [rect(v, [3.6, 4.8 - 0.01 * v, 0.9, 2.1], 8000) for v in range(4)]
    merged = rect(4, [1.0, 4.8, 0.9, 2.1], 25000)
    groups = group_rects(left + [merged] + right, min_overlap=0.5, margin=0.1)
    windows = sorted((g for g in groups if g[0] is not merged), key=lambda g: g[0].box[0])
    assert len(groups) == 3 and [merged] in groups
    assert windows[0][0].box[0] == pytest.approx(1.0, abs=0.05) and windows[1][0].box[0] == pytest.approx(3.6)
    assert [sorted(r.view for r in g) for g in windows] == [[0, 1, 2, 3], [0, 1, 2, 3]]
    # Whichever window founds its group first, the merged view joins neither.
    again = group_rects(right + [merged] + left, min_overlap=0.5, margin=0.1)
    assert sorted(len(g) for g in again) == [1, 4, 4]


def test_a_far_view_weighs_less_and_a_close_up_at_most_twice_a_typical_view():
    from image2bim.openings.lift import Rect, _precision

    def rect(fp):
        return Rect(0, "window", 0, np.zeros(4), np.ones(4, bool), 100, np.array([fp, fp]))

    w = _precision([rect(0.01), rect(0.01), rect(0.01), rect(0.1), rect(0.001), rect(float("nan"))], 0)
    assert w[3] / w[0] == pytest.approx(2 / 101, rel=1e-6)  # ten times coarser: about a fiftieth
    assert w[4] / w[0] == pytest.approx(2 / 1.01, rel=1e-6)  # ten times finer: at most twice
    assert w[5] == w[0]  # no footprint: a typical view


def test_components_are_taken_in_the_raster_order_of_their_first_pixel_whatever_box_is_labelled():
    """OpenCV's numbering of components moves with the origin of the box it labels; the rectangles
    (and so the openings' grouping) must not."""
    from image2bim.openings.lift import _raster_order

    mask = np.zeros((40, 60), np.uint8)
    mask[20:30, 3:9] = 1  # first pixel (20, 3)
    mask[5:12, 40:50] = 1  # (5, 40): first in raster order
    mask[7:15, 10:14] = 1  # (7, 10)
    mask[20:22, 30:58] = 1  # (20, 30): on the row of the first one, to its right
    firsts = []
    for x0, y0 in ((0, 0), (1, 3), (3, 5)):
        count, comp, stats, _ = cv2.connectedComponentsWithStats(mask[y0:, x0:], connectivity=8)
        stats[:, 0] += x0
        stats[:, 1] += y0
        order = _raster_order(comp, stats, list(range(1, count)), (x0, y0))
        firsts.append([(int(stats[c, 1]), int(stats[c, 0])) for c in order])
    assert firsts[0] == [(5, 40), (7, 10), (20, 3), (20, 30)]
    assert firsts[1] == firsts[0] and firsts[2] == firsts[0]


def test_openings_count_by_wall_then_in_rows_from_the_bottom_each_along_the_wall():
    """Two storeys of windows in columns, and a door beside the lower ones: a millimetre along the
    wall between the windows of a column must not renumber them (they counted along the wall first)."""
    from image2bim.openings import reading_order

    def op(name, host, u0, z0, z1):
        return {"name": name, "host_wall_id": host, "u_range": [u0, u0 + 1.2], "z_range": [z0, z1]}

    for hair in (-0.001, 0.001):
        found = [op("up-right", "w0", 4.0, 4.1, 5.6), op("up-left", "w0", 1.0 + hair, 4.1, 5.6),
                 op("down-right", "w0", 4.0, 0.9, 2.4), op("down-left", "w0", 1.0, 0.9, 2.4),
                 op("door", "w0", 2.5, 0.0, 2.1), op("other wall", "w1", 0.5, 0.9, 2.4)]
        names = [o["name"] for o in reading_order(found, ["w1", "w0"])]
        assert names == ["other wall", "down-left", "door", "down-right", "up-left", "up-right"]


def _rect(view, box, area_px=8000, valid=(1, 1, 1, 1)):
    from image2bim.openings.lift import Rect

    return Rect(view, "window", 0, np.array(box, float), np.array(valid, bool), area_px)


def test_a_view_inside_a_bled_mask_and_its_window_joins_the_window():
    """A mask that bled over two windows founded a group first; a view of one window, inside it too,
    matches the window's founder best and joins it. One that covers both windows joins neither."""
    from image2bim.openings.grouping import founder_of

    window, neighbour, bled = [1.0, 2.2, 0.9, 2.1], [3.6, 4.8, 0.9, 2.1], [0.9, 4.9, 0.8, 2.2]
    shrunk = [1.2, 2.0, 1.1, 1.9]  # the window's mask eroded: inside all the window's founder
    assert founder_of(np.array(shrunk), np.array([bled, window]), 0.5, 0.1) == 1
    assert founder_of(np.array(bled), np.array([window, neighbour]), 0.5, 0.1) is None
    assert founder_of(np.array([6.0, 7.0, 0.9, 2.1]), np.array([window]), 0.5, 0.1) is None


def test_a_bled_mask_seen_in_two_views_takes_no_view_of_the_window_inside_it_in_any_order():
    """Two views' masks bled over a window and its neighbour alike: their group passes min_views,
    but it covers the window's founder, seen in more views, so the second pass gives every view of
    the window to the window, whatever order the rectangles came in."""
    from image2bim.openings.grouping import group_rects

    window = [_rect(v, [1.0 + 0.02 * (v % 3), 2.2 - 0.01 * v, 0.9, 2.1]) for v in range(8)]
    shrunk = _rect(8, [1.25, 1.95, 1.15, 1.85], 2000)  # eroded: IoU 0.37 with the window
    bled = [_rect(9, [0.9, 4.9, 0.8, 2.2], 30000), _rect(10, [0.95, 4.85, 0.85, 2.2], 29000)]
    neighbour = [_rect(v, [3.6, 4.8, 0.9, 2.1]) for v in range(3)]
    rng = np.random.default_rng(3)
    for trial in range(20):
        rects = window + [shrunk] + bled + neighbour
        if trial:
            rects = [rects[i] for i in rng.permutation(len(rects))]
        groups = group_rects(rects, 0.5, 0.1, min_views=2)
        ids = {id(r) for r in window}
        (of_window,) = [g for g in groups if any(id(r) in ids for r in g)]
        assert sorted(r.view for r in of_window) == list(range(9))
        assert sorted(len(g) for g in groups) == [2, 3, 9]


def test_a_sliver_the_border_cut_measures_only_its_far_side_in_every_view():
    """A window's foot seen in the top three rows of an image, 13 pixels long: its ends are 3
    pixels long, too short to show a run of uncut pixels, and its top is the cut; only its bottom
    is measured, whichever way the view looks at its wall. Before, the cut top counted as measured
    in 12 of the 13 views that see a wall there (its bottom row lay within two pixels of the cut),
    and an end in 6."""
    from image2bim.geometry.camera import pixel_rays
    from image2bim.openings.lift import lift_component
    from image2bim.openings.wall_face import WallFace, first_wall_hits

    walls = [WallFace.from_dict(w) for w in br.walls_doc()["walls"]]
    seen = 0
    for view in br.world_views():
        o, d = pixel_rays(br.K, view.pose, np.array([[146.5, 1.5]]))
        (wi,), _, (side,) = first_wall_hits(walls, o, d, 0.25)
        if wi < 0:
            continue
        seen += 1
        for rows, expect in ((3, [False, False, True, False]), (12, [True, True, True, False])):
            comp = np.zeros((br.K.height, br.K.width), np.int32)
            comp[0:rows, 140:153] = 1
            rect = lift_component(walls[wi], int(wi), view, 0, "window", comp, 1,
                                  np.array([140, 0, 13, rows, 13 * rows]), OpeningOptions(), int(side))
            assert rect.valid.tolist() == expect, (view.name, rows)
    assert seen == 13


def test_an_opening_whose_edges_the_views_put_the_wrong_way_round_is_dropped_not_written():
    """Each edge comes from the views that measured it. Two partial views that saw different parts,
    one its left edge at u = 2.00 and the other its right edge at u = 1.96 (a blob of a noisy mask
    beside a door), made a door -0.04 m wide, and its bim.json failed the schema (seed 137's
    apartment, mask noise 0.2). It is dropped with why."""
    from image2bim.openings.lift import Rect, _opening
    from image2bim.openings.wall_face import WallFace

    wall = WallFace.from_dict({"id": "w0", "start": [0, 0], "end": [6, 0], "normal": [0, -1],
                               "base_z": 0, "height": 2.6})
    left_only = Rect(0, "door", 0, np.array([2.00, 2.60, 0.0, 2.05]), np.array([1, 0, 1, 1], bool), 6000)
    right_only = Rect(1, "door", 0, np.array([1.40, 1.96, 0.0, 2.05]), np.array([0, 1, 1, 1], bool), 6000)
    opts = OpeningOptions(min_views=2)
    found, why = _opening([wall], 0, "door", [left_only, right_only], [], None, opts)
    assert found is None and why["reason"].startswith("its edges cross (width -0.040 m, height 2.050 m)")
    # The right edge where a door's should be: a door 1.20 m wide.
    right_far = Rect(1, "door", 0, np.array([2.60, 3.20, 0.0, 2.05]), np.array([0, 1, 1, 1], bool), 6000)
    found, why = _opening([wall], 0, "door", [left_only, right_far], [], None, opts)
    assert why is None and found.box[1] - found.box[0] == pytest.approx(1.20)


def test_ids_count_on_each_host_wall_so_another_window_renames_only_its_walls():
    from image2bim.openings import opening_ids

    def op(host, kind):
        return {"kind": kind, "host_wall_id": host}

    first = opening_ids([op("w0", "window"), op("w0", "window"), op("w0", "door"), op("w1", "window")])
    again = opening_ids([op("w0", "window"), op("w0", "window"), op("w0", "window"), op("w0", "door"),
                         op("w1", "window")])
    assert [o["id"] for o in first] == ["w0-win0", "w0-win1", "w0-door0", "w1-win0"]
    assert [o["id"] for o in again] == ["w0-win0", "w0-win1", "w0-win2", "w0-door0", "w1-win0"]
    assert list(first[0]) == ["id", "kind", "host_wall_id"]  # the id comes first in openings.json
