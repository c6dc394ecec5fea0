"""Stage "orient": z up, plan axes along the walls, floor at z = 0 and metres, from an arbitrary frame."""

import json
import math

import numpy as np
import pytest

from _room_scenes import box_room, make_scene
from image2bim.artifacts.cloud import read_cloud
from image2bim.errors import InputError, StageError
from image2bim.geometry.camera import project
from image2bim.artifacts.alignment import load_alignment, load_world_cloud, load_world_views
from image2bim.orient import orient_and_scale
from image2bim.labels import DOOR, FLOOR, WALL
from image2bim.options import OrientOptions
from image2bim.stages import read_record
from image2bim.workspace import Workspace


def _angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.acos(np.clip(abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


@pytest.fixture(scope="module")
def box():
    return box_room(doors=[(0, 1.0, 0.9), (2, 3.0, 0.9), (1, 2.5, 0.9)], seed=3)


def test_up_plan_axes_and_floor_are_recovered_from_an_arbitrary_frame(box, tmp_path):
    ws = box.write(Workspace(tmp_path).create())
    res = orient_and_scale(ws, OrientOptions(scale=1.0 / box.a))
    a = res.alignment
    assert not res.skipped
    assert _angle_deg(a.up_sfm, box.Q @ [0, 0, 1]) < 1.0
    assert a.up_sfm @ (box.Q @ [0, 0, 1]) > 0  # the sign too: up, not down
    # True wall directions, carried into the estimated world frame, run along x or y.
    m = a.world_from_sfm
    for s, e, _ in box.segments:
        d = box.a * box.Q @ np.array([*(e - s), 0.0]) @ m[:3, :3].T
        folded = math.degrees(math.atan2(d[1], d[0])) % 90.0
        assert min(folded, 90.0 - folded) < 1.0
    cloud = load_world_cloud(ws)
    assert abs(np.median(cloud.points[cloud.labels == FLOOR, 2])) < 0.01
    walls_xy = box.world_points[:, :2]
    assert np.ptp(cloud.points[:, 0]) == pytest.approx(np.ptp(walls_xy @ _plan_rotation(box, m)[:, 0]), rel=0.02)
    assert a.scale_method == "given" and a.scale_factor == pytest.approx(1.0 / box.a)
    assert a.relative_uncertainty == 0.0
    doc = json.loads(ws.alignment_json.read_text())
    assert set(doc) == {"world_from_sfm", "up_sfm", "scale", "door_heights_sfm", "cues", "messages",
                        "threshold_metres_per_unit"}
    assert doc["scale"] == {"method": "given", "factor": pytest.approx(1 / box.a), "relative_uncertainty": 0.0}
    assert doc["cues"] == [{"name": "given", "factor": pytest.approx(1 / box.a), "relative_uncertainty": 0.0,
                            "used": True}]
    assert doc["messages"] == [] and doc["threshold_metres_per_unit"] == 1.0


def _plan_rotation(box, m):
    """(2, 2) matrix such that true plan xy @ it gives estimated plan xy (up to a shift)."""
    full = box.a * m[:3, :3] @ box.Q
    return full[:2, :2].T


def test_door_height_gives_metres_within_2_percent(box, tmp_path):
    ws = box.write(Workspace(tmp_path).create())
    a = orient_and_scale(ws, OrientOptions(door_height_m=box.door_height)).alignment
    assert a.scale_method == "door_height"
    assert a.scale_factor * box.a == pytest.approx(1.0, abs=0.01)  # the brief asks 2 percent
    assert len(a.door_heights_sfm) == 3
    assert np.allclose(np.array(a.door_heights_sfm) / box.a, box.door_height, rtol=0.02)
    assert 0.0 < a.relative_uncertainty < 0.02
    # The metric cloud: the floor-to-ceiling height of the walls is the true 2.6 m.
    cloud = load_world_cloud(ws)
    wall_z = cloud.points[cloud.labels == 1, 2]
    assert np.percentile(wall_z, 99) == pytest.approx(2.6 * 0.99, abs=0.06)


def test_a_stray_door_group_does_not_move_the_scale(tmp_path):
    # Two real doors and a window-sized patch mislabelled as door (0.6 m tall): it is dropped.
    sc = box_room(doors=[(0, 1.0, 0.9), (2, 3.0, 0.9)], seed=5)
    rng = np.random.default_rng(9)
    patch = np.column_stack([rng.uniform(2.0, 2.8, 150), np.full(150, 4.32), rng.uniform(1.0, 1.6, 150)])
    from image2bim.artifacts.cloud import LabelledCloud

    c = sc.cloud
    sc.cloud = LabelledCloud(np.concatenate([c.points, sc.sfm_from_world(patch)]),
                             np.concatenate([c.colors, np.zeros((150, 3), np.uint8)]),
                             np.concatenate([c.labels, np.full(150, 3, np.uint8)]),
                             np.concatenate([c.confidence, np.ones(150, np.float32)]))
    ws = sc.write(Workspace(tmp_path).create())
    a = orient_and_scale(ws, OrientOptions(door_height_m=sc.door_height)).alignment
    assert len(a.door_heights_sfm) == 2
    assert a.scale_factor * sc.a == pytest.approx(1.0, abs=0.02)


def test_world_views_project_world_points_to_the_same_pixels(box, tmp_path):
    ws = box.write(Workspace(tmp_path).create())
    orient_and_scale(ws, OrientOptions(door_height_m=box.door_height))
    sfm_pts = read_cloud(ws.cloud).points[:500]  # float32 on disk, as load_world_cloud reads it
    world_pts = load_world_cloud(ws).points[:500]
    for v_sfm, v_world in zip(box.views, load_world_views(ws)):
        uv_s, z_s = project(sfm_pts, v_sfm.intrinsics, v_sfm.pose)
        uv_w, z_w = project(world_pts, v_world.intrinsics, v_world.pose)
        front = z_s > 1e-3
        assert np.allclose(uv_s[front], uv_w[front], atol=1e-6, rtol=1e-9)
        # Depth along the optical axis is now metric.
        assert np.allclose(z_w, z_s * load_alignment(ws).scale_factor, rtol=1e-6, atol=1e-6)
    # Camera centres land where they truly were (up to the plan motion), at eye height above the floor.
    heights = [v.pose.center[2] for v in load_world_views(ws)]
    true_heights = [v.pose.center[2] for v in box.world_views]
    assert np.allclose(heights, true_heights, atol=0.05)


def test_one_facade_without_floor_takes_up_from_the_upright_cameras(tmp_path):
    # All wall normals face one way: walls alone cannot tell up from the along-wall direction.
    seg = [((0.0, 0.0), (12.0, 0.0), (0.0, -1.0))]
    spots = [(x, -6.0) for x in np.linspace(1.0, 11.0, 10)]
    sc = make_scene(seg, height=6.0, density=60, camera_spots=spots, seed=2, roll_deg=1.0)
    ws = sc.write(Workspace(tmp_path).create())
    a = orient_and_scale(ws).alignment
    assert _angle_deg(a.up_sfm, sc.Q @ [0, 0, 1]) < 1.0
    assert a.up_sfm @ (sc.Q @ [0, 0, 1]) > 0
    assert a.scale_method == "unscaled" and a.scale_factor == 1.0 and a.relative_uncertainty == 1.0


def test_no_door_with_a_door_height_leaves_the_run_unscaled_and_says_why(tmp_path):
    """A cue that cannot be measured is one line naming it; without any cue the run goes on unscaled."""
    sc = box_room(doors=[], seed=4)
    ws = sc.write(Workspace(tmp_path).create())
    a = orient_and_scale(ws, OrientOptions(door_height_m=2.1)).alignment
    assert a.scale_method == "unscaled" and a.scale_factor == 1.0 and not a.scaled
    assert a.messages[0].startswith("door height: no door found in ") and "cloud.ply" in a.messages[0]
    assert a.messages[1].startswith("unscaled: no scale cue")
    # The metre thresholds of later stages are read in units from the cameras' height (1.5 m).
    heights = [v.pose.center[2] for v in sc.world_views]
    assert a.threshold_metres_per_unit == pytest.approx(1.5 / np.median(heights) / sc.a, rel=0.05)


def test_bad_options_and_missing_cloud(tmp_path):
    ws = Workspace(tmp_path).create()
    with pytest.raises(InputError, match="not both"):
        orient_and_scale(ws, OrientOptions(scale=1.0, door_height_m=2.0))
    with pytest.raises(InputError, match="scale must be a positive"):
        orient_and_scale(ws, OrientOptions(scale=-2.0))
    with pytest.raises(StageError, match=r"^cloud: .*cloud.ply does not exist; run the cloud stage first"):
        orient_and_scale(ws)
    with pytest.raises(StageError, match=r"^orient: .*alignment.json does not exist; run the orient stage first"):
        load_alignment(ws)


def test_second_run_is_skipped_and_a_changed_option_reruns(box, tmp_path):
    ws = box.write(Workspace(tmp_path).create())
    first = orient_and_scale(ws, OrientOptions(door_height_m=2.1))
    mtime = ws.alignment_json.stat().st_mtime_ns
    again = orient_and_scale(ws, OrientOptions(door_height_m=2.1))
    assert again.skipped and ws.alignment_json.stat().st_mtime_ns == mtime
    assert np.allclose(again.alignment.world_from_sfm, first.alignment.world_from_sfm)
    changed = orient_and_scale(ws, OrientOptions(door_height_m=2.0))
    assert not changed.skipped
    assert changed.alignment.scale_factor == pytest.approx(first.alignment.scale_factor * 2.0 / 2.1)
    assert read_record(ws, "orient")["counts"]["doors"] == 3


def _rendered_room(tmp_path, floor_points=True, door_points=None, wall_points=True):
    """A workspace of true-depth points and label masks of a rendered room (doors' leaves set back
    behind the wall face, as the synthetic buildings are) in an arbitrary frame scaled by ``a``;
    ``door_points``: keep only this many door-labelled points, spread over the door's height.
    Returns (workspace, a, door height in metres)."""
    import cv2

    from image2bim.atomic import write_json
    from image2bim.artifacts.cloud import LabelledCloud, write_cloud
    from image2bim.geometry.camera import Pose, View, views_to_json
    from image2bim.synth.buildings import build_building
    from image2bim.synth.render import Renderer, intrinsics_for

    building = build_building("room", seed=4)
    K = intrinsics_for((160, 120))
    poses = building.camera_path(16)
    renderer = Renderer(building)
    rng = np.random.default_rng(1)
    a, Q = 0.6, np.linalg.qr(rng.normal(size=(3, 3)))[0]
    Q *= np.linalg.det(Q)  # a rotation
    pts, labels, views = [], [], []
    ws = Workspace(tmp_path).create()
    for k, pose in enumerate(poses):
        frame = renderer.render(K, pose)
        # Sparse and uneven, as SfM points are: 400 pixels a view.
        idx = rng.choice(np.flatnonzero(np.isfinite(frame.depth.ravel())), 400, replace=False)
        i, j = np.unravel_index(idx, frame.depth.shape)
        z = frame.depth[i, j]
        cam = np.stack([(j + 0.5 - K.cx) / K.fx * z, (i + 0.5 - K.cy) / K.fy * z, z], axis=1)
        pts.append((cam - pose.t) @ pose.R)
        labels.append(frame.labels[i, j])
        views.append(View(f"f{k}", K, Pose(pose.R @ Q.T, a * pose.t)))
        ws.masks.mkdir(exist_ok=True)
        cv2.imwrite(str(ws.mask_path(f"f{k}")), frame.labels)
    world = np.concatenate(pts) + rng.normal(0, 0.005, (16 * 400, 3))
    labels = np.concatenate(labels)
    keep = np.ones(len(world), bool) if floor_points else labels != FLOOR
    if not wall_points:  # blank walls: SfM finds nothing on them
        keep &= labels != WALL
    if door_points is not None:
        door = np.flatnonzero(labels == DOOR)
        spread = door[np.argsort(world[door, 2])][np.linspace(0, len(door) - 1, door_points).astype(int)]
        keep[door] = False
        keep[spread] = True
    write_cloud(ws.cloud, LabelledCloud(a * world[keep] @ Q.T, np.zeros((int(keep.sum()), 3), np.uint8),
                                        labels[keep], np.ones(int(keep.sum()), np.float32)))
    write_json(ws.poses_json, views_to_json(views))
    return ws, a, building.door_height_m


def test_door_edges_read_off_the_masks_of_a_rendered_room(tmp_path):
    """True-depth points and label masks of a rendered room: the masks place the door's top edge."""
    ws, a, h = _rendered_room(tmp_path)
    with_masks = orient_and_scale(ws, OrientOptions(door_height_m=h)).alignment
    assert with_masks.scale_factor * a == pytest.approx(1.0, abs=0.005)
    points_only = orient_and_scale(ws, OrientOptions(door_height_m=h, door_from_masks=False)).alignment
    assert points_only.scale_factor * a == pytest.approx(1.0, abs=0.03)
    assert abs(with_masks.scale_factor * a - 1) < abs(points_only.scale_factor * a - 1)


def test_the_door_cue_reads_each_mask_once_and_keeps_no_more_than_its_budget(tmp_path, monkeypatch):
    """A 12 MP mask is 12 MB: keeping the masks of 100 photos took 1.2 GB. With room to keep none,
    each view's mask is still read only once for every door and line, and the scale is the same."""
    from image2bim.artifacts import masks
    from image2bim.orient import door_masks

    ws, a, h = _rendered_room(tmp_path)
    kept = orient_and_scale(ws, OrientOptions(door_height_m=h)).alignment
    reads = []
    real = masks.read_mask
    counted = lambda ws_, name, size=None: reads.append(name) or real(ws_, name, size)  # noqa: E731
    monkeypatch.setattr(door_masks, "read_mask", counted)
    monkeypatch.setattr(masks, "read_mask", counted)  # as read_masks reads them, one ahead
    monkeypatch.setattr(door_masks, "MASK_CACHE_BYTES", 0)
    ws.stage_record("orient").unlink()  # run again, not skipped
    rerun = orient_and_scale(ws, OrientOptions(door_height_m=h))
    none_kept = rerun.alignment
    assert not rerun.skipped
    assert none_kept.scale_factor == kept.scale_factor and none_kept.scale_method == "door_height"
    assert len(reads) >= 5 and len(reads) == len(set(reads))


def test_a_door_with_a_few_points_is_measured_when_the_masks_read_its_top(tmp_path):
    """Eight door points (a facade's door seen by a distant drone) place the door; the masks measure it.
    From its points alone so few are no door."""
    ws, a, h = _rendered_room(tmp_path, door_points=8)
    assert np.sum(read_cloud(ws.cloud).labels == DOOR) == 8
    res = orient_and_scale(ws, OrientOptions(door_height_m=h))
    assert res.alignment.scale_method == "door_height"
    assert res.alignment.scale_factor * a == pytest.approx(1.0, abs=0.005)
    points_only = orient_and_scale(ws, OrientOptions(door_height_m=h, door_from_masks=False)).alignment
    assert points_only.scale_method == "unscaled"
    assert any("need a group of at least 15" in m for m in points_only.messages)


def test_without_floor_points_the_door_bottom_is_read_off_the_masks_on_the_leaf(tmp_path):
    """No floor in the cloud: the door's bottom comes from the masks, read on the leaf's plane, where
    the leaf meets the floor; on the wall face it would sit high by the floor seen in the recess
    between face and leaf (set back 8 cm: about 1.5 % of the scale from a camera at 1.5 m)."""
    ws, a, h = _rendered_room(tmp_path, floor_points=False)
    assert not np.any(read_cloud(ws.cloud).labels == FLOOR)
    alignment = orient_and_scale(ws, OrientOptions(door_height_m=h)).alignment
    assert alignment.scale_factor * a == pytest.approx(1.0, abs=0.004)


def test_a_door_in_a_blank_wall_has_its_top_read_on_the_face_the_masks_floor_line_gives(tmp_path):
    """No wall points beside the door: the face its top is read on comes from where the masks show
    the wall meeting the floor beside it. Read on the leaf instead, 8 cm behind the face, the top of
    a door seen from below came out high: the scale 0.63 % small here (now 0.09 %), and the masks'
    top so far from the door points' that its error had to take in the gap (1.28 %, now 0.69 %)."""
    ws, a, h = _rendered_room(tmp_path, wall_points=False)
    assert not np.any(read_cloud(ws.cloud).labels == WALL)
    alignment = orient_and_scale(ws, OrientOptions(door_height_m=h)).alignment
    door = next(c for c in alignment.cues if c["name"] == "door_height")["detail"]["doors"][0]
    assert door["top_from"].startswith("masks (on the face from the floor line)")
    assert alignment.scale_factor * a == pytest.approx(1.0, abs=0.003)


def _door_scene(rng, far_wall_patch: bool, leaf_wall_share: float = 0.0):
    """Rotated sfm frame, metres as units: a wall along y = 0 (x 0..6, 2.6 high) with a 0.9 x 2.0 m
    door at x 1.0..1.9 (its points, with ``leaf_wall_share`` of them called wall, as noisy masks do),
    a floor, and, with ``far_wall_patch``, a wall along y = 4 whose patch x 3..4.5, z 0..2.6 (what
    a view sees through an open doorway, larger than the doorway and as tall as the room) is
    called door among that wall's own points."""
    def wall(x0, x1, y, n, z1=2.6):
        return np.column_stack([rng.uniform(x0, x1, n), np.full(n, y) + rng.normal(0, 0.003, n), rng.uniform(0, z1, n)])
    near = wall(0, 6, 0.0, 3000)
    near = near[~((near[:, 0] > 1.0) & (near[:, 0] < 1.9) & (near[:, 2] < 2.0))]
    leaf = wall(1.0, 1.9, 0.0, 300, z1=2.0)
    called_wall = rng.uniform(size=len(leaf)) < leaf_wall_share
    floor = np.column_stack([rng.uniform(0, 6, 2000), rng.uniform(-3, 4, 2000), rng.normal(0, 0.003, 2000)])
    parts = [(near, WALL), (leaf[~called_wall], DOOR), (leaf[called_wall], WALL), (floor, FLOOR)]
    if far_wall_patch:
        far = wall(0, 6, 4.0, 4000)
        patch = (far[:, 0] > 3.0) & (far[:, 0] < 4.5)
        seen = patch & (rng.uniform(size=len(far)) < 0.1)  # the few the views through the doorway made
        parts += [(far[~seen], WALL), (far[seen], DOOR)]
    return np.concatenate([p for p, _ in parts]), np.concatenate([np.full(len(p), c, np.uint8) for p, c in parts])


def test_a_farther_wall_seen_through_an_open_doorway_is_not_measured_as_a_door():
    """Through an open doorway the masks call the next room's far wall "door": its door points stand
    among that wall's own points, where a door, an opening, holds none. It is listed, set aside, and
    does not pull the median (an unseen apartment's cue was 24 % off, saying 6 %, two such patches
    against one door)."""
    from image2bim.orient.doors import door_cue, seen_through

    pts, labels = _door_scene(np.random.default_rng(4), far_wall_patch=True)
    cue, why = door_cue(pts, labels, 0.0, 2.0, OrientOptions())
    assert why == "" and cue.factor == pytest.approx(1.0, abs=0.01)
    doors = cue.detail["doors"]
    assert len(doors) == 2 and [d["used"] for d in doors].count(True) == 1
    far = next(d for d in doors if not d["used"])
    assert far["set_aside"].startswith("seen through an open doorway (") and far["height_m"] > 2.4
    # A real door whose leaf noisy masks half call wall is still an opening, and is measured.
    pts, labels = _door_scene(np.random.default_rng(5), far_wall_patch=False, leaf_wall_share=0.5)
    n_wall, n_door = seen_through(pts[labels == DOOR], pts[labels == WALL], OrientOptions())
    assert 0.3 < n_wall / (n_wall + n_door) < 0.7
    cue, why = door_cue(pts, labels, 0.0, 2.0, OrientOptions())
    assert why == "" and "set_aside" not in cue.detail["doors"][0] and cue.detail["doors"][0]["used"]
    assert cue.factor == pytest.approx(1.0, abs=0.03)  # its wall-called leaf points lower its top a little


def test_a_doors_frame_runs_along_the_wall_it_stands_in_not_along_its_own_few_points():
    """14 door points bunched on a 1 m door have an axis well off their wall's (10.6 degrees on an
    unseen angled room, which put the face the masks' top is read on behind the face): the frame
    takes the direction of the wall points beside the door, and keeps the points' own where those
    are two walls of a corner."""
    from image2bim.orient.doors import DoorFrame

    rng = np.random.default_rng(6)
    door = np.column_stack([rng.normal(0.0, 0.08, 14), rng.normal(0.0, 0.05, 14), rng.uniform(0.0, 2.0, 14)])
    door[:, :2] = door[:, :2] @ np.array([[1.0, 0.4], [0.0, 1.0]])  # their spread slanted across the wall
    wall = np.column_stack([rng.uniform(-2.5, 2.5, 600), rng.normal(0.0, 0.01, 600), rng.uniform(0.0, 2.8, 600)])
    opts = OrientOptions()
    own = DoorFrame.of(door, opts.door_span_trim_pct)
    assert math.degrees(math.acos(abs(own.along[0]))) > 5.0
    frame = own.on_wall(door, wall, 2.0, opts)
    assert abs(frame.along[0]) > math.cos(math.radians(0.5)) and frame.along @ frame.across == pytest.approx(0.0)
    assert np.abs(frame.across_of(wall)).max() < 0.05 and frame.u0 < 0.0 < frame.u1
    # Two walls of a corner beside it: no one line, so the door's own axis stays.
    side = np.column_stack([rng.normal(0.3, 0.01, 600), rng.uniform(0.0, 1.0, 600), rng.uniform(0.0, 2.8, 600)])
    corner = np.concatenate([wall[wall[:, 0] < 0.3], side])
    assert own.on_wall(door, corner, 2.0, opts) is own
    # Too few wall points beside it: unchanged.
    assert own.on_wall(door, wall[:5], 2.0, opts) is own


def test_a_door_whose_top_no_photo_shows_is_not_a_measure_and_alone_leaves_no_door_cue():
    """Raised to where the masks show it running out of the photos, a door's top is a lower bound, and
    so is its height: plain rooms of two unseen seeds were 5.7 and 11.2 % short that way, saying 3.0
    and 3.5 %. Such a door is listed and set aside; with no other door the cue says why it is absent
    (the doors lifted onto the walls measure it later, ``rescale.lifted_doors``)."""
    from image2bim.orient import doors as doors_module
    from image2bim.orient.door_masks import Edges

    pts, labels = _door_scene(np.random.default_rng(6), far_wall_patch=False)
    keep = ~((labels == DOOR) & (pts[:, 2] > 1.6))  # its points stop short of its top
    pts, labels = pts[keep], labels[keep]
    wall_above = (labels == WALL) & (pts[:, 0] > 0.8) & (pts[:, 0] < 2.1) & (pts[:, 2] > 1.6)
    pts, labels = pts[~wall_above], labels[~wall_above]

    class Masks:  # every view shows the door running out of the top of the photo at 1.9
        def doors_edges(self, members, walls, options, floor_z):
            return [Edges(None, None, None, None, None, None, "wall points", top_at_least=1.9) for _ in members]

    cue, why = doors_module.door_cue(pts, labels, 0.0, 2.0, OrientOptions(), Masks())
    assert cue is None and why == "every door measured was set aside: no photo shows its top (a lower bound)"


def test_a_door_top_below_where_the_masks_show_the_door_going_on_is_raised_there_with_the_gap_as_its_error():
    """A blank-walled door seen from above: its points reach 1.6 of its 2.0 (rotated sfm frame, units),
    no wall points over it, and no photo shows its top; the masks show its pixels running on out of the
    photos up to 1.9. The top is at least 1.9, and as uncertain as the 0.3 it was raised by (a plain
    room's cue was 7.8 % short saying 0.5 %)."""
    from image2bim.options import OrientOptions
    from image2bim.orient.door_masks import Edges
    from image2bim.orient.doors import one_door

    rng = np.random.default_rng(2)
    door = np.column_stack([rng.uniform(0, 1, 400), np.zeros(400), np.linspace(0.0, 1.6, 400)])
    floor = np.column_stack([rng.uniform(0, 1, 200), rng.uniform(-0.5, 0.5, 200), np.zeros(200)])
    opts = OrientOptions()
    alone = one_door(door, np.zeros((0, 3)), floor, 0.0, opts)
    assert alone.top_from == "door points" and alone.height < 1.7 and alone.relative_uncertainty < 0.01
    seen = Edges(None, None, None, None, None, None, "floor line", top_at_least=1.9)
    m = one_door(door, np.zeros((0, 3)), floor, 0.0, opts, edges=seen)
    assert m.height == pytest.approx(1.9, abs=1e-9)
    assert m.relative_uncertainty * m.height >= 1.9 - alone.height
    assert m.top_from == "door points, raised to where the masks show the door going on"
    # A top the masks read stays where they read it; only its error takes in the gap (the two reads
    # contradict each other: one of them is not this door's, as a group seen through a doorway).
    read = Edges(1.5, 0.01, None, None, 0.004, None, "wall points", top_at_least=1.9)
    both = one_door(door, np.zeros((0, 3)), floor, 0.0, opts, edges=read)
    assert both.height == pytest.approx(1.5, abs=0.05)
    assert both.relative_uncertainty * both.height >= 0.4 - 0.05
    assert both.top_from.endswith(", below where the masks show the door going on")
    # Below the top read otherwise, the masks' run out of the photos says nothing more.
    low = one_door(door, np.zeros((0, 3)), floor, 0.0, opts, edges=seen._replace(top_at_least=1.0))
    assert low.height == pytest.approx(alone.height) and low.top_from == "door points"


def test_door_edge_from_views_is_a_pixel_weighted_median_without_outliers():
    """Each view reads a door's top (sfm units) off its mask; a view errs as a whole, in pixels.

    Ten near views (1 mm pixels) put the edge within a pixel of 1.000, three far views (1 cm pixels)
    a few pixels high, one view's mask joined a false blob (30 cm high): the edge is the near
    views', the blob is set aside and the error is of independent views, not of their lines.
    """
    from image2bim.options import OrientOptions
    from image2bim.orient.door_masks import robust_edge

    rng = np.random.default_rng(0)
    per_view = {f"near{i}": [(1.0 + 0.001 * d, 0.001)] * 5 for i, d in enumerate(rng.normal(0, 1, 10))}
    per_view.update({f"far{i}": [(1.03, 0.01)] * 5 for i in range(3)})
    per_view["blob"] = [(1.3, 0.001)] * 5
    edge, se = robust_edge(per_view, OrientOptions())
    assert edge == pytest.approx(1.0, abs=0.002)
    # about 1.25 x the near views' 1 mm spread over sqrt(10) (the far views weigh 1 % each)
    assert 0.0002 < se < 0.001
    # a lone view, or fewer lines than door_mask_min_edges, says nothing
    assert robust_edge({"a": [(1.0, 0.001)] * 5}, OrientOptions()) is None
    assert robust_edge({"a": [(1.0, 0.001)] * 2, "b": [(1.0, 0.001)] * 2}, OrientOptions()) is None


def test_door_top_from_masks_and_points_is_averaged_where_they_agree_else_the_gap_is_its_error():
    """A door about 2.03 high (rotated sfm frame, units): door points 0..2.0, wall points from 2.05
    up, the floor at 0; the masks say its top is at 2.03 +- 0.01, or, wrongly, 2.3 +- 0.01."""
    from image2bim.options import OrientOptions
    from image2bim.orient.door_masks import Edges
    from image2bim.orient.doors import one_door

    rng = np.random.default_rng(1)
    door = np.column_stack([rng.uniform(0, 1, 400), np.zeros(400), np.linspace(0.0, 2.0, 400)])
    # wall points only over the middle of the door, where the stage looks for them
    walls = np.column_stack([rng.uniform(0.3, 0.7, 300), np.zeros(300), np.linspace(2.05, 3.0, 300)])
    floor = np.column_stack([rng.uniform(0, 1, 200), rng.uniform(-0.5, 0.5, 200), np.zeros(200)])
    opts = OrientOptions()
    k = opts.door_edge_rank  # the k-th most extreme point on each side of the gap
    gap_lo, gap_hi = np.sort(door[:, 2])[-k], np.sort(walls[:, 2])[k - 1]
    top_points, sigma_points = 0.5 * (gap_lo + gap_hi), (gap_hi - gap_lo) / math.sqrt(12.0)
    assert 2.02 < top_points < 2.035 and 0.014 < sigma_points < 0.02
    m = one_door(door, walls, floor, 0.0, opts)
    assert m.height == pytest.approx(top_points, abs=1e-9)  # the floor is at 0
    assert m.relative_uncertainty * m.height == pytest.approx(sigma_points, rel=1e-6)
    assert (m.top_from, m.bottom_from, m.systematic) == ("wall points above", "floor points", 0.0)

    pixel = 0.004  # sfm units per pixel where the views read the top
    m = one_door(door, walls, floor, 0.0, opts, edges=Edges(2.03, 0.01, None, None, pixel, None))
    w = sigma_points ** 2 / (sigma_points ** 2 + 0.01 ** 2)  # the masks' share
    assert m.height == pytest.approx(top_points + w * (2.03 - top_points), abs=1e-9)
    assert m.relative_uncertainty * m.height == pytest.approx(0.01 * sigma_points / math.hypot(0.01, sigma_points),
                                                              rel=1e-6)
    # Half a pixel of bias common to every view, all of it: the points' labels are the masks' votes.
    assert m.systematic * m.height == pytest.approx(opts.door_mask_bias_px * pixel, rel=1e-9)
    assert m.top_from == "masks and wall points above"
    # Door and wall points 1 mm apart: their top is known no better than the masks' (0.01).
    tight = np.column_stack([rng.uniform(0.3, 0.7, 300), np.zeros(300), np.linspace(2.001, 3.0, 300)])
    m = one_door(door, tight, floor, 0.0, opts, edges=Edges(2.003, 0.01, None, None, pixel, None))
    assert m.relative_uncertainty * m.height == pytest.approx(0.01 / math.sqrt(2.0), rel=0.01)

    m = one_door(door, walls, floor, 0.0, opts, edges=Edges(2.3, 0.01, None, None, pixel, None))
    assert m.height == pytest.approx(2.3, abs=1e-9)
    assert m.relative_uncertainty * m.height == pytest.approx(math.hypot(0.01, 2.3 - top_points), rel=1e-6)
    assert m.systematic * m.height == pytest.approx(opts.door_mask_bias_px * pixel, rel=1e-9)


def test_the_mask_cache_hands_each_name_its_own_mask_when_a_name_comes_twice(tmp_path, monkeypatch):
    import cv2

    from image2bim.orient import door_masks

    ws = Workspace(tmp_path / "ws")
    ws.masks.mkdir(parents=True)
    for i, name in enumerate("abc"):
        cv2.imwrite(str(ws.mask_path(name)), np.full((4, 6), i + 1, np.uint8))
    cache = door_masks._MaskCache(ws)
    cache.get("b")  # kept before the loop
    got = [int(m[0, 0]) for m in cache.each(["a", "b", "a", "c"])]
    assert got == [1, 2, 1, 3]
    # With no room to keep any, each is read where it comes.
    monkeypatch.setattr(door_masks, "MASK_CACHE_BYTES", 0)
    assert [int(m[0, 0]) for m in door_masks._MaskCache(ws).each(["c", "a", "c"])] == [3, 1, 3]


def test_a_few_stray_wall_normals_do_not_tilt_up_off_many_floor_normals():
    """A blank wall gives SfM a few points, and their local planes are no wall's: a plain room's 57
    wall normals lay 21 degrees off horizontal at the median and tilted up by 6 degrees when they
    counted as much as its 7,279 floor normals. Up comes from the floor first, then each family
    counts by its scatter, so they barely move it; many good wall normals still count."""
    from image2bim.orient.axes import estimate_up

    rng = np.random.default_rng(0)
    up = np.array([0.0, 0.0, 1.0])

    def unit(v):
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    floor = unit(up + rng.normal(0.0, 0.02, (5000, 3)))
    lean = np.radians(rng.uniform(10.0, 24.0, 60))  # one blank wall's stray normals, all leaning one way
    phi = rng.uniform(-0.3, 0.3, 60)
    stray = np.column_stack([np.cos(lean) * np.cos(phi), np.cos(lean) * np.sin(phi), np.sin(lean)])
    assert _angle_deg(estimate_up(stray, floor, None, OrientOptions()), up) < 0.2
    # Good walls (square, horizontal within a degree) with a tilted floor's few normals: the walls decide.
    heading = rng.uniform(0, 2 * np.pi, 4000)
    walls = unit(np.column_stack([np.cos(heading), np.sin(heading), rng.normal(0.0, 0.01, 4000)]))
    tilted = unit(np.array([0.0, np.sin(0.05), np.cos(0.05)]) + rng.normal(0.0, 0.05, (60, 3)))
    assert _angle_deg(estimate_up(walls, tilted, None, OrientOptions()), up) < 0.5



def test_plan_up_is_the_wall_direction_the_first_photo_faces_however_sfm_sets_its_frame(box, tmp_path):
    """SfM's frame is its first pair's camera: another pair (photos added, another seed) turns it
    about up. The plan must not turn with it, nor with the photos after the first."""
    import dataclasses

    from scipy.spatial.transform import Rotation

    from image2bim.artifacts.cloud import write_cloud
    from image2bim.atomic import write_json
    from image2bim.geometry.camera import Pose, View, views_to_json

    def plan_x(turn_deg, views, folder):
        T = Rotation.from_rotvec(math.radians(turn_deg) * (box.Q @ [0, 0, 1.0])).as_matrix()
        ws = Workspace(tmp_path / folder).create()
        write_cloud(ws.cloud, dataclasses.replace(box.cloud, points=box.cloud.points @ T.T))
        write_json(ws.poses_json, views_to_json([View(v.name, v.intrinsics, Pose(v.pose.R @ T.T, v.pose.t))
                                                 for v in views]))
        m = orient_and_scale(ws, OrientOptions(scale=1.0 / box.a)).alignment.world_from_sfm[:3, :3]
        return m @ T, m @ T @ box.views[0].pose.R[2]  # world from the unturned sfm frame

    first, forward = plan_x(0.0, box.views, "0")
    fewer = box.views[:1] + box.views[1::2]
    for turn, views in ((40.0, box.views), (50.0, box.views), (130.0, box.views), (0.0, fewer)):
        m, _ = plan_x(turn, views, f"{turn}-{len(views)}")
        assert _angle_deg(m[:, 0], first[:, 0]) < 0.5 and m[:, 0] @ first[:, 0] > 0
    facing = math.degrees(math.atan2(forward[1], forward[0])) % 360.0
    assert 67.5 < facing <= 157.5  # up the plan, or up to 67.5 degrees left of it into a corner
