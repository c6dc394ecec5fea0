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
from image2bim.artifacts.sfm import load_reconstruction, load_views
from image2bim.options import parse_camera
from image2bim.poses import estimate_poses
from image2bim.poses.database import cameras_for, register_images
from image2bim.poses.pairs import retrieval_pairs, sequential_pairs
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


def test_database_image_ids_follow_the_frame_order(small_room_sfm):
    import pycolmap

    db = pycolmap.Database.open(str(small_room_sfm.ws.sfm / "database.db"))
    try:
        ids = {im.name: im.image_id for im in db.read_all_images()}
        frames = {fr.frame_id: [d.id for d in fr.data_ids] for fr in db.read_all_frames()}
    finally:
        db.close()
    names = [f.path.name for f in small_room_sfm.frames.frames]
    assert [ids[n] for n in names] == list(range(1, len(names) + 1))
    assert frames == {i: [i] for i in range(1, len(names) + 1)}  # one frame per image, same id


def test_extraction_keeps_the_registered_ids_whatever_order_it_reads_the_images(small_room_sfm, tmp_path):
    """pycolmap numbers new images in the order its extraction threads finish; images written into
    the database first keep their ids, here even when extraction is handed the names backwards."""
    import pycolmap

    frames = small_room_sfm.frames.frames[:4]
    names = [f.path.name for f in frames]
    database = tmp_path / "database.db"
    register_images(database, cameras_for(frames, small_room_sfm.options), names)
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = 2
    extraction.sift.max_num_features = 256
    pycolmap.extract_features(database, frames[0].path.parent, image_names=names[::-1],
                              camera_mode=pycolmap.CameraMode.SINGLE, extraction_options=extraction,
                              device=pycolmap.Device.cpu)
    db = pycolmap.Database.open(str(database))
    try:
        assert {im.name: im.image_id for im in db.read_all_images()} == {n: i + 1 for i, n in enumerate(names)}
        assert db.num_cameras() == 1 and db.num_rigs() == 1 and db.num_frames() == 4
        assert all(db.num_keypoints_for_image(i) > 50 for i in range(1, 5))
        camera = db.read_camera(1)
        assert camera.model_name == "PINHOLE" and camera.has_prior_focal_length
        assert list(camera.params) == list(small_room_sfm.options.camera)
    finally:
        db.close()


def test_frames_of_several_sizes_get_a_camera_each_without_a_prior_flag(small_room_sfm):
    from dataclasses import replace

    frames = small_room_sfm.frames.frames[:3]
    frames = [frames[0], replace(frames[1], width=640, height=480), frames[2]]
    cams = cameras_for(frames, PosesOptions())
    assert [members for _, members in cams] == [[0], [1], [2]]
    assert [c.model_name for c, _ in cams] == ["SIMPLE_RADIAL"] * 3
    assert list(cams[1][0].params) == [1.2 * 640, 320.0, 240.0, 0.0] and not cams[1][0].has_prior_focal_length
    one, = cameras_for(small_room_sfm.frames.frames, PosesOptions())
    assert list(one[0].params) == [1.2 * 320, 160.0, 120.0, 0.0] and one[0].has_prior_focal_length


@pytest.mark.slow
def test_another_seed_copies_the_features_and_matches_as_a_fresh_build_would(small_room_sfm, tmp_path):
    """Only the verification and mapping depend on the seed: a rerun with another seed (a retry's case)
    copies the cameras, images and features, and writes the matches a build from scratch writes."""
    from dataclasses import replace

    from image2bim.poses.database import record_of

    ws = Workspace(tmp_path / "copied")
    shutil.copytree(small_room_sfm.ws.root, ws.root)
    copied = estimate_poses(ws, replace(small_room_sfm.options, seed=3))
    assert copied.counts["features_reused"] and not copied.matches_reused
    assert copied.counts["seconds_extraction"] == 0.0 and copied.counts["pairs_tried"] > 0
    fresh = _poses_again(small_room_sfm, tmp_path / "fresh", seed=3)
    assert not fresh.counts["features_reused"] and fresh.counts["seconds_extraction"] > 0
    other = Workspace(tmp_path / "fresh")
    for table in ("cameras", "images", "keypoints", "descriptors", "matches", "two_view_geometries"):
        assert _rows(ws.sfm / "database.db", table) == _rows(other.sfm / "database.db", table), table
    assert ws.poses_json.read_bytes() == other.poses_json.read_bytes()
    # Other features (fewer per image) are extracted again, not copied.
    fewer = estimate_poses(ws, replace(small_room_sfm.options, seed=3, max_num_features=500))
    assert not fewer.counts["features_reused"]
    assert fewer.counts["features_per_image"] < 0.5 * copied.counts["features_per_image"]
    assert json.loads(record_of(ws.sfm / "database.db").read_text())["made_with"]["options"]["max_num_features"] == 500


def test_a_rerun_with_other_thread_counts_is_bit_identical(small_room_sfm, tmp_path):
    """Same frames and options, two and one extraction threads and matching processes: the same bytes."""
    from dataclasses import replace

    runs = []
    for threads in (2, 1):
        ws = Workspace(tmp_path / f"t{threads}").create()
        shutil.copy(small_room_sfm.ws.frames_json, ws.frames_json)
        estimate_poses(ws, replace(small_room_sfm.options, feature_threads=threads, match_processes=threads))
        runs.append(ws)
    first = small_room_sfm.ws
    for ws in runs:
        assert ws.poses_json.read_bytes() == first.poses_json.read_bytes()
        for name in ("cameras.bin", "images.bin", "points3D.bin"):
            assert (ws.sfm / "0" / name).read_bytes() == (first.sfm / "0" / name).read_bytes(), name


def _matching_calls(monkeypatch, read):
    """``read(kwargs)`` of every ``pycolmap.match_image_pairs`` call from now on (the calls still run)."""
    import pycolmap

    seen = []
    real = pycolmap.match_image_pairs

    def spy(*args, **kwargs):
        seen.append(read(kwargs))
        return real(*args, **kwargs)

    monkeypatch.setattr(pycolmap, "match_image_pairs", spy)
    return seen


def _poses_again(small_room_sfm, root, **changes):
    """The small room's poses stage run afresh in ``root`` with ``changes`` to its options."""
    from dataclasses import replace

    ws = Workspace(root).create()
    shutil.copy(small_room_sfm.ws.frames_json, ws.frames_json)
    return estimate_poses(ws, replace(small_room_sfm.options, **changes))


def test_matching_runs_one_pycolmap_worker_whatever_the_thread_option(small_room_sfm, tmp_path, monkeypatch):
    """Two workers searching COLMAP's approximate faiss index gave other raw matches from run to run."""
    from image2bim.poses import matching

    seen = _matching_calls(monkeypatch, lambda kw: kw["matching_options"].num_threads)
    _poses_again(small_room_sfm, tmp_path / "ws", feature_threads=2, match_processes=1)
    assert seen == [matching.MATCH_THREADS] == [1]


def _rows(database, table):
    import sqlite3

    con = sqlite3.connect(str(database))
    try:
        return con.execute(f"SELECT * FROM {table} ORDER BY rowid").fetchall()
    finally:
        con.close()


def _unmatched_copy(small_room_sfm, path):
    import pycolmap

    shutil.copy(small_room_sfm.ws.sfm / "database.db", path)
    db = pycolmap.Database.open(str(path))
    db.clear_matches()
    db.clear_two_view_geometries()
    db.close()
    return path


def test_matching_in_processes_writes_the_database_one_process_writes_row_for_row(small_room_sfm, tmp_path):
    """Every third pair in each of three processes, written back in the pairs' order: one process's bytes."""
    from image2bim.poses.matching import match_in_processes, match_pairs, match_processes

    pairs_file = small_room_sfm.ws.sfm / "pairs.txt"
    pairs = [tuple(line.split()) for line in pairs_file.read_text().splitlines()]
    assert len(pairs) >= 48
    (tmp_path / "one").mkdir()
    alone = _unmatched_copy(small_room_sfm, tmp_path / "one" / "database.db")
    match_pairs(alone, pairs_file, 20, small_room_sfm.options.seed, "cpu")
    database = _unmatched_copy(small_room_sfm, tmp_path / "database.tmp.db")
    match_in_processes(database, pairs, 3, 20, small_room_sfm.options.seed, "cpu", None)
    for table in ("matches", "two_view_geometries"):
        one = _rows(alone, table)
        assert len(one) == len(pairs) and _rows(database, table) == one, table
    assert sorted(p.name for p in tmp_path.iterdir()) == ["database.tmp.db", "one"]  # the parts are gone
    # One process per core, one on a GPU, none for fewer than 16 pairs.
    assert [match_processes(n, 0, 4, "cpu") for n in (10, 40, 100)] == [1, 2, 4]
    assert match_processes(100, 3, 8, "cpu") == 3 and match_processes(100, 0, 8, "cuda") == 1


def test_a_matching_process_that_fails_is_named_and_leaves_nothing(small_room_sfm, tmp_path):
    from image2bim.errors import StageError
    from image2bim.poses.matching import match_in_processes

    pairs = [tuple(line.split()) for line in (small_room_sfm.ws.sfm / "pairs.txt").read_text().splitlines()]
    database = _unmatched_copy(small_room_sfm, tmp_path / "database.tmp.db")
    failed = r"matching process database.tmp.db.part0 failed \(exit code 1\): .*ValueError"
    with pytest.raises(StageError, match=failed):
        match_in_processes(database, pairs, 2, "not-a-number", 0, "cpu", None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["database.tmp.db"]
    assert _rows(database, "matches") == []


def test_mapping_adjusts_the_whole_model_when_images_and_points_grew_by_the_global_ratio():
    from image2bim.poses.mapping import mapping_options

    for ratio in (PosesOptions().ba_global_ratio, 1.1, 1.5):
        pipeline = mapping_options(PosesOptions(ba_global_ratio=ratio))
        assert pipeline.ba_global_frames_ratio == pipeline.ba_global_points_ratio == pytest.approx(ratio)
    weak = mapping_options(PosesOptions(ba_global_ratio=1.5), weak=True)
    assert weak.ba_global_frames_ratio == pytest.approx(1.5)


def test_global_adjustments_can_leave_out_redundant_points(small_room_sfm, tmp_path):
    from image2bim.poses.mapping import mapping_options

    for weak in (False, True):
        assert mapping_options(PosesOptions(), weak).mapper.ba_global_ignore_redundant_points3D is False
        on = mapping_options(PosesOptions(ba_skip_redundant_points=True), weak)
        assert on.mapper.ba_global_ignore_redundant_points3D is True
    # Every point is still triangulated and kept in the model: only the global adjustments skip some.
    fewer = _poses_again(small_room_sfm, tmp_path / "fewer", ba_skip_redundant_points=True)
    assert fewer.registered == small_room_sfm.poses.registered
    assert abs(fewer.points3D - small_room_sfm.poses.points3D) <= 0.01 * fewer.points3D


def test_the_matchers_block_and_feature_cache_hold_every_image_up_to_match_cache_images(small_room_sfm, tmp_path,
                                                                                      monkeypatch):
    """A block of 16 pairs kept 16 images' features: pairs reaching back to another pass reloaded them."""
    from image2bim.poses import database

    assert [database.match_block(n, PosesOptions()) for n in (5, 40, 100, 400)] == [16, 40, 100, 100]
    assert database.match_block(400, PosesOptions(match_cache_images=250)) == 250
    seen = _matching_calls(monkeypatch, lambda kw: kw["pairing_options"].block_size)
    for cache in (100, 8):
        _poses_again(small_room_sfm, tmp_path / f"ws{cache}", match_cache_images=cache, match_processes=1)
    assert seen == [len(small_room_sfm.frames.frames), database.MATCH_BLOCK] == [20, 16]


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
    pairs = sequential_pairs(names, PosesOptions(matcher="sequential", sequential_overlap=2))
    assert ("img2.jpg", "img3.jpg") in pairs and ("img9.jpg", "img10.jpg") in pairs
    assert ("img0.jpg", "img8.jpg") in pairs  # 2**3
    assert ("img0.jpg", "img3.jpg") not in pairs
    assert len(pairs) == len(set(pairs))
    assert sequential_pairs(names, PosesOptions(matcher="auto", exhaustive_max=12)) is None
    assert sequential_pairs(names, PosesOptions(matcher="auto", exhaustive_max=11)) is not None
    with pytest.raises(InputError, match="matcher: 'vocab'"):
        sequential_pairs(names, PosesOptions(matcher="vocab"))


def test_retrieval_pairs_link_frames_that_see_the_same_surfaces(small_room_sfm):
    """Bags of SIFT words rank frames: retrieved pairs overlap (verified matches) more often than
    pairs in general. (On the 150-frame facade they joined 14 partial models into one of 150 frames.)"""
    import pycolmap

    database = small_room_sfm.ws.sfm / "database.db"
    names = [f.path.name for f in small_room_sfm.frames.frames]
    options = PosesOptions(matcher="sequential", retrieval_neighbors=3)
    pairs = retrieval_pairs(database, names, options)
    assert pairs == retrieval_pairs(database, names, options)  # seeded: repeatable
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


class _CancelAt(Progress):
    """Sets the job's cancel event when the stage reports a step starting with ``step``; records
    the messages it saw."""

    def __init__(self, step):
        super().__init__(threading.Event())
        self.step, self.messages = step, []

    def _show(self, stage, fraction, message, start=False, end=False):
        self.messages.append(message)
        if message and message.startswith(self.step):
            self.cancel_event.set()


@pytest.mark.slow
@pytest.mark.parametrize("step", ["features 2/", "matching"])
def test_a_cancel_during_extraction_or_matching_leaves_no_database_and_no_model(small_room_sfm, tmp_path, step):
    from dataclasses import replace

    ws = Workspace(tmp_path / "ws").create()
    shutil.copy(small_room_sfm.ws.frames_json, ws.frames_json)
    progress = _CancelAt(step)
    progress.start_stage("poses")
    with pytest.raises(Cancelled, match="cancelled during poses"):
        estimate_poses(ws, replace(small_room_sfm.options, matcher="exhaustive"), progress)
    assert any(m and m.startswith(step) for m in progress.messages)
    assert not any(m == "mapping" for m in progress.messages)  # it stopped where it was
    assert not ws.poses_json.exists() and read_record(ws, "poses") is None
    assert not list(ws.sfm.glob("*.db")) and not (ws.sfm / "database.json").exists()
    assert not (ws.sfm / "0").exists() and not list(ws.sfm.glob("mapping.*"))


@pytest.mark.slow
def test_a_cancel_during_mapping_leaves_no_model_and_a_complete_database_for_the_rerun(small_room_sfm, tmp_path):
    ws = Workspace(tmp_path / "ws").create()
    shutil.copytree(small_room_sfm.ws.sfm, ws.sfm)
    shutil.rmtree(ws.sfm / "0")
    shutil.copy(small_room_sfm.ws.frames_json, ws.frames_json)
    with pytest.raises(Cancelled):
        estimate_poses(ws, small_room_sfm.options, _CancelAt("mapping"))
    assert not (ws.sfm / "0").exists() and not ws.poses_json.exists() and not list(ws.sfm.glob("mapping.*"))
    res = estimate_poses(ws, small_room_sfm.options)
    assert res.matches_reused and res.registered == small_room_sfm.poses.registered


def test_the_record_gives_features_pairs_and_seconds_per_step(small_room_sfm):
    counts = read_record(small_room_sfm.ws, "poses")["counts"]
    assert counts["features"] == "opencv" and counts["device"] == "cpu" and counts["camera_prior"] == "given"
    assert counts["feature_size"] == [320, 240] and counts["feature_workers"] >= 1
    assert counts["features_per_image"] > 500
    assert 0 < counts["pairs_verified"] <= counts["pairs_tried"]
    for step in ("extraction", "matching", "mapping"):
        assert counts[f"seconds_{step}"] > 0
    assert counts["unregistered"] == [f.name for f in small_room_sfm.frames.frames
                                      if f.name not in {v.name for v in small_room_sfm.poses.views}]


@pytest.mark.slow
def test_frames_that_cannot_be_placed_are_named_and_the_run_goes_on(small_room_sfm, tmp_path):
    images = tmp_path / "images"
    images.mkdir()
    for path in sorted((small_room_sfm.scene.out_dir / "images").glob("*.jpg"))[:10]:
        shutil.copy(path, images)
    rng = np.random.default_rng(5)
    for name in ("frame_0003b", "frame_0007b"):  # unrelated noise, between the walk's frames
        cv2.imwrite(str(images / f"{name}.jpg"), rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))
    ws = Workspace(tmp_path / "ws").create()
    prepare_frames(ws, images)
    res = estimate_poses(ws, PosesOptions(camera=small_room_sfm.options.camera, max_num_features=1024))
    assert res.images == 12 and res.registered == 10
    assert res.unregistered == ["frame_0003b", "frame_0007b"]
    assert read_record(ws, "poses")["counts"]["unregistered"] == ["frame_0003b", "frame_0007b"]
    assert [v.name for v in load_views(ws)] == [f"frame_{i:04d}" for i in range(10)]


@pytest.mark.slow
def test_known_intrinsics_of_the_full_image_hold_when_features_are_found_downscaled(small_room_sfm, tmp_path):
    """Frames upsampled 4x (1280x960) with --camera for that size, features at 320 px: the cameras
    are exactly the given full-resolution ones and the centres are where the truth puts them."""
    images = tmp_path / "images"
    images.mkdir()
    for path in sorted((small_room_sfm.scene.out_dir / "images").glob("*.jpg"))[:12]:
        big = cv2.resize(cv2.imread(str(path)), (1280, 960), interpolation=cv2.INTER_CUBIC)
        cv2.imwrite(str(images / path.name), big, [cv2.IMWRITE_JPEG_QUALITY, 95])
    fx, fy, cx, cy = small_room_sfm.options.camera
    camera = (4 * fx, 4 * fy, 4 * cx, 4 * cy)
    ws = Workspace(tmp_path / "ws").create()
    prepare_frames(ws, images)
    res = estimate_poses(ws, PosesOptions(camera=camera, max_image_size=320, max_num_features=1024))
    assert res.registered == 12
    assert read_record(ws, "poses")["counts"]["feature_size"] == [320, 240]
    for v in res.views:
        assert (v.intrinsics.fx, v.intrinsics.fy, v.intrinsics.cx, v.intrinsics.cy) == camera
        assert (v.intrinsics.width, v.intrinsics.height) == (1280, 960)
    _, err = align_to_truth(res.views, small_room_sfm.scene.out_dir)
    assert err.max() < CENTRE_TOLERANCE_M, err
    rec = load_reconstruction(ws)
    assert rec.compute_mean_reprojection_error() < 4 * 1.0  # px of the full image


def test_bad_poses_options_are_refused_before_any_work(tmp_path):
    from image2bim.poses import check_options

    ws = Workspace(tmp_path / "ws").create()  # no frames.json: an option error must come first
    for bad, pattern in ((PosesOptions(features="orb"), "--features: 'orb'"),
                         (PosesOptions(device="tpu"), "--device: 'tpu'"),
                         (PosesOptions(max_image_size=-1), "--max-image-size"),
                         (PosesOptions(max_image_size=10), "--max-image-size: 10 px is too small"),
                         (PosesOptions(max_num_features=-5), "--max-num-features")):
        with pytest.raises(InputError, match=pattern):
            check_options(bad)
        with pytest.raises(InputError, match=pattern):
            estimate_poses(ws, bad)


def test_a_matching_process_exits_when_its_parent_is_gone():
    """A killed run must not leave its matching processes going on for minutes (``_exit_with_parent``)."""
    import subprocess
    import sys
    import time

    from image2bim.service.ownership import process_alive, process_start_time

    child = ("import sys, time; from image2bim.poses.matching import _exit_with_parent; "
             "_exit_with_parent(int(sys.argv[1])); time.sleep(60)")
    parent = subprocess.Popen([sys.executable, "-c", (
        "import os, subprocess, sys, time; "
        f"p = subprocess.Popen([sys.executable, '-c', {child!r}, str(os.getpid())]); "
        "print(p.pid, flush=True); time.sleep(1.5)")], stdout=subprocess.PIPE, text=True)
    pid = int(parent.stdout.readline())
    start = process_start_time(pid)
    time.sleep(0.8)
    assert process_alive(pid, start)  # watching, not gone at once
    parent.wait()  # the parent exits without waiting for its child
    deadline = time.monotonic() + 10
    while process_alive(pid, start) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not process_alive(pid, start)
