"""The scale-cue bench's rows: each cue a run measured, and the door height on its lifted doors."""

import pytest

from image2bim.bench.scale import _summary, cue_rows, format_scale_bench


def _cue(name, factor, rel, used=True, **detail):
    return {"name": name, "factor": factor, "relative_uncertainty": rel, "used": used, "detail": detail}


def test_the_lifted_door_cue_is_a_row_of_its_own_whether_applied_or_only_checked():
    # Checked (it moved the fused scale by less than its error): the record's cue is a row beside the
    # orient stage's door cue, which is what the run kept.
    alignment = {"cues": [_cue("door_height", 0.670, 0.063, used=False), _cue("marker", 0.876, 0.003)]}
    lifted = {"cue": _cue("door_height", 0.8773, 0.0028, **{"from": "openings"}), "applied": False}
    rows = cue_rows(alignment, lifted, truth=0.8780)
    assert [(r["name"], r["used"]) for r in rows] == [("door_height", False), ("marker", True), ("door_lifted", False)]
    assert rows[0]["true_error"] == pytest.approx(0.670 / 0.878 - 1)
    assert rows[2]["true_error"] == pytest.approx(0.8773 / 0.878 - 1) and rows[2]["checked"]
    # Applied: the alignment's door cue is the lifted one, named so, and not listed twice; the orient
    # stage's, which it replaced, is the record's.
    applied = {"cues": [_cue("door_height", 0.8773, 0.0028, **{"from": "openings"})]}
    rows = cue_rows(applied, {**lifted, "applied": True, "replaced": _cue("door_height", 0.670, 0.063)}, truth=0.8780)
    assert [(r["name"], r["used"]) for r in rows] == [("door_height", False), ("door_lifted", True)]
    assert rows[0]["replaced"] and rows[0]["true_error"] == pytest.approx(0.670 / 0.878 - 1)
    assert [r["name"] for r in cue_rows(applied, {**lifted, "applied": True}, 0.878)] == ["door_lifted"]
    # No lifted record (no door height, or another openings method): the alignment's cues alone.
    assert [r["name"] for r in cue_rows(alignment, None, 0.878)] == ["door_height", "marker"]


def test_the_summary_counts_a_cue_calibrated_when_its_true_error_is_within_twice_its_reported_one():
    rows = [{"kind": "room", "variant": "ids", "cues": cue_rows(
        {"cues": [_cue("door_height", 1.03, 0.01)]}, {"cue": _cue("door_height", 1.001, 0.002), "applied": False}, 1.0),
        "fused": {"name": "door_height", "factor": 1.03, "relative_uncertainty": 0.01, "true_error": 0.03}}]
    summary = _summary(rows)
    assert summary["door_height"]["calibrated"] == 0 and summary["door_lifted"]["calibrated"] == 1
    assert summary["door_height"]["max_error"] == pytest.approx(0.03)
    text = format_scale_bench({"rows": rows, "summary": summary})
    assert "door_lifted (checked)" in text and "NO" in text


def test_a_run_with_the_door_height_alone_is_a_row_and_one_that_failed_counts_against_it(tmp_path):
    """Most users give the door height only: that run's scale is the row door_only; a failed one is
    a run of it that no reported error covers."""
    import json

    from image2bim.bench.scale import door_only_row

    (tmp_path / "alignment.json").write_text(json.dumps(
        {"scale": {"method": "door_height", "factor": 0.6236, "relative_uncertainty": 0.12}}))
    row = door_only_row(tmp_path, truth=0.5288)
    assert row["name"] == "door_only" and row["true_error"] == pytest.approx(0.6236 / 0.5288 - 1)
    fused = {"name": "fused", "factor": 0.5288, "relative_uncertainty": 0.001, "true_error": 0.0}
    rows = [{"kind": "plain-room", "variant": "noise-0.1", "cues": [row], "fused": fused},
            {"kind": "plain-room", "variant": "noise-0.2", "cues": [], "fused": fused,
             "door_only_error": "orient: no door found"}]
    summary = _summary(rows)
    assert summary["door_only"]["runs"] == 2 and summary["door_only"]["calibrated"] == 1
    text = format_scale_bench({"rows": rows, "summary": summary})
    assert "door_only" in text and "failed: orient: no door found" in text
