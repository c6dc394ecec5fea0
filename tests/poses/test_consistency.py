"""Strongly matched pairs whose own geometry the model contradicts are named; a sound model has none."""

from types import SimpleNamespace

import numpy as np
from scipy.spatial.transform import Rotation

from image2bim.pipeline import pose_warnings
from image2bim.poses.consistency import contradicted_pairs, disagreement_deg, essential_rotations


def _cross(t):
    return np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]], float)


def test_the_disagreement_is_the_angle_between_the_models_turn_and_the_pairs_own():
    R1 = Rotation.from_euler("xyz", [5, -20, 3], degrees=True).as_matrix()
    R12 = Rotation.from_euler("xyz", [2, 15, -1], degrees=True).as_matrix()  # camera 2 from camera 1
    E = _cross([0.8, 0.1, 0.2]) @ R12
    assert any(np.allclose(R, R12, atol=1e-9) for R in essential_rotations(E))
    assert disagreement_deg(E, R1, R12 @ R1) < 1e-4  # arccos near 1: about 1e-6 degrees of rounding
    off = Rotation.from_euler("y", 12, degrees=True).as_matrix()
    assert abs(disagreement_deg(E, R1, off @ R12 @ R1) - 12.0) < 1e-4


def _images(rec, turned: str | None, degrees: float):
    """The model's registered images as the check reads them, one of them turned about its own y axis."""
    out = []
    for im in rec.images.values():
        R = im.cam_from_world().rotation.matrix()
        if im.name == turned:
            R = Rotation.from_euler("y", degrees, degrees=True).as_matrix() @ R
        out.append(SimpleNamespace(image_id=im.image_id, name=im.name, has_pose=True,
                                   cam_from_world=lambda R=R: SimpleNamespace(rotation=SimpleNamespace(matrix=lambda: R))))
    return SimpleNamespace(images={im.image_id: im for im in out})


def test_a_sound_model_contradicts_no_pair_and_a_turned_camera_contradicts_its_strong_pairs(small_room_sfm):
    import pycolmap

    ws = small_room_sfm.ws
    rec = pycolmap.Reconstruction(str(ws.sfm / "0"))
    names = {im.name: im.name.rsplit(".", 1)[0] for im in rec.images.values()}
    assert contradicted_pairs(ws.sfm / "database.db", _images(rec, None, 0), names, 100, 5.0) == []
    turned = sorted(names)[10]
    found = contradicted_pairs(ws.sfm / "database.db", _images(rec, turned, 30.0), names, 100, 5.0)
    assert found and all(names[turned] in p["frames"] and p["inliers"] >= 100 for p in found)
    assert all(25.0 < p["off_deg"] < 35.0 for p in found)
    assert [p["off_deg"] for p in found] == sorted((p["off_deg"] for p in found), reverse=True)
    # A small turn stays within the tolerance; weak pairs are not asked.
    assert contradicted_pairs(ws.sfm / "database.db", _images(rec, turned, 2.0), names, 100, 5.0) == []
    assert contradicted_pairs(ws.sfm / "database.db", _images(rec, turned, 30.0), names, 10 ** 6, 5.0) == []


def test_the_run_names_the_contradicted_pairs_on_its_last_lines(tmp_path):
    from image2bim.stages import record_stage
    from image2bim.workspace import Workspace

    ws = Workspace(tmp_path / "ws").create()
    assert pose_warnings(ws) == ""
    record_stage(ws, "poses", {}, [], 1.0, {"contradicted_pairs": [
        {"frames": ["frame_0010", "frame_0011"], "inliers": 719, "off_deg": 82.18}]})
    line = pose_warnings(ws)
    assert line.startswith("WARNING: the camera poses contradict 1 strongly matched photo pair(s): "
                           "frame_0010 / frame_0011 (82 deg, 719 inliers)") and line.endswith("\n")


def test_a_second_pass_that_contradicts_a_strong_pair_the_first_did_not_is_set_aside():
    from image2bim.poses.mapping import keep_first_pass

    pair = {"frames": ["frame_0011", "frame_0010"], "inliers": 719, "off_deg": 82.18}
    old = {"frames": ["frame_0003", "frame_0004"], "inliers": 150, "off_deg": 20.0}
    assert keep_first_pass([], [pair]) == [pair]  # the second pass brought it: keep the first model
    assert keep_first_pass([], []) is None and keep_first_pass([old], [old]) is None  # nothing new
    # The same pair named in the other order is the same pair.
    assert keep_first_pass([{**pair, "frames": ["frame_0010", "frame_0011"]}], [pair]) is None
    assert keep_first_pass([old], [old, pair]) == [pair]


def test_the_run_names_the_frames_left_out_and_why(tmp_path):
    from image2bim.stages import record_stage
    from image2bim.workspace import Workspace

    ws = Workspace(tmp_path / "ws").create()
    left = [f"frame_{i:04d}" for i in range(11, 38)]
    record_stage(ws, "poses", {}, [], 1.0, {"contradicted_pairs": [], "unregistered": left, "second_pass_rejected": [
        {"frames": ["frame_0010", "frame_0011"], "inliers": 719, "off_deg": 82.18}]})
    assert pose_warnings(ws) == ("WARNING: 27 frame(s) were left out (frame_0011, frame_0012, frame_0013 ...): "
                                 "placing them contradicted 1 strongly matched photo pair(s): frame_0010 / "
                                 "frame_0011 (82 deg, 719 inliers) (take more photos where the walk passes "
                                 "between them)\n")
