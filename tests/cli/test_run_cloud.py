"""``image2bim run --cloud FILE`` without images: a synthetic laser scan of a room to bim.json and IFC."""

import json

import numpy as np
import pytest

from image2bim.cli import main

#: 400 k points of the bench room of seed 2 (about 1 cm apart on the walls), unlabelled.
SCAN = {"kind": "room", "seed": 2, "points": 400_000}


@pytest.fixture(scope="module")
def scanned(tmp_path_factory):
    """The scan as an unlabelled E57 (stations in its poses) and one cloud-only run with --ifc."""
    pytest.importorskip("pye57")
    from image2bim.synth.scan import scan_scene

    scene = tmp_path_factory.mktemp("scan")
    info = scan_scene(SCAN["kind"], scene, seed=SCAN["seed"], points=SCAN["points"], fmt="e57")
    out = tmp_path_factory.mktemp("run")
    code = main(["run", "--cloud", str(scene / info["file"]), "--out", str(out), "--ifc"])
    return scene, out, code


def test_a_scan_alone_gives_the_rooms_walls_windows_and_doors(scanned):
    from image2bim.evaluate import evaluate
    from image2bim.schema import load_bim

    scene, out, code = scanned
    assert code == 0
    m = evaluate(load_bim(out / "bim.json"), load_bim(scene / "gt_bim.json"))
    assert m.area.iou >= 0.99
    assert m.windows.found == m.windows.true and m.windows.false == 0
    assert m.doors.found == m.doors.true and m.doors.false == 0
    assert m.summary()["in_plane_m"]["max"] < 0.03
    doc = json.loads((out / "bim.json").read_text())
    assert doc["source"]["image_count"] == 0 and doc["source"]["scale"]["method"] == "given"
    report = json.loads((out / "report.json").read_text())
    assert report["opening_method"] == "holes"
    names = [v["name"] for v in json.loads((out / "poses.json").read_text())["views"]]
    assert len(names) == 12 and all(n.startswith("station") for n in names)  # the E57's 3 stations


def test_the_ifc_beside_it_is_valid_and_holds_the_same_model(scanned):
    pytest.importorskip("ifcopenshell")
    from image2bim.ifc import read_ifc, round_trip_error, validate_ifc

    _, out, _ = scanned
    assert validate_ifc(out / "bim.ifc") == []
    assert round_trip_error(json.loads((out / "bim.json").read_text()), read_ifc(out / "bim.ifc")) < 0.001


def test_a_second_run_resumes(scanned, capsys):
    scene, out, _ = scanned
    assert main(["run", "--cloud", str(scene / "scan.e57"), "--out", str(out)]) == 0
    table = capsys.readouterr().out
    for stage in ("cloud", "orient", "walls", "openings", "layout", "export"):
        assert f"{stage:<10}" in table and "done" not in table.split(stage, 1)[1].split("\n", 1)[0]


def _fails(capsys, argv, text, code=2):
    assert main(argv) == code
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1, err


def test_bad_cloud_runs_are_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    _fails(capsys, ["run", "--out", str(out)], "give IMAGES (a folder or a video), or --cloud FILE")
    _fails(capsys, ["run", "--cloud", str(tmp_path / "none.ply"), "--out", str(out)], "none.ply: no such point cloud")
    (tmp_path / "empty.ply").write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                                        "property float y\nproperty float z\nend_header\n")
    _fails(capsys, ["run", "--cloud", str(tmp_path / "empty.ply"), "--out", str(out)], "has no points")
    assert not (out / "cloud.ply").exists() and not (out / "bim.json").exists()
    images = tmp_path / "images"
    images.mkdir()
    _fails(capsys, ["run", str(images), "--out", str(out), "--units", "mm"], "--units: only for a point cloud alone")
    with pytest.raises(SystemExit) as exc:  # argparse: an unknown unit is refused by name
        main(["run", "--cloud", "x.ply", "--out", str(out), "--units", "furlong"])
    assert exc.value.code == 2 and "invalid choice: 'furlong'" in capsys.readouterr().err


def test_a_labelled_cloud_upside_down_in_its_file_is_set_upright_by_its_floor(tmp_path):
    """An export in another frame (here z down) has no camera to say where up is; the scan's stations
    are upright in the file's frame only by assumption, so they must not decide it: the floor does."""
    from image2bim.artifacts.cloud import read_cloud, write_cloud
    from image2bim.evaluate import evaluate
    from image2bim.schema import load_bim
    from image2bim.synth.scan import scan_scene

    # A facade: without stations in the file the run sees it from pseudo-stations around it.
    info = scan_scene("facade", tmp_path / "scene", seed=SCAN["seed"], points=400_000, fmt="ply", labelled=True)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # half a turn about x: z down
    write_cloud(tmp_path / "flipped.ply", read_cloud(tmp_path / "scene" / info["file"]).transformed(flip))
    assert main(["run", "--cloud", str(tmp_path / "flipped.ply"), "--out", str(tmp_path / "run")]) == 0
    doc = json.loads((tmp_path / "run" / "bim.json").read_text())
    assert all(w["height"] > 2.0 for w in doc["walls"])
    m = evaluate(load_bim(tmp_path / "run" / "bim.json"), load_bim(tmp_path / "scene" / "gt_bim.json"))
    assert m.area.iou >= 0.99 and m.doors.found == m.doors.true and m.windows.found == m.windows.true
    assert m.summary()["in_plane_m"]["max"] < 0.05


def test_a_scanned_apartment_alone_gives_its_three_rooms(tmp_path):
    """Issue 13's rooms on the cloud-only path: the three rooms of a scanned apartment, from geometry."""
    pytest.importorskip("pye57")
    from image2bim.evaluate import evaluate
    from image2bim.schema import load_bim
    from image2bim.synth.scan import scan_scene

    # 4 M points: at 1 M a far exterior wall is seen over less than its length and its room stays open.
    info = scan_scene("apartment", tmp_path / "scene", seed=5, points=4_000_000, fmt="e57")
    assert main(["run", "--cloud", str(tmp_path / "scene" / info["file"]), "--out", str(tmp_path / "run")]) == 0
    m = evaluate(load_bim(tmp_path / "run" / "bim.json"), load_bim(tmp_path / "scene" / "gt_bim.json"))
    assert m.rooms.predicted == m.rooms.true == m.rooms.matched == 3 and m.rooms.union_iou >= 0.99
    assert m.rooms.area_error_max_pct < 1.0
    assert m.area.iou >= 0.99 and m.doors.found == m.doors.true and m.windows.found == m.windows.true
