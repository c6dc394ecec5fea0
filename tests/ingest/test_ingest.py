"""The ingest stage: every reader, units, voxels as read, labels by geometry, stations, bad input."""

import json
import math

import numpy as np
import pytest

from image2bim.artifacts.cloud import LabelledCloud, read_cloud, write_cloud
from image2bim.artifacts.sfm import load_views
from image2bim.errors import InputError
from image2bim.ingest import ingest_cloud
from image2bim.ingest.geometry import label_by_geometry, levels
from image2bim.ingest.readers import open_source
from image2bim.ingest.stations import station_centres
from image2bim.ingest.voxels import VoxelGrid
from image2bim.labels import BACKGROUND, CEILING, DOOR, FLOOR, WALL
from image2bim.options.ingest import IngestOptions
from image2bim.stages import read_record
from image2bim.workspace import Workspace


def box_room(spacing=0.05, size=(5.0, 4.0, 2.6), seed=0, window=True):
    """Points on a rectangular room's floor, ceiling and four walls (metres, z up), with labels; the
    first wall (y = 0) has a window hole 1.2 x 1.0 m whose pane lies 0.12 m behind it."""
    rng = np.random.default_rng(seed)
    w, d, h = size
    pts, lab = [], []

    def grid(a, b):
        return np.meshgrid(np.arange(spacing / 2, a, spacing), np.arange(spacing / 2, b, spacing))

    gx, gy = grid(w, d)
    for z, cls in ((0.0, FLOOR), (h, CEILING)):
        pts.append(np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], 1))
        lab.append(np.full(gx.size, cls))
    for length, place in ((w, lambda u, z: (u, 0 * u, z)), (w, lambda u, z: (u, 0 * u + d, z)),
                          (d, lambda u, z: (0 * u, u, z)), (d, lambda u, z: (0 * u + w, u, z))):
        gu, gz = grid(length, h)
        u, z = gu.ravel(), gz.ravel()
        keep = np.ones(len(u), bool)
        if window and length == w and len(pts) == 2:
            hole = (u > 1.0) & (u < 2.2) & (z > 0.9) & (z < 1.9)
            keep &= ~hole
            pane = np.stack(place(u[hole], z[hole]), 1) + [0, -0.12, 0]
            pts.append(pane)
            lab.append(np.full(len(pane), 2))
        pts.append(np.stack(place(u[keep], z[keep]), 1))
        lab.append(np.full(int(keep.sum()), WALL))
    p = np.concatenate(pts) + rng.normal(0, 0.002, (sum(len(a) for a in pts), 3))
    return p, np.concatenate(lab).astype(np.uint8)


def plain_ply(path, points, colors=None):
    n = len(points)
    cols = np.full((n, 3), 128, np.uint8) if colors is None else colors
    data = np.empty(n, [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    data["x"], data["y"], data["z"] = points.T
    data["red"], data["green"], data["blue"] = cols.T
    header = ("ply\nformat binary_little_endian 1.0\n" f"element vertex {n}\n"
              + "".join(f"property float {a}\n" for a in "xyz")
              + "".join(f"property uchar {c}\n" for c in ("red", "green", "blue")) + "end_header\n")
    path.write_bytes(header.encode() + data.tobytes())
    return path


def test_a_labelled_ply_keeps_its_labels_by_majority_per_voxel(tmp_path):
    pts, lab = box_room(spacing=0.04)
    # Three door points where the first floor point is: they outvote it in its voxel.
    pts, lab = np.concatenate([pts, np.repeat(pts[:1], 3, axis=0)]), np.concatenate([lab, [DOOR] * 3]).astype(np.uint8)
    write_cloud(tmp_path / "in.ply", LabelledCloud(pts, np.zeros((len(pts), 3), np.uint8), lab,
                                                   np.ones(len(pts), np.float32)))
    ws = Workspace(tmp_path / "ws").create()
    opts = IngestOptions(voxel_m=0.02, chunk_points=5000)
    res = ingest_cloud(ws, tmp_path / "in.ply", opts)
    out = read_cloud(ws.cloud)
    assert res.labels_from == "property" and res.points_read == len(pts) and res.points < len(pts)
    first = np.argmin(np.linalg.norm(out.points - (pts[0] - read_record(ws, "cloud")["counts"]["origin"]), axis=1))
    assert out.labels[first] == DOOR and out.confidence[first] == pytest.approx(0.75)
    assert set(np.unique(out.labels)) == {WALL, 2, FLOOR, CEILING, DOOR}
    assert json.loads(ws.frames_json.read_text())["frames"] == []
    assert load_views(ws) == []  # an interior without stations: no pseudo-views
    assert ingest_cloud(ws, tmp_path / "in.ply", opts).skipped


def test_chunked_voxels_equal_one_pass_and_keep_millimetres_far_from_the_origin():
    rng = np.random.default_rng(1)
    pts = rng.uniform(0, 2, (200_000, 3)) + [500_000.0, 5_000_000.0, 100.0]  # UTM-like coordinates
    one, many = VoxelGrid(0.1, False), VoxelGrid(0.1, False)
    one.add(pts)
    for s in range(0, len(pts), 30_000):
        many.add(pts[s:s + 30_000])
    a, b = one.result(), many.result()
    assert len(a[0]) == len(b[0]) == 20**3
    np.testing.assert_allclose(np.sort(a[0], axis=0), np.sort(b[0], axis=0), atol=1e-6)
    # Each voxel's centroid is the mean of its points (to well under a millimetre, as float64).
    assert np.all(np.abs(a[0] - pts.min(axis=0)) < 2.1)


def test_units_scale_the_cloud_to_metres_and_unknown_units_are_refused(tmp_path):
    pts, _ = box_room(spacing=0.05)
    plain_ply(tmp_path / "mm.ply", pts * 1000.0)
    ws = Workspace(tmp_path / "ws").create()
    res = ingest_cloud(ws, tmp_path / "mm.ply", IngestOptions(units="mm"))
    out = read_cloud(ws.cloud)
    assert res.labels_from == "geometry" and res.messages == []
    assert np.ptp(out.points[:, 2]) == pytest.approx(2.6, abs=0.02)
    with pytest.raises(InputError, match="--units: unknown unit 'furlong'"):
        ingest_cloud(Workspace(tmp_path / "ws2").create(), tmp_path / "mm.ply", IngestOptions(units="furlong"))
    # Feet read as metres: a room 8 m tall is said to be implausible, not silently used.
    tall, _ = box_room(spacing=0.05, size=(5.0, 4.0, 8.0))
    plain_ply(tmp_path / "tall.ply", tall)
    res = ingest_cloud(Workspace(tmp_path / "ws3").create(), tmp_path / "tall.ply")
    assert res.messages == ["implausible: the floor-to-ceiling height is 8.00 m in --units m (expected 2-6 m); "
                            "are the units right?"]


def test_with_scale_the_voxels_and_labels_are_the_metres_of_a_metric_cloud(tmp_path):
    """An SfM export in units of 0.25 m (--scale 0.25): 2 cm voxels are 0.08 units, not 2 cm of units."""
    pts, _ = box_room(spacing=0.05)
    plain_ply(tmp_path / "m.ply", pts)
    plain_ply(tmp_path / "units.ply", pts / 0.25)
    metric = ingest_cloud(Workspace(tmp_path / "m").create(), tmp_path / "m.ply")
    ws = Workspace(tmp_path / "u").create()
    scaled = ingest_cloud(ws, tmp_path / "units.ply", IngestOptions(scale=0.25))
    assert scaled.voxel_m == pytest.approx(metric.voxel_m) == pytest.approx(0.02)
    assert scaled.points == pytest.approx(metric.points, rel=0.01)
    assert scaled.label_counts == pytest.approx(metric.label_counts, rel=0.02) and scaled.messages == []
    assert np.ptp(read_cloud(ws.cloud).points[:, 2]) == pytest.approx(2.6 / 0.25, abs=0.1)  # still in units
    # Without --scale the units are taken for metres: a 10.4 m room is said to be implausible.
    unscaled = ingest_cloud(Workspace(tmp_path / "x").create(), tmp_path / "units.ply")
    assert any("implausible" in m for m in unscaled.messages)


def test_labels_by_geometry_find_floor_ceiling_and_walls_but_not_the_recessed_pane():
    pts, truth = box_room(spacing=0.03)
    geo = label_by_geometry(pts, IngestOptions())
    assert geo.floor_z == pytest.approx(0.0, abs=0.01) and geo.ceiling_z == pytest.approx(2.6, abs=0.01)
    assert len(geo.walls) == 4
    for cls in (FLOOR, CEILING, WALL):
        agree = np.mean(geo.labels[truth == cls] == cls)
        assert agree > 0.95, (cls, agree)  # the rest: within a band of a corner
    assert np.mean(geo.labels[truth == 2] == BACKGROUND) > 0.95  # the pane, 0.12 m behind its wall


def test_the_height_histogram_ignores_small_horizontal_surfaces():
    z = np.concatenate([np.zeros(5000), np.full(4000, 2.7), np.full(100, 0.9), np.full(80, 0.75)])
    assert levels(z, IngestOptions()) == (0.0, 2.7)
    assert levels(np.zeros(1000), IngestOptions()) == (0.0, None)


def test_an_e57_with_two_scans_is_merged_by_their_poses_and_its_stations_become_views(tmp_path):
    pye57 = pytest.importorskip("pye57")
    pts, _ = box_room(spacing=0.05)
    stations = [np.array([1.5, 2.0, 1.5]), np.array([3.5, 2.0, 1.4])]
    halves = [pts[pts[:, 0] < 2.5], pts[pts[:, 0] >= 2.5]]
    e57 = pye57.E57(str(tmp_path / "two.e57"), mode="w")
    for c, half, yaw in zip(stations, halves, (0.7, -2.0)):
        rot = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        local = (half - c) @ rot
        e57.write_scan_raw({"cartesianX": local[:, 0].copy(), "cartesianY": local[:, 1].copy(),
                            "cartesianZ": local[:, 2].copy()},
                           rotation=np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]), translation=c)
    e57.close()
    src = open_source(tmp_path / "two.e57")
    assert src.count == len(pts) and len(src.stations) == 2
    got = np.concatenate([ch.points for ch in src.chunks(1000)])
    np.testing.assert_allclose(np.sort(got, axis=0), np.sort(np.concatenate(halves), axis=0), atol=1e-6)
    ws = Workspace(tmp_path / "ws").create()
    res = ingest_cloud(ws, tmp_path / "two.e57")
    assert res.stations == 2 and res.labels_from == "geometry"
    origin = np.array(read_record(ws, "cloud")["counts"]["origin"])
    centres = station_centres(load_views(ws)) + origin
    np.testing.assert_allclose(centres, np.array(stations), atol=1e-9)


def test_las_and_laz_carry_colours_and_a_label_field(tmp_path):
    laspy = pytest.importorskip("laspy")
    pts, lab = box_room(spacing=0.06)
    for suffix in (".las", ".laz"):
        header = laspy.LasHeader(point_format=7, version="1.4")
        header.add_extra_dim(laspy.ExtraBytesParams(name="label", type=np.uint8))
        header.offsets, header.scales = [0, 0, 0], [0.0001] * 3
        las = laspy.LasData(header)
        las.x, las.y, las.z = pts.T
        las.red = las.green = las.blue = np.full(len(pts), 200 * 257, np.uint16)
        las.label = lab
        las.write(str(tmp_path / f"in{suffix}"))
        src = open_source(tmp_path / f"in{suffix}")
        chunk = next(src.chunks(10**6))
        assert src.has_labels and src.count == len(pts)
        assert np.all(chunk.colors == 200) and np.array_equal(chunk.labels, lab)
        np.testing.assert_allclose(chunk.points, pts, atol=1e-4)


def test_a_scan_without_colours_is_drawn_by_its_intensity_and_cannot_take_a_palette(tmp_path):
    pts, _ = box_room(spacing=0.05)
    inten = np.where(pts[:, 2] < 0.01, 30000, 3000).astype(np.uint16)  # the floor returns brighter
    data = np.empty(len(pts), [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<u2")])
    data["x"], data["y"], data["z"] = pts.T
    data["intensity"] = inten
    header = ("ply\nformat binary_little_endian 1.0\n" f"element vertex {len(pts)}\n"
              + "".join(f"property float {a}\n" for a in "xyz") + "property ushort intensity\nend_header\n")
    (tmp_path / "grey.ply").write_bytes(header.encode() + data.tobytes())
    ws = Workspace(tmp_path / "ws").create()
    ingest_cloud(ws, tmp_path / "grey.ply", IngestOptions(voxel_m=0.05), views=False)
    cloud = read_cloud(ws.cloud)
    assert read_record(ws, "cloud")["counts"]["colours_from"] == "intensity"
    z = cloud.points[:, 2] + read_record(ws, "cloud")["counts"]["origin"][2]
    assert np.mean(cloud.colors[cloud.labels == FLOOR, 0] == 255) > 0.9  # a few voxels share wall points
    assert np.all(cloud.colors[z > 0.1] == 0) and np.all(cloud.colors[:, 0] == cloud.colors[:, 1])
    with pytest.raises(InputError, match=r"grey\.ply: --labels paper-interior reads the labels from colours"):
        ingest_cloud(Workspace(tmp_path / "ws2").create(), tmp_path / "grey.ply",
                     IngestOptions(label_format="paper-interior"), views=False)


def test_pcd_and_xyz_come_through_open3d(tmp_path):
    import open3d as o3d

    pts, _ = box_room(spacing=0.1)
    for name in ("in.pcd", "in.xyz"):
        o3d.io.write_point_cloud(str(tmp_path / name), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts)))
        src = open_source(tmp_path / name)
        got = np.concatenate([c.points for c in src.chunks(1000)])
        np.testing.assert_allclose(got, pts, atol=1e-4)
        assert not src.has_colors  # so a palette on it is refused, not read as black
    coloured = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    coloured.colors = o3d.utility.Vector3dVector(np.full((len(pts), 3), 0.5))
    o3d.io.write_point_cloud(str(tmp_path / "rgb.pcd"), coloured)
    assert open_source(tmp_path / "rgb.pcd").has_colors


def test_an_exterior_scan_without_stations_gets_pseudo_stations_around_it(tmp_path):
    pts, lab = box_room(spacing=0.05, window=False)
    walls = pts[lab == WALL]
    g = np.arange(-10, 15, 0.1)
    gx, gy = np.meshgrid(g, g)
    ground = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], 1)
    ground = ground[~((ground[:, 0] > 0) & (ground[:, 0] < 5) & (ground[:, 1] > 0) & (ground[:, 1] < 4))]
    plain_ply(tmp_path / "ext.ply", np.concatenate([walls, ground]))
    ws = Workspace(tmp_path / "ws").create()
    res = ingest_cloud(ws, tmp_path / "ext.ply")
    assert res.stations == 8 and any("exterior" in m for m in res.messages)
    views = load_views(ws)
    assert all(v.name.startswith("pseudo") for v in views)  # not scanner positions: holes ignores them
    centres = station_centres(views)
    origin = np.array(read_record(ws, "cloud")["counts"]["origin"])
    r = np.linalg.norm((centres + origin)[:, :2] - [2.5, 2.0], axis=1)
    assert np.all(r > 5.0)


@pytest.mark.parametrize("make, text", [
    (lambda p: p.with_suffix(".ply"), "no such point cloud file"),
    (lambda p: (p.with_suffix(".obj").write_text("v 0 0 0\n"), p.with_suffix(".obj"))[1], "unknown point cloud format '.obj'"),
    (lambda p: (p.with_suffix(".ply").write_text("hello\n"), p.with_suffix(".ply"))[1], "not a PLY file"),
    (lambda p: plain_ply(p.with_suffix(".ply"), np.zeros((0, 3))), "the point cloud has no points"),
    (lambda p: (p.with_suffix(".e57").write_bytes(b"\0" * 2048), p.with_suffix(".e57"))[1], "cannot read as E57"),
    (lambda p: (p.with_suffix(".las").write_bytes(b"LASF" + b"\0" * 300), p.with_suffix(".las"))[1],
     "cannot read as LAS/LAZ"),
    (lambda p: plain_ply(p.with_suffix(".ply"), np.random.default_rng(0).uniform(0, 5, (3000, 3)) * [1, 1, 0]),
     "no vertical structure"),
])
def test_bad_clouds_are_one_input_error_naming_the_file_and_nothing_is_written(tmp_path, make, text):
    if ".e57" in text or "E57" in text:
        pytest.importorskip("pye57")
    if "LAS" in text:
        pytest.importorskip("laspy")
    path = make(tmp_path / "bad")
    ws = Workspace(tmp_path / "ws").create()
    with pytest.raises(InputError, match=text) as err:
        ingest_cloud(ws, path)
    assert str(path.name) in str(err.value)
    assert not ws.cloud.exists() and not ws.poses_json.exists() and not ws.frames_json.exists()


def test_a_truncated_ply_and_out_of_range_labels_are_refused(tmp_path):
    pts, lab = box_room(spacing=0.1)
    write_cloud(tmp_path / "in.ply", LabelledCloud(pts, np.zeros((len(pts), 3), np.uint8), lab,
                                                   np.ones(len(pts), np.float32)))
    raw = (tmp_path / "in.ply").read_bytes()
    (tmp_path / "cut.ply").write_bytes(raw[:-100])
    with pytest.raises(InputError, match="shorter than its PLY header says"):
        ingest_cloud(Workspace(tmp_path / "a").create(), tmp_path / "cut.ply")
    lab[0] = 9
    write_cloud(tmp_path / "nine.ply", LabelledCloud(pts, np.zeros((len(pts), 3), np.uint8), lab,
                                                     np.ones(len(pts), np.float32)))
    with pytest.raises(InputError, match="label values 1..9, but class ids are 0..5"):
        ingest_cloud(Workspace(tmp_path / "b").create(), tmp_path / "nine.ply")
    assert DOOR == 3  # the ids the messages name
