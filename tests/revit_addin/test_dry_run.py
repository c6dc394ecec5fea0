# -*- coding: utf-8 -*-
"""``python revit_addin/dry_run.py BIM_JSON``: the plan as JSON, the same bytes under Python 2.7
and 3, and exit 2 with the same message on a bad file."""
from __future__ import division, print_function, unicode_literals

import io
import json
import os
import sys

import pytest

from python27_locator import find_python27, run

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DRY_RUN = os.path.join(REPO, "revit_addin", "dry_run.py")
EXAMPLES = os.path.join(REPO, "shared_schema", "examples")
FT = 1 / 0.3048
# One per kind of check (non-finite number, semantic, schema); the validator tests cover every rule.
INVALID = ["invalid_nan_height.json", "invalid_unknown_host_wall.json", "invalid_normal_not_unit.json",
           "invalid_unknown_field_wall.json", "invalid_missing_walls.json"]


def write_room(folder):
    doc = {
        "schema_version": "1.0", "units": "m",
        "source": {"engine_version": "0.1.0", "image_count": 3, "registered_images": 3,
                   "scale": {"method": "given", "factor": 1.0, "relative_uncertainty": 0.0}},
        "walls": [{"id": "a", "start": [0, 0], "end": [5, 0], "normal": [0, 1], "base_z": 0, "height": 3,
                   "confidence": 0.9},
                  {"id": "a-again", "start": [5.02, 0.01], "end": [0.01, 0.0], "normal": [0, 1], "base_z": 0,
                   "height": 3, "confidence": 0.5}],
        "windows": [{"id": "win", "host_wall_id": "a-again", "center": [2.5, 0, 1.6], "width": 1.0,
                     "height": 1.2, "confidence": 0.8}],
        "doors": [],
    }
    path = os.path.join(folder, "room.json")
    with io.open(path, "wb") as f:
        f.write(json.dumps(doc).encode("utf-8"))
    return path


def dry_run(python, *args):
    return run([python, DRY_RUN] + list(args), cwd=REPO)


def test_prints_the_plan_with_the_wall_type_thickness(tmpdir):
    path = write_room(str(tmpdir))
    code, out, err = dry_run(sys.executable, path, "--wall-thickness", "0.3")
    assert code == 0, err
    plan = json.loads(out.decode("utf-8"))
    (kept,) = plan["walls"]
    # 5.01 m "a-again" is longer than "a": it stays; its centreline is 0.15 m behind the face.
    assert kept["id"] == "a-again" and plan["removed_walls"][0]["id"] == "a"
    assert abs(kept["start_ft"][1] - (0.01 - 0.15) * FT) < 1e-6
    assert plan["openings"][0]["host"] == "a-again" and plan["options"]["wall_thickness_m"] == 0.3
    assert out.endswith(b"}\n") and b" \n" not in out


def test_bad_arguments_exit_2_without_a_traceback(tmpdir):
    path = write_room(str(tmpdir))
    code, _, err = dry_run(sys.executable, path, "--wall-thickness", "-1")
    assert code == 2 and b"--wall-thickness must be >= 0" in err and b"Traceback" not in err


def _python27_or_skip():
    if sys.version_info[0] == 2:
        pytest.skip("compared from the CPython 3 side")
    python27 = find_python27()
    if python27 is None:
        pytest.skip("no working python2.7 found on PATH or under ~/.pyenv/versions/2.7*")
    return python27


def test_python27_and_python3_print_the_same_bytes(tmpdir):
    python27 = _python27_or_skip()
    files = [write_room(str(tmpdir))]
    files += [os.path.join(EXAMPLES, n) for n in sorted(os.listdir(EXAMPLES)) if n.startswith("valid_")]
    assert len(files) >= 3
    for path in files:
        code3, out3, err3 = dry_run(sys.executable, path)
        code2, out2, err2 = dry_run(python27, path)
        assert (code3, code2) == (0, 0), (path, err3, err2)
        assert out2 == out3, path
        json.loads(out3.decode("utf-8"))


def test_invalid_files_exit_2_with_the_same_message_under_both(tmpdir):
    python27 = _python27_or_skip()
    not_json = os.path.join(str(tmpdir), "broken.json")
    with io.open(not_json, "w", encoding="utf-8") as f:
        f.write("{\"walls\": [")
    files = [os.path.join(EXAMPLES, n) for n in INVALID] + [os.path.join(str(tmpdir), "missing.json")]
    for path in files:
        code3, out3, err3 = dry_run(sys.executable, path)
        code2, out2, err2 = dry_run(python27, path)
        assert (code3, code2) == (2, 2), path
        assert out3 == out2 == b""
        assert err3 == err2, path
        assert err3.startswith(("dry_run: %s: " % path).encode("utf-8")), err3
        assert b"Traceback" not in err3


def test_a_file_that_is_not_json_exits_2_under_both(tmpdir):
    # The json modules word the parse error differently (2.7: "Expecting object", 3: "Expecting
    # value"), so only the part the add-in writes is compared.
    python27 = _python27_or_skip()
    path = os.path.join(str(tmpdir), "broken.json")
    with io.open(path, "w", encoding="utf-8") as f:
        f.write("{\"walls\": [")
    for python in (sys.executable, python27):
        code, out, err = dry_run(python, path)
        assert code == 2 and out == b""
        assert err.startswith(("dry_run: %s: not valid JSON (" % path).encode("utf-8")), err


def test_loaded_types_can_be_given_on_the_command_line(tmpdir):
    path = write_room(str(tmpdir))
    code, out, err = dry_run(sys.executable, path, "--window-type", "Fixed 1000=1.0x1.2")
    assert code == 0, err
    family_type = json.loads(out.decode("utf-8"))["openings"][0]["family_type"]
    assert (family_type["action"], family_type["name"]) == ("use", "Fixed 1000")
    code, _, err = dry_run(sys.executable, path, "--window-type", "Fixed=1.0")
    assert code == 2 and b"expected NAME=WIDTHxHEIGHT" in err
