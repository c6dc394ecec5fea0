"""The bim.json contract on the engine side: the schema, validation and loading.

The schema is ``shared_schema/bim.schema.json`` (draft 2020-12), installed as package data of
``image2bim.schema_data``; every length is metres, world frame, z up. ``jsonschema`` (the reference
implementation) checks it; then come the checks no schema can express:

- every number finite (Python's ``json`` reads ``NaN`` and ``Infinity``; JSON has neither);
- ids unique across walls, windows and doors; every ``host_wall_id`` names a wall;
- no zero-length wall (``start`` and ``end`` at least ``MIN_WALL_LENGTH_M`` apart);
- every wall ``normal`` of unit length (within ``NORMAL_UNIT_TOLERANCE``).

The finite check always runs; the others only on a document the schema accepted. The add-in
(``revit_addin/.../image2bim_revit/validation.py``) makes the same checks with the same texts and
the same paths; tests/shared_schema keeps the two halves in step.

An error is ``(json_path, message)`` with ``json_path`` like ``$.walls[0].height`` (``$`` is the
root, ``["odd key"]`` for keys that are not identifiers), sorted by path.
"""

from __future__ import annotations

import json
import math
import re
from functools import lru_cache
from importlib import resources

from .errors import InputError

#: Shortest wall face line, metres; below it start and end count as the same point.
MIN_WALL_LENGTH_M = 1e-6
#: Largest allowed | |normal| - 1 |.
NORMAL_UNIT_TOLERANCE = 1e-3

SCHEMA_RESOURCE = "bim.schema.json"
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_OPENING_LISTS = ("windows", "doors")

Issue = tuple[str, str]


@lru_cache(maxsize=1)
def _schema_text() -> str:
    return resources.files("image2bim.schema_data").joinpath(SCHEMA_RESOURCE).read_text("utf-8")


def load_schema() -> dict:
    """The bim.json schema as a fresh dict (callers may change their copy)."""
    return json.loads(_schema_text())


@lru_cache(maxsize=1)
def _validator():
    from jsonschema import Draft202012Validator

    return Draft202012Validator(load_schema())


# ---------------------------------------------------------------------------------------- paths

def json_path(parts) -> str:
    """``["walls", 0, "height"]`` -> ``$.walls[0].height``; odd keys are quoted JSON strings."""
    out = ["$"]
    for part in parts:
        if isinstance(part, int) and not isinstance(part, bool):
            out.append(f"[{part}]")
        elif _IDENTIFIER.match(part):
            out.append("." + part)
        else:
            out.append("[" + _quote(part) + "]")
    return "".join(out)


def _quote(text: str) -> str:
    return json.dumps(text, ensure_ascii=True)


def _path_sort_key(path: str):
    # Indices sort as numbers ($.walls[2] before $.walls[10]); the add-in sorts the same way.
    return [(0, int(tok), "") if tok.isdigit() else (1, 0, tok)
            for tok in re.split(r"\[(\d+)\]", path)]


def _sorted(issues: list[Issue]) -> list[Issue]:
    return sorted(issues, key=lambda issue: (_path_sort_key(issue[0]), issue[1]))


def _non_finite_name(value: float) -> str:
    if math.isnan(value):
        return "NaN"
    return "Infinity" if value > 0 else "-Infinity"


# ------------------------------------------------------------------------------------ checking

def schema_issues(doc) -> list[Issue]:
    """What ``jsonschema`` finds, worded as the add-in words it, one issue per unknown field or
    missing field so the path and message name it."""
    issues, required_done = [], set()
    for error in _validator().iter_errors(doc):
        parts = list(error.absolute_path)
        keyword, limit = error.validator, error.validator_value
        if keyword == "additionalProperties" and limit is False:
            allowed = error.schema.get("properties", {})
            for name in sorted(set(error.instance) - set(allowed)):
                issues.append((json_path(parts + [name]), _unknown_field(name, allowed)))
        elif keyword == "required":
            # jsonschema yields one error per missing name without saying which; list them all once.
            if json_path(parts) not in required_done:
                required_done.add(json_path(parts))
                issues += [(json_path(parts), _message("required", error.instance, name))
                           for name in limit if name not in error.instance]
        elif keyword in _KNOWN or keyword is None:
            issues.append((json_path(parts), _message(keyword or "false", error.instance, limit)))
        else:
            issues.append((json_path(parts), error.message))
    return _sorted(issues)


_KNOWN = {"type", "const", "enum", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum",
          "minLength", "maxLength", "minItems", "maxItems"}

_BOUND_TEXTS = {
    "minimum": "%s is less than the minimum %s",
    "maximum": "%s is greater than the maximum %s",
    "exclusiveMinimum": "%s is not greater than %s",
    "exclusiveMaximum": "%s is not less than %s",
}


def _message(keyword: str, value, limit) -> str:
    """The text of a failed assertion, word for word the add-in validator's."""
    if keyword == "type":
        names = [limit] if isinstance(limit, str) else limit
        return "%s is not of type %s" % (_show(value), " or ".join(names))
    if keyword == "const":
        return "must be %s, got %s" % (_show(limit), _show(value))
    if keyword == "enum":
        return "%s is not one of %s" % (_show(value), ", ".join(_show(v) for v in limit))
    if keyword in _BOUND_TEXTS:
        return _BOUND_TEXTS[keyword] % (_show(value), _show(limit))
    if keyword in ("minLength", "maxLength"):
        return "string of %d characters, %s %s" % (
            len(value), "fewer than the minimum" if keyword == "minLength"
            else "more than the maximum", _show(limit))
    if keyword in ("minItems", "maxItems"):
        return "%d items, %s %s" % (len(value), "fewer than the minimum" if keyword == "minItems"
                                    else "more than the maximum", _show(limit))
    if keyword == "required":
        return "missing required field %s" % _quote(limit)
    return "no value is allowed here"


def _unknown_field(name: str, properties) -> str:
    return "unknown field %s; allowed fields: %s" % (_quote(name), ", ".join(sorted(properties)) or "none")


def _show(value) -> str:
    """A short JSON rendering of an instance value (the same text the add-in prints)."""
    if isinstance(value, float) and not math.isfinite(value):
        return _non_finite_name(value)
    try:
        text = json.dumps(value, ensure_ascii=True, sort_keys=True)
    except (TypeError, ValueError):
        text = "<%s>" % type(value).__name__
    return text[:57] + "..." if len(text) > 60 else text


def check_finite(doc) -> list[Issue]:
    """Every NaN or infinity in ``doc``, wherever it is."""
    issues: list[Issue] = []

    def walk(value, parts):
        if isinstance(value, float):
            if not math.isfinite(value):
                issues.append((json_path(parts),
                               f"{_non_finite_name(value)} is not allowed: numbers must be finite"))
        elif isinstance(value, list):
            for index, item in enumerate(value):
                walk(item, parts + [index])
        elif isinstance(value, dict):
            for key, item in value.items():
                walk(item, parts + [key])

    walk(doc, [])
    return _sorted(issues)


def check_semantics(doc) -> list[Issue]:
    """The finite check plus ids, hosts, wall lengths and normals (for a schema-valid document)."""
    issues = check_finite(doc)
    if isinstance(doc, dict):
        issues += _id_issues(doc) + _wall_issues(doc)
    return _sorted(issues)


def _elements(doc: dict, list_name: str):
    items = doc.get(list_name)
    if isinstance(items, list):
        for index, item in enumerate(items):
            if isinstance(item, dict):
                yield index, item


def _id_issues(doc: dict) -> list[Issue]:
    issues, first_seen = [], {}
    for list_name in ("walls", *_OPENING_LISTS):
        for index, item in _elements(doc, list_name):
            ident = item.get("id")
            if not isinstance(ident, str):
                continue
            here = json_path([list_name, index, "id"])
            if ident in first_seen:
                issues.append((here, f"duplicate id {_quote(ident)} (first used at {first_seen[ident]})"))
            else:
                first_seen[ident] = here
    wall_ids = {item.get("id") for _, item in _elements(doc, "walls")}
    for list_name in _OPENING_LISTS:
        for index, item in _elements(doc, list_name):
            host = item.get("host_wall_id")
            if isinstance(host, str) and host not in wall_ids:
                issues.append((json_path([list_name, index, "host_wall_id"]),
                               f"host_wall_id {_quote(host)} names no wall"))
    return issues


def _plan_vector(value):
    """``[x, y]`` as two floats, or None if it is not two numbers finite as floats."""
    if not (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        return None
    try:
        x, y = float(value[0]), float(value[1])
    except OverflowError:
        return None
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


def _wall_issues(doc: dict) -> list[Issue]:
    issues = []
    for index, wall in _elements(doc, "walls"):
        start, end = _plan_vector(wall.get("start")), _plan_vector(wall.get("end"))
        if start is not None and end is not None:
            length = math.hypot(end[0] - start[0], end[1] - start[1])
            if length < MIN_WALL_LENGTH_M:
                issues.append((json_path(["walls", index]),
                               "zero-length wall: start and end are %.3g m apart (minimum %.3g m)"
                               % (length, MIN_WALL_LENGTH_M)))
        normal = _plan_vector(wall.get("normal"))
        if normal is not None:
            norm = math.hypot(*normal)
            if abs(norm - 1.0) > NORMAL_UNIT_TOLERANCE:
                issues.append((json_path(["walls", index, "normal"]),
                               "normal is not a unit vector: its length is %.6g (allowed 1 +/- %.3g)"
                               % (norm, NORMAL_UNIT_TOLERANCE)))
    return issues


def validate_document(doc) -> list[Issue]:
    """All issues of a parsed bim.json, sorted by path; [] if it is valid.

    Schema errors first decide: with any, only the finite check is added (unique ids or wall
    lengths mean little in a document of the wrong shape); without, all semantic checks run.
    """
    issues = schema_issues(doc)
    issues += check_finite(doc) if issues else check_semantics(doc)
    return _sorted(issues)


def format_issues(issues: list[Issue]) -> str:
    """One ``path: message`` line per issue."""
    return "\n".join(f"{path}: {message}" for path, message in issues)


# ------------------------------------------------------------------------------------- loading

def read_json(path) -> object:
    """Parse ``path`` as UTF-8 JSON (a byte-order mark is allowed); InputError naming it if not."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as exc:
        raise InputError(f"{path}: cannot read the file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (bad byte at offset {exc.start})") from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None


def load_bim(path) -> dict:
    """Read and validate a bim.json; the document, or InputError listing every ``path: message``."""
    doc = read_json(path)
    issues = validate_document(doc)
    if issues:
        lines = "\n".join("  " + line for line in format_issues(issues).splitlines())
        plural = "" if len(issues) == 1 else "s"
        raise InputError(f"{path}: not a valid bim.json ({len(issues)} error{plural}):\n{lines}")
    return doc
