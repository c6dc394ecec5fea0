"""``export-nerfstudio``: the dataset nerfstudio's loader reads, with our poses in its OpenGL convention."""

import json

import numpy as np
import pytest
from PIL import Image

from image2bim.cli import main
from image2bim.geometry.camera import project
from image2bim.labels import PALETTES, WALL
from image2bim.nerf.nerfstudio import write_nerfstudio_dataset

from .conftest import TINY_ROOM, truth_workspace


@pytest.fixture(scope="module")
def room_ws(tiny_room, tmp_path_factory):
    return truth_workspace(tiny_room, tmp_path_factory.mktemp("ns_ws"))


def test_transforms_has_the_fields_nerfstudio_reads(room_ws):
    ws, views = room_ws
    res = write_nerfstudio_dataset(ws)
    doc = json.loads(res.transforms.read_text())
    assert doc["camera_model"] == "PINHOLE"
    w, h = TINY_ROOM["size"]
    assert (doc["w"], doc["h"]) == (w, h)
    assert doc["fl_x"] == pytest.approx(0.8 * w) and doc["fl_y"] == pytest.approx(0.8 * w)
    assert (doc["cx"], doc["cy"]) == (w / 2, h / 2)
    assert len(doc["frames"]) == len(views) == TINY_ROOM["images"]
    for frame in doc["frames"]:
        assert (res.dest / frame["file_path"]).is_file()
        assert np.asarray(frame["transform_matrix"]).shape == (4, 4)
    with Image.open(res.dest / doc["frames"][0]["file_path"]) as im:
        assert im.size == (w, h)


def test_transform_maps_camera_centre_and_axes_in_opengl_convention(room_ws):
    ws, views = room_ws
    doc = json.loads(write_nerfstudio_dataset(ws).transforms.read_text())
    by_name = {v.name: v for v in views}
    for frame in doc["frames"]:
        view = by_name[frame["file_path"].split("/")[-1].rsplit(".", 1)[0]]
        c2w = np.asarray(frame["transform_matrix"])
        R = view.pose.R
        np.testing.assert_allclose(c2w[:3, 3], -R.T @ view.pose.t, atol=1e-9)  # the camera centre
        np.testing.assert_allclose(c2w[:3, :3] @ [0, 0, -1], R.T @ [0, 0, 1], atol=1e-9)  # looks along -z
        np.testing.assert_allclose(c2w[:3, :3] @ [0, 1, 0], -(R.T @ [0, 1, 0]), atol=1e-9)  # y is image up
        assert np.linalg.det(c2w[:3, :3]) == pytest.approx(1.0)


def test_a_point_projects_to_the_same_pixel_through_nerfstudio_cameras(room_ws):
    ws, views = room_ws
    doc = json.loads(write_nerfstudio_dataset(ws).transforms.read_text())
    view = views[3]
    frame = next(f for f in doc["frames"] if view.name in f["file_path"])
    point = view.pose.center + 2.0 * (view.pose.R.T @ [0.2, -0.1, 1.0])
    uv, _ = project(point[None], view.intrinsics, view.pose)
    # nerfstudio: camera space is OpenGL, pixel u = fx x / -z + cx, v = -fy y / -z + cy
    x, y, z = (np.linalg.inv(np.asarray(frame["transform_matrix"])) @ np.append(point, 1.0))[:3]
    assert z < 0
    np.testing.assert_allclose([doc["fl_x"] * x / -z + doc["cx"], -doc["fl_y"] * y / -z + doc["cy"]], uv[0],
                               atol=1e-6)


def test_colour_labels_are_the_papers_palette(room_ws, tmp_path):
    ws, views = room_ws
    res = write_nerfstudio_dataset(ws, tmp_path / "ds", colour_labels="paper-interior")
    doc = json.loads(res.labels_transforms.read_text())
    assert doc["label_palette"] == "paper-interior" and len(doc["frames"]) == TINY_ROOM["images"]
    name = views[0].name
    rgb = np.asarray(Image.open(res.dest / f"labels/{name}.png"))
    ids = np.asarray(Image.open(ws.mask_path(name)))
    assert (ids == WALL).any()
    assert (rgb[ids == WALL] == PALETTES["paper-interior"][WALL]).all()
    assert (rgb[ids == 0] == 0).all()


def test_cli_writes_the_dataset_and_refuses_a_workspace_without_poses(room_ws, tmp_path, capsys):
    ws, _ = room_ws
    assert main(["export-nerfstudio", str(ws.root), "--dest", str(tmp_path / "ds"), "--link", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == TINY_ROOM["images"] and (tmp_path / "ds" / "images").is_dir()
    assert (tmp_path / "ds" / "images" / "frame_0000.jpg").is_symlink()
    (tmp_path / "empty").mkdir()
    assert main(["export-nerfstudio", str(tmp_path / "empty")]) == 2
    assert "poses.json" in capsys.readouterr().err
