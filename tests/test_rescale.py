"""``image2bim rescale``: a finished run gets a measured length and its walls become exact, poses untouched."""

import json
import shutil

import pytest

from image2bim.cli import main
from image2bim.cloud import build_labelled_cloud
from image2bim.errors import InputError
from image2bim.evaluate import evaluate
from image2bim.export import export_bim
from image2bim.openings import extract_openings
from image2bim.orient import orient_and_scale
from image2bim.progress import Progress
from image2bim.rescale import rescale
from image2bim.schema import load_bim
from image2bim.walls import extract_walls
from image2bim.workspace import Workspace


class _Stages(Progress):
    def __init__(self):
        super().__init__()
        self.names = []

    def start_stage(self, name):
        self.names.append(name)
        super().start_stage(name)


@pytest.fixture()
def unscaled_run(small_room_sfm, tmp_path):
    ws = Workspace(tmp_path / "ws")
    shutil.copytree(small_room_sfm.ws.root, ws.root)
    build_labelled_cloud(ws)
    orient_and_scale(ws)
    extract_walls(ws)
    extract_openings(ws)
    export_bim(ws)
    return ws, small_room_sfm.scene


@pytest.mark.slow
def test_a_measured_wall_rescales_the_run_to_the_true_size(unscaled_run):
    ws, scene = unscaled_run
    doc = load_bim(ws.bim_json)
    assert doc["source"]["scale"]["method"] == "unscaled"
    truth = load_bim(scene.out_dir / "gt_bim.json")
    longest = max(doc["walls"], key=lambda w: (w["end"][0] - w["start"][0]) ** 2 + (w["end"][1] - w["start"][1]) ** 2)
    true_long = max(((w["end"][0] - w["start"][0]) ** 2 + (w["end"][1] - w["start"][1]) ** 2) ** 0.5
                    for w in truth["walls"])
    poses_before = ws.poses_json.read_bytes()
    progress = _Stages()
    res = rescale(ws, {"known_lengths": ((longest["id"], true_long),)}, progress)
    assert res.method == "known_length" and res.before == 1.0
    # No door height: no door is measured on the walls.
    assert progress.names == ["orient", "walls", "openings", "layout", "export"]
    after = load_bim(ws.bim_json)
    assert after["source"]["scale"]["method"] == "known_length"
    assert after["source"]["scale"]["cues"][0]["name"] == "known_length"
    metrics = evaluate(after, truth)
    assert metrics.area.iou > 0.97 and abs(100.0 - metrics.perimeter.accuracy_pct) < 1.5
    assert ws.poses_json.read_bytes() == poses_before  # poses untouched
    report = json.loads(ws.report_json.read_text())
    assert report["scale"]["cues"][0]["detail"]["measured"][0]["wall"] == longest["id"]


def test_rescale_needs_a_finished_run_and_a_cue(tmp_path, capsys):
    with pytest.raises(InputError, match="no finished run to rescale"):
        rescale(Workspace(tmp_path).create(), {"scale": 2.0})
    assert main(["rescale", str(tmp_path)]) == 2
    assert "give a scale cue" in capsys.readouterr().err
    assert main(["rescale", str(tmp_path), "--known-length", "w3"]) == 2
    assert "--known-length: expected WALL=METRES" in capsys.readouterr().err


@pytest.mark.slow
def test_the_doors_measured_on_the_walls_scale_an_unscaled_run_and_are_remembered(unscaled_run):
    from image2bim.artifacts.alignment import load_alignment
    from image2bim.options import OpeningOptions, OrientOptions, WallOptions
    from image2bim.rescale import lifted_doors, lifted_memo

    ws, scene = unscaled_run
    door_h = json.loads((scene.out_dir / "scene.json").read_text())["door_height_m"]
    # Sfm units (unscaled); the openings stage set the doors' feet on their walls' bases (on_floor).
    bases = {w["id"]: w["base_z"] for w in json.loads(ws.walls_json.read_text())["walls"]}
    doors = json.loads(ws.openings_json.read_text())["doors"]
    assert all(d["z_range"][0] == pytest.approx(bases[d["host_wall_id"]], abs=1e-4) for d in doors)
    heights = [d["height"] for d in doors]
    orient_opts, walls_opts, openings_opts = OrientOptions(door_height_m=door_h), WallOptions(), OpeningOptions()
    assert lifted_memo(ws, orient_opts, walls_opts, openings_opts) == ((), False)
    cue = lifted_doors(ws, orient_opts, walls_opts, openings_opts)
    assert cue.factor == pytest.approx(door_h / sorted(heights)[len(heights) // 2], rel=1e-3)
    alignment = load_alignment(ws)
    assert alignment.scale_method == "door_height" and alignment.scale_factor == pytest.approx(cue.factor)
    assert alignment.cues[0]["detail"]["from"] == "openings"
    export_bim(ws)
    metrics = evaluate(load_bim(ws.bim_json), load_bim(scene.out_dir / "gt_bim.json"))
    assert metrics.area.iou > 0.97 and abs(100.0 - metrics.perimeter.accuracy_pct) < 1.5
    # A resumed run hands the same cue to the orient stage, which is then up to date.
    memo, measured = lifted_memo(ws, orient_opts, walls_opts, openings_opts)
    assert measured and memo[0].factor == cue.factor
    assert orient_and_scale(ws, orient_opts, extra_cues=memo).skipped


def test_a_door_on_a_wall_drawn_from_the_floor_line_alone_counts_too(unscaled_run):
    """A plain room's walls all come from the masks' floor lines; its doors lifted onto them are its
    best scale cue (seed 116: 0.08 % off, where the orient stage's door cue was 12.9 % off)."""
    from image2bim.options import OpeningOptions, OrientOptions, WallOptions
    from image2bim.rescale import lifted_doors

    ws, scene = unscaled_run
    door_h = json.loads((scene.out_dir / "scene.json").read_text())["door_height_m"]
    doc = json.loads(ws.walls_json.read_text())
    for w in doc["walls"]:
        w["sources"] = ["floor_line"]
    ws.walls_json.write_text(json.dumps(doc))
    doors = [d["id"] for d in json.loads(ws.openings_json.read_text())["doors"] if d.get("pixel_m")]
    cue = lifted_doors(ws, OrientOptions(door_height_m=door_h), WallOptions(), OpeningOptions())
    assert doors and [d["id"] for d in cue.detail["doors"]] == doors


def test_the_lifted_doors_replace_the_orient_cue_where_they_disagree_or_are_known_much_better():
    from image2bim.options import OrientOptions
    from image2bim.rescale import lifted_replaces

    opts = OrientOptions()
    assert lifted_replaces(0.012, 0.003, 0.004, opts)  # 1.2 % apart, each about 0.3 %: one is wrong
    assert not lifted_replaces(0.002, 0.003, 0.004, opts)  # they agree and are as precise: no rerun
    assert lifted_replaces(-0.002, 0.0028, 0.469, opts)  # they agree, but the run said 47 %
    assert not lifted_replaces(0.0, 0.003, 0.005, opts)
    assert lifted_replaces(float("inf"), 0.003, 1.0, opts)  # an unscaled run
    assert not lifted_replaces(0.002, 0.003, 0.469, OrientOptions(door_lifted_precision_ratio=0.0))
    # They agree, the lifted doors are three where the orient stage used one, and not much less precise.
    assert lifted_replaces(0.0058, 0.0060, 0.0049, opts, more_doors=True)
    assert not lifted_replaces(0.0058, 0.0060, 0.0049, opts, more_doors=False)
    # More doors, but one of them false (a window's reflection called door): 91 % against 0.1 %.
    assert not lifted_replaces(0.71, 0.91, 0.001, opts, more_doors=True)
    # Apart by about their combined error, or less, neither is shown wrong: no rerun. A noisy plain
    # room's lifted door read 18 % off (12 %), its orient cue 0.4 % (7.4 %); a room's lifted door
    # -0.46 % (0.32 %) against -0.09 % (0.18 %), and taking it cost IoU 1.000 -> 0.993.
    assert not lifted_replaces(0.18, 0.12, 0.074, opts)
    assert not lifted_replaces(-0.0037, 0.0032, 0.0018, opts)
    assert lifted_replaces(-0.0037, 0.0032, 0.0018, OrientOptions(door_lifted_disagreement_sd=1.0))
