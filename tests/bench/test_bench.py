"""The bench's bookkeeping: figures read from stage records, rows from real evaluations, tables that fit."""

from pathlib import Path

from image2bim.bench import format_bench, metrics_row, stage_records
from image2bim.evaluate import evaluate
from image2bim.schema import load_bim
from image2bim.stages import record_stage
from image2bim.workspace import Workspace

EXAMPLE = Path(__file__).resolve().parents[2] / "shared_schema" / "examples" / "valid_small_room.json"


def test_stage_records_give_seconds_in_pipeline_order_and_the_pycolmap_share(tmp_path):
    ws = Workspace(tmp_path).create()
    for name, seconds in (("walls", 0.5), ("poses", 12.0), ("frames", 0.25)):
        counts = {"colmap_seconds": 10.0} if name == "poses" else {}
        record_stage(ws, name, {}, [], seconds, counts)
    seconds, colmap, counts = stage_records(tmp_path)
    assert list(seconds) == ["frames", "poses", "walls"]
    assert seconds["poses"] == 12.0 and colmap == 10.0 and counts["poses"]["colmap_seconds"] == 10.0


def test_a_perfect_run_gives_a_clean_row_and_no_target_marks():
    doc = load_bim(EXAMPLE)
    row = metrics_row(evaluate(doc, doc))
    assert row["iou"] == 1.0 and row["perimeter_error_pct"] == 0.0 and row["center_error_max_cm"] == 0.0
    assert row["windows"] == "2/2 (+0)" and row["doors"] == "1/1 (+0)"
    report = {"machine": {"python": "3.11", "cpus": 2}, "scenes": [{
        "kind": "room", "backend": "sparse", "openings": "lift", "metrics": row, "targets_missed": [],
        "stage_seconds": {"frames": 0.1, "poses": 10.0}, "total_seconds": 10.1, "colmap_seconds": 9.0,
        "own_seconds": 1.1, "peak_rss_mb": 500.0, "variants": [
            {"variant": "mask-noise=0.2", "metrics": row, "targets_missed": ["doors: 1 false (door9)"]}]}]}
    text = format_bench(report)
    assert "room" in text and "1.0000" in text and "0.12" in text  # own/colmap = 1.1 / 9.0
    # OpenCV's feature extraction is shown apart and is not "own": (1.1 - 0.5) / 9.0
    report["scenes"][0]["feature_seconds"] = 0.5
    row = next(line for line in format_bench(report).splitlines() if line.startswith("room sparse"))
    assert row.split()[-3:] == ["0.5", "0.07", "500"]
    assert max(len(line) for line in text.splitlines()) <= 100
    assert text.count("  *") == 1  # only the noisy variant misses a target


def test_a_failed_run_is_a_row_that_says_why():
    report = {"machine": {"python": "3.11", "cpus": 2}, "scenes": [{
        "kind": "plain-room", "backend": "sparse", "openings": "lift", "metrics": None,
        "targets_missed": ["walls: no wall found"], "stage_seconds": {"poses": 3.0}, "total_seconds": 3.0,
        "colmap_seconds": 2.5, "own_seconds": 0.5, "peak_rss_mb": None, "variants": []}]}
    text = format_bench(report)
    assert "failed: walls: no wall found" in text


def test_feature_extraction_outside_pycolmap_is_counted_apart():
    from image2bim.bench import feature_seconds

    assert feature_seconds({"poses": {"features": "opencv", "seconds_extraction": 3.2}}) == 3.2
    # pycolmap's own SIFT is in its seconds already; no poses stage, no extraction
    assert feature_seconds({"poses": {"features": "pycolmap", "seconds_extraction": 30.0}}) == 0.0
    assert feature_seconds({}) == 0.0
