"""The whole engine on one small rendered room: images and true masks in, a schema-valid bim.json out.

The stage tests check each stage's accuracy; this one checks that the chain holds together, that a
second run does no work, and that the run command fails cleanly on bad input.
"""

import json
import shutil
from dataclasses import replace

import pytest

from image2bim.cli import main
from image2bim.evaluate import evaluate
from image2bim.options import RunOptions
from image2bim.pipeline import run_pipeline
from image2bim.schema import load_bim, validate_document

STAGES = ["frames", "poses", "cloud", "orient", "walls", "openings", "layout", "export"]


@pytest.fixture(scope="module")
def room_run(small_room_sfm, tmp_path_factory):
    """The pipeline run into a copy of the shared workspace, so poses are reused, not recomputed."""
    scene = small_room_sfm.scene
    out = tmp_path_factory.mktemp("pipeline") / "ws"
    shutil.copytree(small_room_sfm.ws.root, out)
    door_height = json.loads((scene.out_dir / "scene.json").read_text())["door_height_m"]
    options = RunOptions(poses=small_room_sfm.options)
    options = replace(options, orient=replace(options.orient, door_height_m=door_height))
    first = run_pipeline(scene.out_dir / "images", out, masks=scene.out_dir / "masks", options=options)
    second = run_pipeline(scene.out_dir / "images", out, masks=scene.out_dir / "masks", options=options)
    return scene, first, second, options


@pytest.mark.slow
def test_every_stage_runs_in_order_and_writes_a_valid_bim_json(room_run):
    scene, first, _, _ = room_run
    # With a door height, orient, walls and openings run again once the doors are measured on the walls.
    assert [s.name for s in first.stages] == STAGES[:6] + ["door-height"] + STAGES[6:]
    # Here the one door lifted (320 x 240 px: a pixel is 2 cm on it) moves the scale by less than its
    # own error, so nothing ran again and the orient stage's door cue stands.
    lifted = json.loads((first.workspace.root / "stages" / "doors_lifted.json").read_text())["counts"]
    assert lifted["cue"]["detail"]["from"] == "openings" and len(lifted["cue"]["detail"]["doors"]) == 1
    assert not lifted["applied"] and abs(lifted["change_pct"]) <= 100 * lifted["cue"]["relative_uncertainty"]
    doc = json.loads(first.bim_json.read_text())
    assert validate_document(doc) == []
    assert doc["source"]["scale"]["method"] == "door_height"
    assert doc["source"]["registered_images"] >= 18 and doc["source"]["image_count"] == 20
    for name in ("report.json", "plan.png", "cloud.ply", "alignment.json"):
        assert (first.workspace.root / name).stat().st_size > 0


@pytest.mark.slow
def test_the_small_room_is_recovered(room_run):
    scene, first, _, _ = room_run
    metrics = evaluate(load_bim(first.bim_json), load_bim(scene.out_dir / "gt_bim.json"))
    # A 20-frame 320x240 walk is far below the bench's scenes; these bounds catch a broken chain.
    assert metrics.walls.matched == metrics.walls.true == 4
    assert metrics.area.iou > 0.9
    assert metrics.windows.found == metrics.windows.true and metrics.doors.found == metrics.doors.true


@pytest.mark.slow
def test_a_second_run_skips_every_stage(room_run):
    _, first, second, _ = room_run
    assert [s.name for s in second.stages] == STAGES  # the doors measured on the walls are recorded
    assert [s.skipped for s in second.stages] == [True] * len(STAGES)
    assert second.bim_json.read_bytes() == first.bim_json.read_bytes()


def test_run_on_an_empty_folder_fails_with_the_folder_named(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    code = main(["run", str(empty), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert str(empty) in err and "image" in err
    assert not (tmp_path / "out" / "bim.json").exists()


def test_run_refuses_a_malformed_camera(tmp_path, capsys):
    code = main(["run", str(tmp_path), "--out", str(tmp_path / "out"), "--camera", "500,500,320"])
    assert code == 2
    assert "--camera" in capsys.readouterr().err


@pytest.mark.slow
def test_an_external_cloud_in_the_paper_palette_replaces_the_cloud_stage(room_run, tmp_path):
    """The nerfstudio route: a PLY whose classes are the paper's interior colours, no label field."""
    import numpy as np

    from image2bim.artifacts.cloud import read_cloud
    from image2bim.labels import PALETTES

    scene, first, _, room_options = room_run
    cloud = read_cloud(first.workspace.cloud)
    colours = np.zeros((len(cloud), 3), np.uint8)
    for cid, rgb in PALETTES["paper-interior"].items():
        colours[cloud.labels == cid] = rgb
    ply = tmp_path / "ns_export.ply"
    n = len(cloud)
    header = (f"ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    rows = "\n".join(f"{p[0]:.6f} {p[1]:.6f} {p[2]:.6f} {c[0]} {c[1]} {c[2]}" for p, c in zip(cloud.points, colours))
    ply.write_text(header + rows + "\n")

    out = tmp_path / "ws"
    shutil.copytree(first.workspace.root, out)
    options = replace(room_options, frames=replace(room_options.frames, label_format="paper-interior"))
    # No masks: --labels speaks of the cloud's colours, and openings come from its labelled points.
    run = run_pipeline(scene.out_dir / "images", out, masks=None, options=options, cloud=ply)
    assert run.backend == "external"
    assert "segment" not in [s.name for s in run.stages]
    assert json.loads((out / "openings.json").read_text())["method"] == "dbscan"
    doc = load_bim(run.bim_json)
    assert doc["source"]["backend"] == "external"
    metrics = evaluate(doc, load_bim(scene.out_dir / "gt_bim.json"))
    assert metrics.walls.matched == 4
    assert metrics.windows.found == metrics.windows.true


@pytest.mark.slow
def test_run_from_raw_images_with_the_tiny_models_goes_to_the_end(small_room_sfm, tmp_path, capsys):
    """Issue 4: no --masks, the three ONNX models segment the frames; accuracy is not the point here."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent / "segment"))
    from tiny_models import write_tiny_models

    models = write_tiny_models(tmp_path / "models")
    out = tmp_path / "ws"
    shutil.copytree(small_room_sfm.ws.root, out)
    scene = small_room_sfm.scene
    code = main(["run", str(scene.out_dir / "images"), "--out", str(out), "--camera", scene.camera_arg,
                 "--scale", "1.0", "--detector", str(models["detector"]),
                 "--sam-encoder", str(models["sam_encoder"]), "--sam-decoder", str(models["sam_decoder"])])
    assert code == 0, capsys.readouterr().err
    report = json.loads((out / "report.json").read_text())
    assert "segment" in json.dumps(report)
    assert len(list((out / "masks").glob("*.png"))) == 20
    assert validate_document(json.loads((out / "bim.json").read_text())) == []


def test_the_run_warns_of_walls_whose_top_and_openings_whose_edges_no_photo_showed(tmp_path):
    """A walk that looks down at a blank room sees no wall's top: its heights are lower bounds (0.5-0.9 m
    short on plain rooms), and a window whose top no view saw is as short as the photos' edge; the
    modeller is told, in the lines the CLI, the service and Revit show."""
    from image2bim.artifacts.openings import Openings, write_openings
    from image2bim.artifacts.walls import Wall, write_walls
    from image2bim.pipeline import run_warnings
    from image2bim.workspace import Workspace

    ws = Workspace(tmp_path / "ws").create()

    def wall(i, height, height_from):
        return Wall(f"w{i}", (0.0, float(i)), (4.0, float(i)), (0.0, 1.0), 0.0, height, 1.0, 0,
                    (0.0, 1.0, 0.0, -float(i)), height_from=height_from)

    write_walls(ws, [wall(0, 2.32, "wall_top"), wall(1, 2.70, "ceiling"), wall(2, 2.53, "wall_top")])
    write_openings(ws, Openings("lift", [{"id": "win0", "edges_measured": 3}, {"id": "win1", "edges_measured": 4}],
                                [{"id": "door0"}]))
    assert run_warnings(ws) == (
        "WARNING: no photo shows the top of 2 wall(s) (w0, w2): their heights, 2.32-2.53 m, are the highest the "
        "photos show (photograph where the walls meet the ceiling or the roof, or give the heights in Revit)\n"
        "WARNING: no photo shows 1 opening(s) whole (win0): the edges no photo shows are where the photos stop "
        "(their sizes are lower bounds)\n")
    write_walls(ws, [wall(1, 2.70, "ceiling")])
    write_openings(ws, Openings("lift", [{"id": "win1", "edges_measured": 4}], []))
    assert run_warnings(ws) == ""
