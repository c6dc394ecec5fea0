"""The two validators of bim.json agree: the engine's (``jsonschema``) and the add-in's own.

Same verdicts, and in fact the same ``(path, message)`` lists, on every example, on documents
hypothesis-jsonschema generates from the schema, and on broken copies of them.
"""

import copy
import functools
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_jsonschema import from_schema
from jsonschema import Draft202012Validator

from image2bim import schema as engine

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "shared_schema" / "examples"
sys.path.insert(0, str(REPO / "revit_addin" / "image2bim.extension" / "lib"))
from image2bim_revit import validation as addin  # noqa: E402

SCHEMA = engine.load_schema()
JSONSCHEMA = Draft202012Validator(SCHEMA)
# Generation dominates the run time; shorter lists keep it small and are still documents of the
# real schema (every generated one is checked against SCHEMA, not this copy).
GENERATING_SCHEMA = copy.deepcopy(SCHEMA)
for _kind in ("walls", "windows", "doors"):
    GENERATING_SCHEMA["properties"][_kind]["maxItems"] = 6
DOCUMENTS = from_schema(GENERATING_SCHEMA)
HYPOTHESIS = settings(max_examples=100, deadline=None, derandomize=True,
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                             HealthCheck.filter_too_much])


def make_examples():
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GENERATOR = make_examples()
EXAMPLE_NAMES = sorted(p.name for p in EXAMPLES.glob("*.json"))


def both(doc):
    """Full issue lists from both halves, asserted identical."""
    mine, theirs = engine.validate_document(doc), addin.validate_document(doc, SCHEMA)
    assert mine == theirs
    return mine


def schema_verdicts(doc):
    """Schema-only verdicts (True: valid) of jsonschema and of the add-in, asserted identical."""
    reference = JSONSCHEMA.is_valid(doc)
    assert (addin.validate(doc, SCHEMA) == []) == reference
    assert (engine.schema_issues(doc) == []) == reference
    return reference


# -------------------------------------------------------------------------------------- schema

def test_schema_is_a_valid_draft_2020_12_schema_with_version_1_0():
    Draft202012Validator.check_schema(SCHEMA)
    assert SCHEMA["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert SCHEMA["properties"]["schema_version"] == {"description": "Version of this contract.",
                                                      "const": "1.0"}
    assert addin.load_schema() == SCHEMA


def test_the_issue_s_field_names_are_in_the_schema():
    props = SCHEMA["properties"]
    assert set(SCHEMA["required"]) == {"schema_version", "units", "source", "walls", "windows", "doors"}
    wall = props["walls"]["items"]
    assert set(wall["properties"]) == {"id", "start", "end", "normal", "base_z", "height", "thickness",
                                       "confidence"}
    assert "thickness" not in wall["required"]
    for kind in ("windows", "doors"):
        opening = props[kind]["items"]
        assert set(opening["properties"]) == {"id", "host_wall_id", "center", "width", "height", "depth",
                                              "confidence"}
        assert "depth" not in opening["required"]
    assert {"engine_version", "image_count", "registered_images", "scale"} <= set(props["source"]["required"])


# ------------------------------------------------------------------------------------ examples

def test_committed_examples_are_what_the_generator_writes():
    expected = GENERATOR.all_examples()
    assert sorted(expected) == EXAMPLE_NAMES
    for name, text in expected.items():
        assert (EXAMPLES / name).read_text(encoding="utf-8") == text, \
            f"{name} is stale: run python shared_schema/examples/make_examples.py"


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_both_halves_give_each_example_the_verdict_its_name_says(name):
    issues = both(engine.read_json(EXAMPLES / name))
    if name.startswith("valid_"):
        assert issues == []
        return
    rule = name[len("invalid_"):-len(".json")]
    _, where = GENERATOR.INVALID[rule]
    assert issues, f"{name} was accepted"
    for path, _message in issues:
        assert path == where or path.startswith(where + ".") or path.startswith(where + "["), \
            f"{name}: error at {path}, expected at {where}"


# ------------------------------------------------------------------------- generated documents

def repaired(doc):
    """A schema-valid generated document made semantically valid too: unique ids, real hosts,
    non-zero walls, unit normals (perpendicular to the face line)."""
    doc = copy.deepcopy(doc)
    for i, wall in enumerate(doc["walls"]):
        wall["id"] = f"wall-{i}"
        (x0, y0), (x1, y1) = wall["start"], wall["end"]
        if math.hypot(x1 - x0, y1 - y0) < 1e-3:
            x1 = x0 + 1.0 if x0 <= 0 else x0 - 1.0
            wall["end"] = [x1, y1]
        length = math.hypot(x1 - x0, y1 - y0)
        wall["normal"] = [-(y1 - y0) / length, (x1 - x0) / length]
    for kind in ("windows", "doors"):
        if not doc["walls"]:
            doc[kind] = []
        for i, opening in enumerate(doc[kind]):
            opening["id"] = f"{kind}-{i}"
            opening["host_wall_id"] = doc["walls"][i % len(doc["walls"])]["id"]
    return doc


@pytest.mark.slow
@HYPOTHESIS
@given(DOCUMENTS)
def test_generated_documents_pass_both_schema_checks_and_both_give_the_same_semantic_texts(doc):
    assert schema_verdicts(doc) is True
    # Raw generated documents reuse ids and name missing hosts: both halves word it alike.
    assert engine.check_semantics(doc) == addin.check_semantics(doc)
    assert both(repaired(doc)) == []


MUTATIONS = ("drop_required", "wrong_type", "nan", "negative_height", "extra_field")


def objects_with_schemas(doc):
    """(object, its schema, its path parts) for the document, its source, scale and every element."""
    props = SCHEMA["properties"]
    yield doc, SCHEMA, []
    yield doc["source"], props["source"], ["source"]
    yield doc["source"]["scale"], props["source"]["properties"]["scale"], ["source", "scale"]
    for kind in ("walls", "windows", "doors"):
        for i, item in enumerate(doc[kind]):
            yield item, props[kind]["items"], [kind, i]


def wrong_type_for(schema_type):
    return {"string": 7, "number": "7", "integer": 7.5, "array": {"x": 1}, "object": [1]}[schema_type]


@pytest.mark.slow
@HYPOTHESIS
@given(DOCUMENTS, st.sampled_from(MUTATIONS), st.data())
def test_mutated_documents_are_rejected_by_both(doc, mutation, data):
    doc = repaired(doc)
    targets = list(objects_with_schemas(doc))
    obj, obj_schema, parts = data.draw(st.sampled_from(targets))
    if mutation == "drop_required":
        del obj[data.draw(st.sampled_from(obj_schema["required"]))]
    elif mutation == "wrong_type":
        name = data.draw(st.sampled_from(sorted(k for k, v in obj_schema["properties"].items()
                                                if "type" in v and k in obj)))
        obj[name] = wrong_type_for(obj_schema["properties"][name]["type"])
    elif mutation == "nan":
        numeric = sorted(k for k, v in obj_schema["properties"].items()
                         if v.get("type") in ("number", "integer") and k in obj)
        if not numeric:  # the top level has no numbers of its own
            obj, numeric = doc["source"], ["image_count"]
        obj[data.draw(st.sampled_from(numeric))] = float("nan")
    elif mutation == "negative_height":
        if not doc["walls"]:
            doc["walls"].append(GENERATOR.small_room()["walls"][0])
        doc["walls"][0]["height"] = -data.draw(st.floats(0, 1000))
    else:
        obj[data.draw(st.sampled_from(["colour", "note", "zz", "Id"]))] = 1
    issues = both(doc)
    assert issues, f"{mutation} at {engine.json_path(parts)} was accepted"
    if mutation != "nan":
        assert schema_verdicts(doc) is False


# ----------------------------------------------------------------------------- semantic texts

SEMANTIC_BREAKS = {
    "duplicate wall id": lambda d: d["walls"][1].__setitem__("id", "wall-1"),
    "duplicate across kinds": lambda d: d["windows"][1].__setitem__("id", "door-1"),
    "unknown host": lambda d: d["doors"][0].__setitem__("host_wall_id", "wall-99"),
    "host is an opening": lambda d: d["windows"][0].__setitem__("host_wall_id", "door-1"),
    "zero-length wall": lambda d: d["walls"][0].__setitem__("end", [0.0, 0.0]),
    "short wall": lambda d: d["walls"][0].__setitem__("end", [5e-7, 0.0]),
    "long normal": lambda d: d["walls"][2].__setitem__("normal", [0.0, -1.01]),
    "zero normal": lambda d: d["walls"][2].__setitem__("normal", [0.0, 0.0]),
    "nan": lambda d: d["source"]["scale"].__setitem__("factor", float("nan")),
    "infinity in a list": lambda d: d["windows"][0]["center"].__setitem__(2, float("-inf")),
}


@pytest.mark.parametrize("rule", sorted(SEMANTIC_BREAKS))
def test_semantic_texts_are_identical_in_both_halves(rule):
    doc = GENERATOR.small_room()
    SEMANTIC_BREAKS[rule](doc)
    mine = engine.check_semantics(doc)
    assert mine, rule
    assert mine == addin.check_semantics(doc)
    assert both(doc)


def test_semantic_texts_word_for_word():
    doc = GENERATOR.small_room()
    for rule in ("duplicate across kinds", "unknown host", "short wall", "zero normal", "nan"):
        SEMANTIC_BREAKS[rule](doc)
    assert engine.check_semantics(doc) == addin.check_semantics(doc) == [
        # Walls, then windows, then doors: the later one is the duplicate.
        ("$.doors[0].host_wall_id", 'host_wall_id "wall-99" names no wall'),
        ("$.doors[0].id", 'duplicate id "door-1" (first used at $.windows[1].id)'),
        ("$.source.scale.factor", "NaN is not allowed: numbers must be finite"),
        ("$.walls[0]", "zero-length wall: start and end are 5e-07 m apart (minimum 1e-06 m)"),
        ("$.walls[2].normal", "normal is not a unit vector: its length is 0 (allowed 1 +/- 0.001)"),
    ]


# ---------------------------------------------------------------------------- Python 2.7 add-in

PY27_SCRIPT = r"""
import io, json, sys
sys.path.insert(0, sys.argv[1])
from image2bim_revit import validation
with io.open(sys.argv[2], encoding="utf-8") as f:
    docs = json.load(f)
out = [validation.validate_document(doc) for doc in docs]
sys.stdout.write(json.dumps(out))
"""


@functools.lru_cache(maxsize=1)
def python27():
    """A working Python 2.7 (a pyenv shim may exist and still refuse), or None."""
    candidates = [os.environ.get("PYTHON27"), "/root/.pyenv/versions/2.7.18/bin/python2.7",
                  shutil.which("python2.7"), shutil.which("python2")]
    for exe in filter(None, candidates):
        try:
            proc = subprocess.run([exe, "-c", "import sys; print(sys.version_info[:2])"],
                                  capture_output=True, text=True, timeout=30)
        except OSError:
            continue
        if proc.returncode == 0 and proc.stdout.strip() == "(2, 7)":
            return exe
    return None


@pytest.mark.skipif(python27() is None, reason="no python2.7 on this machine")
def test_python_2_7_add_in_reports_exactly_what_python_3_reports(tmp_path):
    docs = [engine.read_json(EXAMPLES / name) for name in EXAMPLE_NAMES]
    for rule in sorted(SEMANTIC_BREAKS):
        doc = GENERATOR.small_room()
        SEMANTIC_BREAKS[rule](doc)
        docs.append(doc)
    odd = GENERATOR.small_room()
    odd["walls"][0]["caf\u00e9 \U0001F4A9"] = 1
    odd["windows"][0]["id"] = "\u00e9" * 3
    odd["doors"][0]["id"] = "\u00e9" * 3
    odd["source"]["image_count"] = 2 ** 70
    docs += [odd, None, [], "text", {"walls": [{"start": True}]}]
    path = tmp_path / "docs.json"
    path.write_text(json.dumps(docs), encoding="utf-8")
    lib = REPO / "revit_addin" / "image2bim.extension" / "lib"
    proc = subprocess.run([python27(), "-c", PY27_SCRIPT, str(lib), str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    py2 = [[tuple(issue) for issue in issues] for issues in json.loads(proc.stdout)]
    py3 = [addin.validate_document(doc, SCHEMA) for doc in docs]
    assert py2 == py3
    assert py3 == [engine.validate_document(doc) for doc in docs]
    assert sum(bool(issues) for issues in py3) == len(docs) - 2  # all but the two valid examples
