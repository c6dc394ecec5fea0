# -*- coding: utf-8 -*-
"""Plan geometry of the import, metres, world frame, z up: location lines, hosts, insertion points.

Revit places a wall on its location line, here the wall's centreline. bim.json gives the *face*
the cameras saw and ``normal`` pointing from that face toward the cameras, so the wall's body lies
on the ``-normal`` side: the centreline is the face moved by half the wall type's thickness along
``-normal``, which puts the measured face back where it was measured.
"""
from __future__ import division, print_function, unicode_literals

import math


def unit_normal(wall):
    """The wall's ``normal`` scaled to length 1, or None when it has no direction."""
    nx, ny = wall["normal"][0], wall["normal"][1]
    length = math.hypot(nx, ny)
    if not length > 0:
        return None
    return (nx / length, ny / length)


def location_line(wall, thickness_m):
    """The wall's centreline ``(start, end)``, each ``(x, y)`` metres, world frame.

    wall : bim.json wall dict (``start``/``end`` the measured face line, ``normal`` toward the cameras)
    thickness_m : float, the Revit wall type's thickness, metres
    """
    n = unit_normal(wall)
    if n is None:
        raise ValueError("wall %s has a zero normal" % wall["id"])
    half = thickness_m / 2.0
    start = (wall["start"][0] - n[0] * half, wall["start"][1] - n[1] * half)
    end = (wall["end"][0] - n[0] * half, wall["end"][1] - n[1] * half)
    return start, end


def project_onto_segment(point, start, end):
    """Closest point to ``point`` on the segment ``start``-``end`` and its parameter t in [0, 1].

    All ``(x, y)``, metres. Returns ``((x, y), t)``.
    """
    dx, dy = end[0] - start[0], end[1] - start[1]
    length2 = dx * dx + dy * dy
    if length2 == 0:
        return (start[0], start[1]), 0.0
    t = ((point[0] - start[0]) * dx + (point[1] - start[1]) * dy) / length2
    t = max(0.0, min(1.0, t))
    return (start[0] + t * dx, start[1] + t * dy), t


def point_segment_distance(point, start, end):
    """2D distance from ``point`` to the segment ``start``-``end``, metres."""
    closest, _ = project_onto_segment(point, start, end)
    return math.hypot(point[0] - closest[0], point[1] - closest[1])


def find_host(opening, walls_by_id, replaced_by, tolerance_m):
    """The wall an opening goes into: ``(wall or None, via, distance_m, reason)``.

    Looked up by ``host_wall_id`` (``via="host_wall_id"``), else through the duplicate mapping
    removed -> kept (``via="duplicate"``), else the nearest wall by 2D point-to-segment distance
    from the opening's centre to the face lines (``via="nearest"``). A host farther than
    ``tolerance_m`` from the centre is refused: ``wall`` is None and ``reason`` says why.

    walls_by_id : {id: wall} of the walls that will be created
    replaced_by : {removed wall id: kept wall id}
    """
    centre = (opening["center"][0], opening["center"][1])
    host_id = opening["host_wall_id"]
    if host_id in walls_by_id:
        wall, via = walls_by_id[host_id], "host_wall_id"
    elif replaced_by.get(host_id) in walls_by_id:
        wall, via = walls_by_id[replaced_by[host_id]], "duplicate"
    else:
        wall, via = None, "nearest"
        best = None
        # Sorted ids make ties between equidistant walls repeat across runs and Python versions.
        for wall_id in sorted(walls_by_id):
            candidate = walls_by_id[wall_id]
            d = point_segment_distance(centre, candidate["start"], candidate["end"])
            if best is None or d < best:
                wall, best = candidate, d
        if wall is None:
            return None, via, None, "no wall to host it (host_wall_id %s is not created)" % host_id
    distance = point_segment_distance(centre, wall["start"], wall["end"])
    if distance > tolerance_m:
        what = {"host_wall_id": "its host wall", "duplicate": "the wall that replaced its host",
                "nearest": "the nearest wall"}[via]
        return None, via, distance, ("centre is %.3f m from %s %s (tolerance %.3f m)"
                                     % (distance, what, wall["id"], tolerance_m))
    return wall, via, distance, None
