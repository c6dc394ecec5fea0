"""Fixtures shared across test areas. Heavy imports stay inside the fixtures."""

from types import SimpleNamespace

import pytest

#: The small rendered room the stage tests share: 20 frames, 320x240, known answer in its folder.
SMALL_ROOM = {"kind": "room", "seed": 3, "images": 20, "size": (320, 240)}


@pytest.fixture(scope="session")
def small_room(tmp_path_factory):
    """``synth.render_scene`` output of ``SMALL_ROOM`` (images/, masks/, depth/, poses.json, scene.json)."""
    from image2bim.synth import render_scene

    return render_scene(SMALL_ROOM["kind"], tmp_path_factory.mktemp("small_room"), seed=SMALL_ROOM["seed"],
                        images=SMALL_ROOM["images"], size=SMALL_ROOM["size"])


@pytest.fixture(scope="session")
def plain_room(tmp_path_factory):
    """A plain room rendered by ``image2bim.synth`` (16 frames, 320 x 240): blank walls, true poses and
    masks; the walls' boundaries and the orient stage's foot lines read it."""
    from image2bim.synth import render_scene

    return render_scene("plain-room", tmp_path_factory.mktemp("plain_room"), seed=7, images=16, size=(320, 240))


@pytest.fixture(scope="session")
def small_room_sfm(small_room, tmp_path_factory):
    """A workspace where stages frames and poses ran on ``small_room`` (known intrinsics). Do not modify:
    copy it (``shutil.copytree(ws.root, ...)``) to change anything."""
    from image2bim.frames import prepare_frames
    from image2bim.options import PosesOptions
    from image2bim.options import parse_camera
    from image2bim.poses import estimate_poses
    from image2bim.workspace import Workspace

    ws = Workspace(tmp_path_factory.mktemp("small_room_ws")).create()
    frames = prepare_frames(ws, small_room.out_dir / "images", small_room.out_dir / "masks")
    # Fewer features and sequential pairs keep pycolmap at a few seconds on a shared CPU.
    options = PosesOptions(camera=parse_camera(small_room.camera_arg), max_num_features=2048,
                           matcher="sequential", sequential_overlap=5)
    poses = estimate_poses(ws, options)
    return SimpleNamespace(ws=ws, scene=small_room, options=options, frames=frames, poses=poses)
