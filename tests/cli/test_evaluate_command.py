"""``image2bim evaluate PRED GT``: table, --json, --targets and exit codes."""

import json
from pathlib import Path

from image2bim.cli import main

ROOM = Path(__file__).resolve().parents[2] / "shared_schema" / "examples" / "valid_small_room.json"


def test_table_for_a_document_against_itself(capsys):
    assert main(["evaluate", str(ROOM), str(ROOM)]) == 0
    out = capsys.readouterr().out
    assert "Precision / Recall / F1 / IoU  1.000 / 1.000 / 1.000 / 1.000" in out
    assert "Windows (found/missed/false)" in out and "2/0/0" in out
    assert max(len(line) for line in out.splitlines()[1:]) <= 80


def test_json_prints_the_full_result(capsys):
    assert main(["evaluate", str(ROOM), str(ROOM), "--json", "--targets", "interior"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["area"]["iou"] == 1.0 and d["perimeter"]["true_m"] == 18.0
    assert d["doors"]["found"] == 1 and d["failed_targets"] == []


def test_missed_targets_are_listed_but_the_exit_is_0(tmp_path, capsys):
    doc = json.loads(ROOM.read_text())
    doc["doors"] = []
    pred = tmp_path / "pred.json"
    pred.write_text(json.dumps(doc))
    assert main(["evaluate", str(pred), str(ROOM), "--targets", "interior"]) == 0
    out = capsys.readouterr().out
    assert "Targets (interior): 1 missed" in out and "doors: 1 of 1 missed (door-1)" in out


def test_unreadable_or_invalid_input_exits_2_naming_the_file(tmp_path, capsys):
    missing = tmp_path / "missing.json"
    assert main(["evaluate", str(missing), str(ROOM)]) == 2
    assert "missing.json" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text('{"walls": 3}')
    assert main(["evaluate", str(ROOM), str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.json" in err and "not a valid bim.json" in err
