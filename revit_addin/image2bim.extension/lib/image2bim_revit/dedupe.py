# -*- coding: utf-8 -*-
"""Duplicate-wall removal (paper, section 3.3.1): the same physical wall measured twice.

Two walls are duplicates when both pairs of endpoints are within ``tolerance_m`` (start with start
and end with end, or swapped: the same wall traced the other way) and their directions, taken as
undirected lines, are within ``angle_deg``. Of a duplicate pair the better-ranked wall is kept
(``keep="longer"``: length, then confidence; ``keep="confidence"``: confidence, then length; then
the order in the file).

Transitive chains (A~B and B~C but not A~C) are resolved greedily in rank order: the best wall not
yet removed is kept and removes every not-yet-decided wall that is a duplicate *of it*; a removed
wall never removes others. So every removed wall is within tolerance of the kept wall that
replaced it (no drift along a chain), ``replaced_by`` always names a kept wall (one step, never a
chain), and in A~B~C with B best both go, while with A best, C (not a duplicate of A) is kept.

Speed: endpoints go into a spatial hash grid with cells of ``tolerance_m``; a wall is compared only
with walls that have an endpoint in the 3 x 3 cells around one of its endpoints, so n walls spread
over a building take O(n) comparisons instead of n (n - 1) / 2.
"""
from __future__ import division, print_function, unicode_literals

import math


def wall_length(wall):
    """Length of a wall's face line, metres (plan, world frame)."""
    return math.hypot(wall["end"][0] - wall["start"][0], wall["end"][1] - wall["start"][1])


def _rank_key(keep):
    # Sorted ascending, so better walls get smaller keys; the index keeps the sort stable.
    if keep == "confidence":
        return lambda item: (-item[1]["confidence"], -wall_length(item[1]), item[0])
    return lambda item: (-wall_length(item[1]), -item[1]["confidence"], item[0])


def _cell(point, cell_m):
    return (int(math.floor(point[0] / cell_m)), int(math.floor(point[1] / cell_m)))


def _distance(p, q):
    return math.hypot(p[0] - q[0], p[1] - q[1])


def _undirected_angle_deg(a, b):
    """Angle between two walls' lines, degrees in [0, 90] (a wall and its reverse: 0)."""
    ax, ay = a["end"][0] - a["start"][0], a["end"][1] - a["start"][1]
    bx, by = b["end"][0] - b["start"][0], b["end"][1] - b["start"][1]
    norm = math.hypot(ax, ay) * math.hypot(bx, by)
    if norm == 0:
        return 90.0
    cosine = min(1.0, abs(ax * bx + ay * by) / norm)
    return math.degrees(math.acos(cosine))


def match(a, b, tolerance_m, angle_deg):
    """How wall ``b`` duplicates wall ``a``, or None when it does not.

    Returns ``{"reversed": bool, "start_distance_m", "end_distance_m", "angle_deg"}`` where the
    distances are from ``a``'s start and end to the matching endpoints of ``b``.
    """
    angle = _undirected_angle_deg(a, b)
    if angle > angle_deg:
        return None
    same = (_distance(a["start"], b["start"]), _distance(a["end"], b["end"]))
    swapped = (_distance(a["start"], b["end"]), _distance(a["end"], b["start"]))
    candidates = []
    if max(same) <= tolerance_m:
        candidates.append((max(same), False, same))
    if max(swapped) <= tolerance_m:
        candidates.append((max(swapped), True, swapped))
    if not candidates:
        return None
    candidates.sort()
    _, is_reversed, distances = candidates[0]
    return {"reversed": is_reversed, "start_distance_m": distances[0],
            "end_distance_m": distances[1], "angle_deg": angle}


def remove_duplicate_walls(walls, tolerance_m=0.1, angle_deg=5.0, keep="longer"):
    """Split ``walls`` (bim.json wall dicts, metres) into kept walls and removed duplicates.

    Returns a dict:
      ``kept``: the surviving walls, in file order;
      ``removed``: one dict per removed wall, in file order: ``id``, ``replaced_by`` (a kept wall's
      id), ``reason`` (one line), ``reversed``, ``start_distance_m``, ``end_distance_m``,
      ``angle_deg``;
      ``replaced_by``: ``{removed id: kept id}``;
      ``comparisons``: how many wall pairs were tested with ``match`` (the grid's work).
    """
    if not tolerance_m > 0:
        raise ValueError("tolerance_m must be > 0, not %r" % (tolerance_m,))
    grid = {}
    for index, wall in enumerate(walls):
        for point in (wall["start"], wall["end"]):
            grid.setdefault(_cell(point, tolerance_m), set()).add(index)

    order = sorted(enumerate(walls), key=_rank_key(keep))
    decided = [False] * len(walls)
    removed_by_index = {}
    comparisons = 0
    for index, wall in order:
        if decided[index]:
            continue
        decided[index] = True
        # A duplicate has an endpoint within tolerance of this wall's start, so in a neighbouring cell.
        cx, cy = _cell(wall["start"], tolerance_m)
        candidates = set()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                candidates.update(grid.get((cx + dx, cy + dy), ()))
        for other in sorted(candidates):
            if decided[other]:
                continue
            comparisons += 1
            how = match(wall, walls[other], tolerance_m, angle_deg)
            if how is None:
                continue
            decided[other] = True
            how["replaced_by"] = wall["id"]
            how["reason"] = _reason(wall, walls[other], how, tolerance_m, angle_deg, keep)
            removed_by_index[other] = how

    kept = [w for i, w in enumerate(walls) if i not in removed_by_index]
    removed = []
    for index in sorted(removed_by_index):
        entry = dict(removed_by_index[index])
        entry["id"] = walls[index]["id"]
        removed.append(entry)
    return {
        "kept": kept,
        "removed": removed,
        "replaced_by": dict((r["id"], r["replaced_by"]) for r in removed),
        "comparisons": comparisons,
    }


def _reason(kept, duplicate, how, tolerance_m, angle_deg, keep):
    rule = "longer" if keep == "longer" else "more confident"
    if keep == "longer" and wall_length(kept) == wall_length(duplicate):
        rule = "as long, more confident" if kept["confidence"] > duplicate["confidence"] else "as long, first"
    elif keep == "confidence" and kept["confidence"] == duplicate["confidence"]:
        rule = "as confident, longer" if wall_length(kept) > wall_length(duplicate) else "as confident, first"
    return ("duplicate of %s: endpoints %.3f m and %.3f m apart%s (tolerance %.3f m), "
            "directions %.2f deg apart (tolerance %.2f deg); kept %s (%s)"
            % (kept["id"], how["start_distance_m"], how["end_distance_m"],
               ", start and end swapped" if how["reversed"] else "", tolerance_m,
               how["angle_deg"], angle_deg, kept["id"], rule))
