# -*- coding: utf-8 -*-
"""The import plan: plain data (JSON-serialisable) saying exactly what the writer will create.

``build_plan(doc, options)`` is the one entry. ``doc`` is a bim.json document already checked by
``validation`` (metres, z up); the plan is in Revit's feet, converted here and nowhere else
(``units.metres_to_feet``). Keys carry their unit (``_ft``, ``_m``, ``_deg``). Layout::

    {"plan_version": 1, "units": "ft", "options": {...}, "source": {...},
     "walls": [{"id", "start_ft": [x, y], "end_ft": [x, y], "joined_at": [id or None, id or None],
                "height_ft", "base_offset_ft", "wall_type", "confidence"}],  # on the centreline
     "removed_walls": [{"id", "replaced_by", "reason", "reversed", "start_distance_m",
                        "end_distance_m", "angle_deg"}],
     "openings": [{"id", "kind": "door"|"window", "host", "host_via", "distance_to_host_m",
                   "insertion_point_ft": [x, y, z], "sill_height_ft", "width_ft", "height_ft",
                   "family_type": {"action": "use"|"create", "name", "base_type", "width_ft",
                                   "height_ft"}, "confidence"}],
     "skipped": [{"id", "kind": "wall"|"door"|"window", "reason"}],
     "counts": {...}}

Walls: the face line moved by half the wall type's thickness along ``-normal``; ends that meet
another wall's at a corner are moved onto the two centrelines' intersection (``joined_at`` names
the wall met at start and at end). Openings: the insertion point is the opening's centre projected onto the host's location line, at
the opening's bottom (centre z - height / 2). ``sill_height_ft`` is that bottom above the chosen
level, the reference of Revit's Sill Height parameter (equal to "above the wall's base" when the
wall sits on the level, base_offset 0).
"""
from __future__ import division, print_function, unicode_literals

from . import dedupe, families, placement
from .units import metres_to_feet

PLAN_VERSION = 1


def _ft2(point):
    return [metres_to_feet(point[0]), metres_to_feet(point[1])]


def build_plan(doc, options):
    """The import plan for a validated bim.json ``doc`` under ``options`` (``config.PlanOptions``)."""
    skipped = []
    usable = []
    for wall in doc["walls"]:
        if dedupe.wall_length(wall) == 0:
            skipped.append({"id": wall["id"], "kind": "wall", "reason": "start and end are the same point"})
        elif placement.unit_normal(wall) is None:
            skipped.append({"id": wall["id"], "kind": "wall", "reason": "normal is the zero vector"})
        else:
            usable.append(wall)

    result = dedupe.remove_duplicate_walls(usable, options.duplicate_tolerance_m,
                                           options.duplicate_angle_deg, options.keep)
    lines = dict((w["id"], placement.location_line(w, options.wall_thickness_m)) for w in result["kept"])
    joined = placement.join_corners(result["kept"], lines, options.corner_tolerance_m, options.wall_thickness_m)
    walls = []
    for wall in result["kept"]:
        start, end = lines[wall["id"]]
        walls.append({
            "id": wall["id"],
            "start_ft": _ft2(start),
            "end_ft": _ft2(end),
            "joined_at": joined[wall["id"]],
            "height_ft": metres_to_feet(wall["height"]),
            "base_offset_ft": metres_to_feet(wall["base_z"] - options.level_elevation_m),
            "wall_type": options.wall_type_name,
            "confidence": wall["confidence"],
        })

    kept_by_id = dict((w["id"], w) for w in result["kept"])
    openings = []
    for kind, key, types in (("door", "doors", options.door_types),
                             ("window", "windows", options.window_types)):
        for opening in doc[key]:
            planned = _plan_opening(opening, kind, types, kept_by_id, lines, result["replaced_by"], options)
            if "reason" in planned:
                skipped.append(planned)
            else:
                openings.append(planned)

    return {
        "plan_version": PLAN_VERSION,
        "units": "ft",
        "options": options.to_dict(),
        "source": doc.get("source"),
        "walls": walls,
        "removed_walls": result["removed"],
        "openings": openings,
        "skipped": skipped,
        "counts": {
            "walls_in_file": len(doc["walls"]),
            "walls": len(walls),
            "duplicates_removed": len(result["removed"]),
            "doors": sum(1 for o in openings if o["kind"] == "door"),
            "windows": sum(1 for o in openings if o["kind"] == "window"),
            "skipped": len(skipped),
            "duplicate_comparisons": result["comparisons"],
        },
    }


def _plan_opening(opening, kind, types, kept_by_id, lines, replaced_by, options):
    host, via, distance, why = placement.find_host(opening, kept_by_id, replaced_by,
                                                   options.host_tolerance_m)
    if host is None:
        return {"id": opening["id"], "kind": kind, "reason": why}
    line_start, line_end = lines[host["id"]]
    (x, y), _ = placement.project_onto_segment(opening["center"], line_start, line_end)
    bottom_m = opening["center"][2] - opening["height"] / 2.0
    chosen = families.choose_type(types, opening["width"], opening["height"], options.type_tolerance_m)
    return {
        "id": opening["id"],
        "kind": kind,
        "host": host["id"],
        "host_via": via,
        "distance_to_host_m": distance,
        "insertion_point_ft": [metres_to_feet(x), metres_to_feet(y), metres_to_feet(bottom_m)],
        "sill_height_ft": metres_to_feet(bottom_m - options.level_elevation_m),
        "width_ft": metres_to_feet(opening["width"]),
        "height_ft": metres_to_feet(opening["height"]),
        "family_type": {
            "action": chosen["action"],
            "name": chosen["name"],
            "base_type": chosen["base_type"],
            "width_ft": metres_to_feet(chosen["width"]),
            "height_ft": metres_to_feet(chosen["height"]),
        },
        "confidence": opening["confidence"],
    }


def rounded(value, digits=6):
    """``value`` (plan data) with every float rounded to ``digits`` decimals, -0.0 made 0.0.

    Formatting with ``%.*f`` is correctly rounded on both Python 2.7 and 3 (``round()`` is not the
    same algorithm on both), so the printed plan is byte-identical under either.
    """
    if isinstance(value, float):
        out = float(("%%.%df" % digits) % value)
        return 0.0 if out == 0 else out
    if isinstance(value, dict):
        return dict((k, rounded(v, digits)) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return [rounded(v, digits) for v in value]
    return value
