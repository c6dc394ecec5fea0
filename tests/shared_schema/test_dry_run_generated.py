"""Documents generated from the schema, with duplicated walls added, go through the add-in's
import plan (what ``revit_addin/dry_run.py`` prints) without a crash, and every element is
accounted for: created, removed as a duplicate, or skipped with a reason. CPython only
(hypothesis-jsonschema)."""

import json
import math
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_jsonschema import from_schema

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "revit_addin" / "image2bim.extension" / "lib"))
sys.path.insert(0, str(REPO / "revit_addin"))
import dry_run  # noqa: E402
from image2bim_revit.config import PlanOptions  # noqa: E402
from image2bim_revit.plan import build_plan, rounded  # noqa: E402

SCHEMA = json.loads((REPO / "shared_schema" / "bim.schema.json").read_text(encoding="utf-8"))


def with_duplicates(doc, data):
    """Unique ids, hosts pointing at walls (or not), and a jittered, maybe reversed copy of some walls."""
    for i, wall in enumerate(doc["walls"]):
        wall["id"] = "w%d" % i
    pairs = []
    for wall in list(doc["walls"]):
        if not data.draw(st.booleans(), label="duplicate?"):
            continue
        jitter = data.draw(st.lists(st.floats(-0.03, 0.03), min_size=4, max_size=4), label="jitter")
        start = [wall["start"][0] + jitter[0], wall["start"][1] + jitter[1]]
        end = [wall["end"][0] + jitter[2], wall["end"][1] + jitter[3]]
        if data.draw(st.booleans(), label="reversed?"):
            start, end = end, start
        copy = dict(wall, id=wall["id"] + "-again", start=start, end=end)
        doc["walls"].append(copy)
        pairs.append((wall, copy))
    wall_ids = [w["id"] for w in doc["walls"]]
    for key in ("doors", "windows"):
        for i, opening in enumerate(doc[key]):
            opening["id"] = "%s%d" % (key[:-1], i)
            if wall_ids and data.draw(st.booleans(), label="real host?"):
                opening["host_wall_id"] = data.draw(st.sampled_from(wall_ids), label="host")
    return pairs


# Generating from the schema is the slow part (~10 s for 50 documents on a loaded 2-core machine).
@pytest.mark.slow
@settings(max_examples=50, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
@given(from_schema(SCHEMA), st.floats(0.0, 0.5), st.data())
def test_generated_documents_with_duplicates_plan_without_a_crash(doc, thickness, data):
    pairs = with_duplicates(doc, data)
    plan = build_plan(doc, PlanOptions(wall_thickness_m=thickness))
    json.dumps(rounded(plan), sort_keys=True, allow_nan=False)

    kept = set(w["id"] for w in plan["walls"])
    removed = set(r["id"] for r in plan["removed_walls"])
    skipped = set(s["id"] for s in plan["skipped"])
    for wall in doc["walls"]:
        assert [wall["id"] in kept, wall["id"] in removed, wall["id"] in skipped].count(True) == 1
    for r in plan["removed_walls"]:
        assert r["replaced_by"] in kept and r["reason"].startswith("duplicate of ")
    for wall, copy in pairs:
        length = math.hypot(wall["end"][0] - wall["start"][0], wall["end"][1] - wall["start"][1])
        if length >= 2.0 and any(wall["normal"]):
            assert not (wall["id"] in kept and copy["id"] in kept), (wall, copy)
    placed = set(o["id"] for o in plan["openings"])
    for opening in doc["doors"] + doc["windows"]:
        assert (opening["id"] in placed) != (opening["id"] in skipped)
    for opening in plan["openings"]:
        assert opening["host"] in kept and opening["distance_to_host_m"] <= 0.5


def test_dry_run_main_prints_a_generated_document(tmp_path, capsys):
    doc = {"schema_version": "1.0", "units": "m",
           "source": {"engine_version": "x", "image_count": 0, "registered_images": 0,
                      "scale": {"method": "unscaled", "factor": 1.0, "relative_uncertainty": 0.0}},
           "walls": [{"id": "a", "start": [0, 0], "end": [1, 0], "normal": [0, 1], "base_z": 0,
                      "height": 1, "confidence": 1}], "windows": [], "doors": []}
    path = tmp_path / "doc.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert dry_run.main([str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["counts"]["walls"] == 1
