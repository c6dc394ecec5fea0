"""Camera paths: a hand-held walk inside the room and the paper's five passes plus a circle."""

import numpy as np
import pytest

from image2bim.synth import build_building
from image2bim.synth.buildings import PAPER_BUILDING_HEIGHT_M, PAPER_CIRCLE_HEIGHT_M, PAPER_PASS_HEIGHTS_M
from image2bim.synth.buildings import PLAIN_ROOM_PITCH_DEG
from image2bim.synth.cameras import WALK_PITCH_DEG, jittered_pose


def _forward(pose):
    return pose.R[2]  # the camera's z axis in the world frame


def _is_rotation(R):
    return np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1.0)


def test_jittered_pose_looks_where_asked_and_stays_upright():
    p = jittered_pose([1.0, 2.0, 1.6], [1.0, 0.0, 0.0], 0.0, 0.0, 0.0)
    assert np.allclose(p.center, [1.0, 2.0, 1.6])
    assert np.allclose(_forward(p), [1, 0, 0])
    assert np.allclose(p.R[1], [0, 0, -1])  # image down is world down
    q = jittered_pose([0, 0, 0], [1.0, 0.0, 0.0], 0.0, np.radians(10), 0.0)
    assert np.degrees(np.arcsin(_forward(q)[2])) == pytest.approx(10.0)
    assert _is_rotation(jittered_pose([0, 0, 0], [0.3, 1, -0.2], 0.1, 0.05, 0.03).R)


@pytest.mark.parametrize("kind", ["room", "l-room", "angled-room", "plain-room"])
def test_walk_stays_inside_at_eye_height_and_moves_smoothly(kind):
    b = build_building(kind, 0)
    poses = b.camera_path(40)
    c = np.array([p.center for p in poses])
    assert np.all((c[:, 2] >= 1.5) & (c[:, 2] <= 1.7))
    for w in b.gt["walls"]:  # at least half a metre in front of every wall face it stands before
        s, e, n = (np.array(w[k]) for k in ("start", "end", "normal"))
        d = (e - s) / np.linalg.norm(e - s)
        along = (c[:, :2] - s) @ d
        across = (c[:, :2] - s) @ n
        facing = (along > 0) & (along < np.linalg.norm(e - s))
        assert np.all(across[facing & (across > -0.5)] > 0.5)
    steps = np.linalg.norm(np.diff(c, axis=0), axis=1)
    assert steps.max() < 1.0
    turns = [np.degrees(np.arccos(np.clip(_forward(a) @ _forward(b), -1, 1))) for a, b in zip(poses, poses[1:])]
    assert max(turns) < 30.0  # consecutive frames overlap (horizontal field of view is 64 degrees)
    # Looking at the walls, a little down; the plain room's walk looks down at its textured floor.
    pitch = PLAIN_ROOM_PITCH_DEG if kind == "plain-room" else WALK_PITCH_DEG
    elevations = [np.degrees(np.arcsin(_forward(p)[2])) for p in poses]
    assert np.all(np.abs(np.array(elevations) - pitch) < 12.0)
    assert all(_is_rotation(p.R) for p in poses)


@pytest.mark.parametrize("seed", [3, 31])
def test_the_apartment_walk_turns_and_steps_gradually_through_its_doorways(seed):
    """Every frame overlaps the one before, at the doorways too: seed 31's walk once turned 121
    degrees between two frames there, no feature matched across, and SfM split the walk in two."""
    b = build_building("apartment", seed)
    poses = b.camera_path(90)
    assert len(poses) == 90
    c = np.array([p.center for p in poses])
    assert np.linalg.norm(np.diff(c, axis=0), axis=1).max() < 0.75
    turns = [np.degrees(np.arccos(np.clip(_forward(a) @ _forward(b), -1, 1))) for a, b in zip(poses, poses[1:])]
    assert max(turns) < 40.0  # the horizontal field of view is 64 degrees
    assert all(_is_rotation(p.R) for p in poses)


def test_facade_flight_follows_the_papers_heights_scaled_to_the_building():
    b = build_building("facade", 0)
    height = b.gt["walls"][0]["height"]
    scale = height / PAPER_BUILDING_HEIGHT_M
    passes, circle = b.info["pass_heights_m"], b.info["circle_height_m"]
    assert passes == pytest.approx([max(1.5, h * scale) for h in PAPER_PASS_HEIGHTS_M], abs=1e-3)
    assert circle == pytest.approx(PAPER_CIRCLE_HEIGHT_M * scale, abs=1e-3)
    assert circle > height  # the circle looks down on the roof

    poses = b.camera_path(150)
    z = np.array([p.center[2] for p in poses])
    n_circle = 30
    per_pass = (150 - n_circle) // 5
    for i, h in enumerate(passes):
        assert np.all(np.abs(z[i * per_pass:(i + 1) * per_pass] - h) < 0.5)
    assert np.allclose(z[-n_circle:], circle)
    # The circle looks down at the building; the passes look at the facades, roughly level.
    assert all(_forward(p)[2] < -0.2 for p in poses[-n_circle:])
    assert all(abs(_forward(p)[2]) < 0.5 for p in poses[:-n_circle])
    # Every camera is outside the block.
    lo, hi = np.min([w["start"] for w in b.gt["walls"]], axis=0), np.max([w["start"] for w in b.gt["walls"]], axis=0)
    xy = np.array([p.center[:2] for p in poses])
    inside = np.all((xy > lo) & (xy < hi), axis=1)
    assert not inside.any()
    # Ordered: within a pass, neighbouring frames are close and turn little, corners included.
    c = np.array([p.center for p in poses[:per_pass]])
    assert np.linalg.norm(np.diff(c, axis=0), axis=1).max() < 15.0
    turns = [np.degrees(np.arccos(np.clip(_forward(a)[:2] @ _forward(b)[:2] / np.linalg.norm(_forward(a)[:2])
                                          / np.linalg.norm(_forward(b)[:2]), -1, 1)))
             for a, b in zip(poses[:per_pass], poses[1:per_pass])]
    assert max(turns) < 35.0 and min(turns) < 12.0  # denser at the corners
