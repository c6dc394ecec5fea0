"""Stage "poses": pycolmap registers the frames; the poses match the truth up to a similarity."""

import json
import shutil
import threading

import cv2
import numpy as np
import pytest
from sfm_truth import align_to_truth

from image2bim.errors import Cancelled, InputError, StageError
from image2bim.frames import prepare_frames
from image2bim.options import PosesOptions
from image2bim.poses import _pairs, _retrieval_pairs, estimate_poses, load_reconstruction, load_views, parse_camera
from image2bim.progress import Progress
from image2bim.stages import read_record
from image2bim.workspace import Workspace

CENTRE_TOLERANCE_M = 0.05
"""Camera centres after the similarity fit, metres: the room is about 4 m across (1.2 percent)."""


def test_known_intrinsics_register_every_frame_at_the_true_centres(small_room_sfm):
    res = small_room_sfm.poses
    assert res.images == 20 and res.registered >= 19 and not res.skipped
    assert res.points3D > 1000
    (scale, _, _), err = align_to_truth(res.views, small_room_sfm.scene.out_dir)
    assert err.max() < CENTRE_TOLERANCE_M, err
    assert scale > 0
    fx, fy, cx, cy = small_room_sfm.options.camera
    for v in res.views:  # PINHOLE with fixed parameters: exactly the given camera
        assert (v.intrinsics.fx, v.intrinsics.fy, v.intrinsics.cx, v.intrinsics.cy) == (fx, fy, cx, cy)
        assert (v.intrinsics.width, v.intrinsics.height) == (320, 240)


def test_poses_json_and_model_are_written(small_room_sfm):
    ws = small_room_sfm.ws
    doc = json.loads(ws.poses_json.read_text())
    assert doc["frame"] == "sfm" and doc["camera_convention"] == "opencv" and doc["model"] == "sfm/0"
    views = load_views(ws)
    assert [v.name for v in views] == [v.name for v in small_room_sfm.poses.views]
    assert [v.name for v in views] == sorted(v.name for v in views)  # frame order
    assert (ws.sfm / "database.db").exists()
    rec = load_reconstruction(ws)
    assert rec.num_reg_images() == len(views)
    image = rec.find_image_with_name(f"{views[3].name}.jpg")
    assert np.allclose(image.cam_from_world().rotation.matrix(), views[3].pose.R)
    counts = read_record(ws, "poses")["counts"]
    assert counts["registered"] == len(views) and counts["colmap_seconds"] > 0
    assert counts["mean_reprojection_error_px"] < 1.0


def test_second_run_does_no_work(small_room_sfm, tmp_path):
    ws = Workspace(tmp_path / "ws")
    shutil.copytree(small_room_sfm.ws.root, ws.root)
    finished = read_record(ws, "poses")["finished_at"]
    mtime = ws.poses_json.stat().st_mtime_ns
    again = estimate_poses(ws, small_room_sfm.options)
    assert again.skipped and again.colmap_seconds == 0.0
    assert again.registered == small_room_sfm.poses.registered
    assert ws.poses_json.stat().st_mtime_ns == mtime
    assert read_record(ws, "poses")["finished_at"] == finished


def test_mapping_option_change_reuses_features_and_matches(small_room_sfm, tmp_path):
    ws = Workspace(tmp_path / "ws")
    shutil.copytree(small_room_sfm.ws.root, ws.root)
    options = PosesOptions(**{**small_room_sfm.options.__dict__, "min_registered": 5})
    res = estimate_poses(ws, options)
    assert not res.skipped and res.matches_reused and res.registered >= 19
    assert read_record(ws, "poses")["counts"]["matches_reused"] is True
    assert small_room_sfm.poses.matches_reused is False
    # Same database, one thread, same seed: the same poses.
    before = {v.name: v.pose.center for v in small_room_sfm.poses.views}
    assert all(np.allclose(v.pose.center, before[v.name], atol=1e-6) for v in res.views)


def test_too_few_registered_images_fail_with_a_hint(tmp_path):
    img_dir = tmp_path / "images"
    img_dir.mkdir()
    rng = np.random.default_rng(0)
    for i in range(4):  # unrelated noise: nothing matches geometrically
        cv2.imwrite(str(img_dir / f"n{i}.png"), rng.integers(0, 255, (120, 160), dtype=np.uint8))
    ws = Workspace(tmp_path / "ws").create()
    prepare_frames(ws, img_dir)
    with pytest.raises(StageError, match=r"^poses: only 0 of 4 images registered \(need 3\); .*--camera"):
        estimate_poses(ws, PosesOptions(max_num_features=500))
    assert not ws.poses_json.exists() and read_record(ws, "poses") is None


def test_cancelling_leaves_no_output(small_room_sfm, tmp_path):
    ws = Workspace(tmp_path / "ws").create()
    shutil.copy(small_room_sfm.ws.frames_json, ws.frames_json)
    event = threading.Event()
    event.set()
    with pytest.raises(Cancelled):
        estimate_poses(ws, small_room_sfm.options, Progress(event))
    assert not ws.poses_json.exists() and read_record(ws, "poses") is None
    assert not list(ws.sfm.glob("*.db"))


@pytest.mark.slow
def test_unknown_intrinsics_are_refined_from_the_prior(small_room_sfm, tmp_path):
    scene = small_room_sfm.scene.out_dir
    images = tmp_path / "images"
    images.mkdir()
    for path in sorted((scene / "images").glob("*.jpg"))[:12]:  # part of the walk keeps it quick
        shutil.copy(path, images)
    ws = Workspace(tmp_path / "ws").create()
    prepare_frames(ws, images)
    res = estimate_poses(ws, PosesOptions(max_num_features=2048))
    assert res.registered >= 11
    true_f = small_room_sfm.options.camera[0]  # 256 px; the prior starts at 1.2 x 320 = 384 px
    assert all(abs(v.intrinsics.fx - true_f) < 0.03 * true_f for v in res.views)
    assert json.loads(ws.poses_json.read_text())["views"][0]["distortion"]["model"] == "SIMPLE_RADIAL"
    _, err = align_to_truth(res.views, scene)
    assert err.max() < CENTRE_TOLERANCE_M, err


def test_sequential_pairs_follow_natural_order_with_quadratic_jumps():
    names = [f"img{i}.jpg" for i in range(12)]
    pairs = _pairs(names, PosesOptions(matcher="sequential", sequential_overlap=2))
    assert ("img2.jpg", "img3.jpg") in pairs and ("img9.jpg", "img10.jpg") in pairs
    assert ("img0.jpg", "img8.jpg") in pairs  # 2**3
    assert ("img0.jpg", "img3.jpg") not in pairs
    assert len(pairs) == len(set(pairs))
    assert _pairs(names, PosesOptions(matcher="auto", exhaustive_max=12)) is None
    assert _pairs(names, PosesOptions(matcher="auto", exhaustive_max=11)) is not None
    with pytest.raises(InputError, match="matcher: 'vocab'"):
        _pairs(names, PosesOptions(matcher="vocab"))


def test_retrieval_pairs_link_frames_that_see_the_same_surfaces(small_room_sfm):
    """Bags of SIFT words rank frames: retrieved pairs overlap (verified matches) more often than
    pairs in general. (On the 150-frame facade they joined 14 partial models into one of 150 frames.)"""
    import pycolmap

    database = small_room_sfm.ws.sfm / "database.db"
    names = [f.path.name for f in small_room_sfm.frames.frames]
    options = PosesOptions(matcher="sequential", retrieval_neighbors=3)
    pairs = _retrieval_pairs(database, names, options)
    assert pairs == _retrieval_pairs(database, names, options)  # seeded: repeatable
    assert 20 * 3 / 2 <= len(pairs) <= 20 * 3
    db = pycolmap.Database.open(str(database))
    try:
        id_of = {im.name: im.image_id for im in db.read_all_images()}
        pair_ids, inliers = db.read_two_view_geometry_num_inliers()
        verified = {pycolmap.pair_id_to_image_pair(p): n for p, n in zip(pair_ids, inliers)}
    finally:
        db.close()
    def inlier_count(a, b):
        ia, ib = id_of[a], id_of[b]
        return verified.get((min(ia, ib), max(ia, ib)), 0)
    overlap = np.mean([inlier_count(a, b) >= 30 for a, b in pairs])
    everyone = np.mean([inlier_count(a, b) >= 30 for i, a in enumerate(names) for b in names[i + 1:]])
    assert overlap > everyone + 0.15, (overlap, everyone)  # measured: 0.65 against 0.42


def test_parse_camera():
    assert parse_camera("256,256,160,120.5") == (256.0, 256.0, 160.0, 120.5)
    assert parse_camera(None) is None
    for bad in ("256,256,160", "a,b,c,d", "256,-1,160,120"):
        with pytest.raises(InputError, match="--camera: expected four positive numbers"):
            parse_camera(bad)
