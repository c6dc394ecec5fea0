"""The plan tidied (step 7): corners and T-junctions closed (a thick wall met from behind at its other
face, ``layout.back_line``), pieces of one face line joined across a gap, a plan open at one corner
only closed there, walls numbered around the middle."""

from __future__ import annotations

from dataclasses import replace
import math

import numpy as np

from ..artifacts.walls import Wall
from ..geometry.plan import line_intersection
from ..options import WallOptions
from .layout import back_line


def replace_end(w: Wall, which: str, p) -> Wall:
    start, end = (tuple(p), w.end) if which == "start" else (w.start, tuple(p))
    return replace(w, start=(float(start[0]), float(start[1])), end=(float(end[0]), float(end[1])))


def end_of(w: Wall, which: str) -> tuple[np.ndarray, np.ndarray]:
    """A wall end's point (2,) and the unit plan direction pointing out of the wall there."""
    p, q = (np.array(w.start), np.array(w.end)) if which == "start" else (np.array(w.end), np.array(w.start))
    return p, (p - q) / np.linalg.norm(p - q)


def _parallel(d: np.ndarray, e: np.ndarray, sin_min: float) -> bool:
    """Whether two unit plan directions are parallel within the angle whose sine is ``sin_min``."""
    return abs(d[0] * e[1] - d[1] * e[0]) < sin_min


def _along_and_off(p: np.ndarray, d: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """How far the point ``q`` lies along the ray from ``p`` in the unit direction ``d``, and how far
    off the ray's line (plan metres)."""
    return float((q - p) @ d), abs(float((q - p)[0] * d[1] - (q - p)[1] * d[0]))


def _meet(walls: list[Wall], i: int, a: str, j: int, b: str, meet) -> list[Wall]:
    """The plan with wall ``i``'s end ``a`` and wall ``j``'s end ``b`` both moved to ``meet``."""
    out = list(walls)
    out[i], out[j] = replace_end(walls[i], a, meet), replace_end(walls[j], b, meet)
    return out


def crosses(a, b, walls: list[Wall], skip: set) -> bool:
    """True when the plan segment a-b properly crosses a wall's face line (other than ``skip``)."""
    for k, w in enumerate(walls):
        if k in skip:
            continue
        c, d = np.array(w.start), np.array(w.end)
        r, s_ = b - a, d - c
        den = r[0] * s_[1] - r[1] * s_[0]
        if abs(den) < 1e-12:
            continue
        t = ((c - a)[0] * s_[1] - (c - a)[1] * s_[0]) / den
        u = ((c - a)[0] * r[1] - (c - a)[1] * r[0]) / den
        if 1e-6 < t < 1 - 1e-6 and 0.0 <= u <= 1.0:
            return True
    return False


def close_corners(walls: list[Wall], options: WallOptions) -> list[Wall]:
    """Close the plan: pairs of wall ends meet at their lines' intersection; then T-junctions.

    A corner is two ends of non-parallel walls whose lines meet ahead of both (or behind by at
    most ``corner_snap_m``), each within ``corner_extend_m``: sparse clouds leave corners without
    points over a metre or more (little texture, grazing views). Pairs are taken cheapest first
    (the summed moves); an extension may not cross another wall. An end left over moves onto a
    non-parallel wall's line when that is within ``corner_snap_m`` of it and of that wall. Between
    the two, in this order: an end farther than ``corner_extend_m`` from a non-parallel wall's free end
    that lies on its line (within ``corner_on_line_m``) goes on to that end, by at most its own length,
    and the two meet there; then an end whose line runs into a corner already closed within
    ``corner_extend_m`` goes on to it.
    """
    sin_min = math.sin(math.radians(options.snap_min_angle_deg))
    tol, reach = options.corner_snap_m, max(options.corner_extend_m, options.corner_snap_m)
    keys = [(i, which) for i in range(len(walls)) for which in ("start", "end")]
    pairs = []
    for x, (i, a) in enumerate(keys):
        p, d = end_of(walls[i], a)
        for j, b in keys[x + 1:]:
            if j == i:
                continue
            q, e = end_of(walls[j], b)
            if _parallel(d, e, sin_min):
                continue
            meet = line_intersection(p, d, q, e)
            ti, tj = float((meet - p) @ d), float((meet - q) @ e)
            if -tol <= ti <= reach and -tol <= tj <= reach:
                pairs.append((abs(ti) + abs(tj), i, a, j, b, meet))
    new = list(walls)
    done: set = set()
    corners: list[np.ndarray] = []
    for _, i, a, j, b, meet in sorted(pairs, key=lambda c: c[0]):
        if (i, a) in done or (j, b) in done:
            continue
        pi, _ = end_of(walls[i], a)
        pj, _ = end_of(walls[j], b)
        if crosses(pi, meet, walls, {i, j}) or crosses(pj, meet, walls, {i, j}):
            continue
        wi, wj = replace_end(new[i], a, meet), replace_end(new[j], b, meet)
        if wi.length >= options.min_wall_length_m and wj.length >= options.min_wall_length_m:
            new[i], new[j] = wi, wj
            done |= {(i, a), (j, b)}
            corners.append(meet)
    # An L corner the points left open beyond the reach (a far wall of a sparse scan, seen over part of
    # its length): the other wall's free end lies on this wall's line ahead of it. That end on the line
    # is the evidence, not the distance: this wall goes on to it, by at most its own length, crossing
    # nothing, and that end moves onto the line.
    for i, a in keys:
        if (i, a) in done:
            continue
        p, d = end_of(new[i], a)
        ahead = []
        for j, b in keys:
            if j == i or (j, b) in done:
                continue
            q, e = end_of(new[j], b)
            if _parallel(d, e, sin_min):
                continue
            t, off = _along_and_off(p, d, q)
            if reach < t <= new[i].length and off <= options.corner_on_line_m:
                ahead.append((t, j, b))
        if not ahead:
            continue
        t, j, b = min(ahead)  # the nearest such end only
        meet = p + t * d
        if crosses(p, meet, new, {i, j}):
            continue
        wj = replace_end(new[j], b, meet)
        if wj.length >= options.min_wall_length_m:
            new[i], new[j] = replace_end(new[i], a, meet), wj
            done |= {(i, a), (j, b)}
            corners.append(meet)
    # An end whose line runs into a corner already closed there (a wall continuing past a partition's
    # end: its two pieces, each side of the partition, and the piece the points left short) goes on
    # to it, within the same reach: the corner took the partition's end for the other piece.
    for i, a in keys:
        if (i, a) in done:
            continue
        p, d = end_of(new[i], a)
        ahead = [(float((c - p) @ d), c) for c in corners]
        ahead = [(t, c) for t, c in ahead if tol < t <= reach and float(np.linalg.norm(p + t * d - c)) <= 1e-6 + 0.5 * tol
                 and not crosses(p, c, new, {i})]
        if ahead:
            t, c = min(ahead, key=lambda tc: tc[0])
            new[i] = replace_end(new[i], a, p + t * d)
            done.add((i, a))
    for i, a in keys:
        if (i, a) in done:
            continue
        p, d = end_of(new[i], a)
        best, best_d = None, tol
        for j, o in enumerate(new):
            if j == i:
                continue
            # A thick wall met from behind its face is met at its other face (a partition's end
            # against the far side of the wall it abuts).
            b0, e = back_line(o, p)
            b1 = b0 + e * o.length
            if _parallel(d, e, sin_min):
                continue
            meet = line_intersection(p, d, b0, e)
            r = float(np.clip((meet - b0) @ e, 0.0, np.linalg.norm(b1 - b0)))
            dist = float(np.linalg.norm(meet - p))
            if dist <= best_d and float(np.linalg.norm(b0 + r * e - meet)) <= tol:
                best, best_d = meet, dist
        if best is not None:
            cand = replace_end(new[i], a, best)
            if cand.length >= options.min_wall_length_m:
                new[i] = cand
    return new


def close_last_gap(walls: list[Wall], options: WallOptions) -> list[Wall]:
    """Close a plan that is closed but for one gap, however far, crossing nothing.

    - Exactly two wall ends in the whole plan are free (farther than ``corner_snap_m`` from every
      other wall), and one of them lies on the other wall's line ahead of it (within
      ``corner_on_line_m``): that wall goes on to it.
    - Exactly one end is free, and it lies on the line of a wall not parallel to it, ahead of an end
      of that wall: that wall goes on to it (the end it leaves, another wall's corner, becomes a
      T-junction). A through wall the points found only to the junction of a partition: seed 119's
      apartment with the paper's palette (no floor class, so no floor line) lost 3.1 m of its outer
      wall past a partition's foot, and with it a room (IoU 0.74).

    - Exactly one end is free, and its wall runs on past a corner: another wall's end lies on its
      line, behind the free end by at most ``corner_extend_m``. The free end goes back to that
      corner. Seed 152's facade, rerun with another seed, had a side wall 0.59 m past the corner its
      front wall ended on, and the repeat bench measured the layout 44 cm apart.

    ``close_corners`` caps such a move at ``corner_extend_m``, or at the moving wall's own length,
    since a wall end on another wall's line can be chance. With every other end of the plan joined,
    the last gap is the evidence: on an L-shaped room with noisy masks (seed 115) the points found
    0.7 m of the 2.97 m inner wall, the rest of the plan closed, and the room was left open (IoU 0).
    """
    ends = [(i, which) for i in range(len(walls)) for which in ("start", "end")]
    free = [(i, which) for i, which in ends
            if all(_distance_to(end_of(walls[i], which)[0], w) > options.corner_snap_m
                   for k, w in enumerate(walls) if k != i)]
    if len(free) == 1:
        out = _extend_to_last_end(walls, free[0], options)
        return out if out is not walls else _trim_past_corner(walls, free[0], options)
    if len(free) != 2 or free[0][0] == free[1][0]:
        return walls
    sin_min = math.sin(math.radians(options.snap_min_angle_deg))
    for (i, a), (j, b) in (free, free[::-1]):
        p, d = end_of(walls[i], a)
        q, e = end_of(walls[j], b)
        if _parallel(d, e, sin_min):
            return walls
        t, off = _along_and_off(p, d, q)
        if t > 0 and off <= options.corner_on_line_m and not crosses(p, p + t * d, walls, {i, j}):
            return _meet(walls, i, a, j, b, p + t * d)
    return walls


def _extend_to_last_end(walls: list[Wall], last: tuple[int, str], options: WallOptions) -> list[Wall]:
    """``close_last_gap`` with one free end ``last`` (wall index, which end): the nearest wall end
    whose line it lies on, ahead, goes on to it, crossing nothing; both ends meet on that line."""
    sin_min = math.sin(math.radians(options.snap_min_angle_deg))
    j, b = last
    q, e = end_of(walls[j], b)
    best = None
    for i, a in ((i, a) for i in range(len(walls)) if i != j for a in ("start", "end")):
        p, d = end_of(walls[i], a)
        if _parallel(d, e, sin_min):
            continue
        t, off = _along_and_off(p, d, q)
        if t > options.corner_snap_m and off <= options.corner_on_line_m and (best is None or t < best[0]) \
                and not crosses(p, p + t * d, walls, {i, j}):
            best = (t, i, a, p + t * d)
    if best is None:
        return walls
    _, i, a, meet = best
    return _meet(walls, i, a, j, b, meet)


def _trim_past_corner(walls: list[Wall], last: tuple[int, str], options: WallOptions) -> list[Wall]:
    """``close_last_gap`` with one free end ``last`` (wall index, which end) past a corner: the other
    wall's end on its line nearest behind it, at most ``corner_extend_m`` back, becomes its end."""
    sin_min = math.sin(math.radians(options.snap_min_angle_deg))
    j, b = last
    q, e = end_of(walls[j], b)
    other, _ = end_of(walls[j], "end" if b == "start" else "start")
    best = None
    for i, a in ((i, a) for i in range(len(walls)) if i != j for a in ("start", "end")):
        p, d = end_of(walls[i], a)
        if _parallel(d, e, sin_min):
            continue
        back, off = _along_and_off(q, -e, p)
        if 0.0 < back <= options.corner_extend_m and off <= options.corner_on_line_m \
                and back < float((q - other) @ e) and (best is None or back < best[0]):
            best = (back, q - back * e)
    return walls if best is None else [replace_end(w, b, best[1]) if k == j else w for k, w in enumerate(walls)]


def _distance_to(p: np.ndarray, w: Wall) -> float:
    """Plan distance from the point ``p`` to the wall's face segment."""
    a, b = np.array(w.start), np.array(w.end)
    t = float(np.clip((p - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-18), 0.0, 1.0))
    return float(np.linalg.norm(a + t * (b - a) - p))


def join_collinear(walls: list[Wall], options: WallOptions) -> list[Wall]:
    """Pieces of one face line with at most ``max_gap_m`` between them become one wall.

    Two walls are pieces of one face when they are parallel within ``merge_angle_deg``, face the
    same way, each one's middle lies within ``merge_distance_m`` of the other's line, their bases
    and tops agree within ``level_snap_m``, and no wall crosses the gap between them. The faces
    stage splits a face only at gaps in its points wider than ``max_gap_m``; the ends then moved
    (extended over the points the filter dropped, fused with the floor line, closed at corners),
    and a gap under that width left between the pieces is no gap in a wall (a room left open: an
    apartment's room went missing from its plan). The longer piece gives the joined wall its line,
    levels and attributes; the ends are the pieces' outermost.
    """
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    out = list(walls)
    while True:
        best = None
        for i, a in enumerate(out):
            for j in range(i + 1, len(out)):
                b = out[j]
                na, nb = np.array(a.normal), np.array(b.normal)
                if na @ nb < cos_tol:
                    continue
                pa, pb = np.array(a.start), np.array(b.start)
                mid_a, mid_b = (pa + np.array(a.end)) / 2, (pb + np.array(b.end)) / 2
                if abs((mid_b - pa) @ na) > options.merge_distance_m or abs((mid_a - pb) @ nb) > options.merge_distance_m:
                    continue
                if abs(a.base_z - b.base_z) > options.level_snap_m or \
                        abs(a.base_z + a.height - b.base_z - b.height) > options.level_snap_m:
                    continue
                u = np.array(a.end) - pa
                u /= np.linalg.norm(u)
                sa = sorted(float((np.array(p) - pa) @ u) for p in (a.start, a.end))
                sb = sorted(float((np.array(p) - pa) @ u) for p in (b.start, b.end))
                gap = max(sb[0] - sa[1], sa[0] - sb[1])
                if gap > options.max_gap_m:
                    continue
                if gap > 0:
                    lo, hi = (sa[1], sb[0]) if sb[0] >= sa[1] else (sb[1], sa[0])
                    if crosses(pa + lo * u, pa + hi * u, out, {i, j}):
                        continue
                if best is None or gap < best[0]:
                    best = (gap, i, j, u, min(sa[0], sb[0]), max(sa[1], sb[1]))
        if best is None:
            return out
        _, i, j, u, lo, hi = best
        a, b = (out[i], out[j]) if out[i].length >= out[j].length else (out[j], out[i])
        pa = np.array(out[i].start)
        # On the longer piece's line: the pieces' outermost ends projected onto it.
        origin = np.array(a.start) + ((pa - np.array(a.start)) @ u) * u
        ends = [origin + lo * u, origin + hi * u]
        if (ends[1] - ends[0]) @ (np.array(a.end) - np.array(a.start)) < 0:
            ends.reverse()
        joined = replace(a, start=(float(ends[0][0]), float(ends[0][1])), end=(float(ends[1][0]), float(ends[1][1])),
                         inlier_count=a.inlier_count + b.inlier_count,
                         confidence=(a.confidence * a.length + b.confidence * b.length) / (a.length + b.length),
                         thickness=a.thickness if a.thickness is not None else b.thickness,
                         sources=tuple(dict.fromkeys(a.sources + b.sources)), views=max(a.views, b.views))
        out = [w for k, w in enumerate(out) if k not in (i, j)] + [joined]


ORDER_FROM_RAD = -0.75 * math.pi
"""Where ``ordered`` starts counting: the plan's lower left (-x, -y) from the walls' middle. The plan
axes run along the walls, so a rectangle's walls have their middles exactly at -x, -y, +x and +y
from it: a start at one of those (-x, as it was) gave that wall id w0 or the last id by a hair,
renumbering every wall between two runs of the same photos (the repeat bench's facade, seed 104)."""


def ordered(walls: list[Wall]) -> list[Wall]:
    """Counter-clockwise around the length-weighted middle, from the lower left (``ORDER_FROM_RAD``,
    so w0 is the wall along the plan's bottom of a rectangle); ids w0, w1, ..."""
    mids = np.array([[(w.start[0] + w.end[0]) / 2, (w.start[1] + w.end[1]) / 2] for w in walls])
    lengths = np.array([w.length for w in walls])
    centre = (mids * lengths[:, None]).sum(axis=0) / lengths.sum()
    ang = np.mod(np.arctan2(mids[:, 1] - centre[1], mids[:, 0] - centre[0]) - ORDER_FROM_RAD, 2.0 * math.pi)
    order = sorted(range(len(walls)), key=lambda i: (round(float(ang[i]), 9), -lengths[i]))
    out = []
    for k, i in enumerate(order):
        w = walls[i]
        out.append(replace(w, id=f"w{k}"))
    return out
