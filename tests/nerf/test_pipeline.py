"""``--backend nerf`` end to end on the CPU: images and masks to a schema-valid bim.json."""

import json
import shutil

import pytest

from image2bim.options import NerfOptions, RunOptions, replace
from image2bim.pipeline import run_pipeline
from image2bim.schema import schema_issues

pytestmark = pytest.mark.slow


def test_run_with_the_nerf_backend_writes_a_valid_bim(small_room_sfm, tmp_path):
    scene = small_room_sfm.scene
    ws_root = tmp_path / "ws"
    shutil.copytree(small_room_sfm.ws.root, ws_root)  # frames and poses already done (pycolmap)
    nerf = replace(NerfOptions.preset("cpu-test"), holdout_every=0, steps=100, export_points=6000)
    options = RunOptions(poses=small_room_sfm.options, nerf=nerf, backend="nerf")
    result = run_pipeline(scene.out_dir / "images", ws_root, scene.out_dir / "masks", options)
    assert result.backend == "nerf" and [s.name for s in result.stages][:3] == ["frames", "poses", "nerf"]
    assert "cloud" not in [s.name for s in result.stages]
    nerf_stage = next(s for s in result.stages if s.name == "nerf")
    assert nerf_stage.result.points > 2500 and nerf_stage.result.counts["depth_observations"] > 1000
    doc = json.loads(result.bim_json.read_text())
    assert schema_issues(doc) == []
    assert len(doc["walls"]) >= 3
