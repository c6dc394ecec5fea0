"""The plan tidied (step 7): corners and T-junctions closed (a thick wall met from behind at its other
face, ``layout.back_line``), walls numbered around the middle."""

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
    non-parallel wall's line when that is within ``corner_snap_m`` of it and of that wall. Before
    that, an end whose line runs into a closed corner within ``corner_extend_m`` goes on to it.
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
            if abs(d[0] * e[1] - d[1] * e[0]) < sin_min:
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
            if abs(d[0] * e[1] - d[1] * e[0]) < sin_min:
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


def ordered(walls: list[Wall]) -> list[Wall]:
    """Counter-clockwise around the length-weighted middle, from -x; ids w0, w1, ..."""
    mids = np.array([[(w.start[0] + w.end[0]) / 2, (w.start[1] + w.end[1]) / 2] for w in walls])
    lengths = np.array([w.length for w in walls])
    centre = (mids * lengths[:, None]).sum(axis=0) / lengths.sum()
    ang = np.arctan2(mids[:, 1] - centre[1], mids[:, 0] - centre[0])
    order = sorted(range(len(walls)), key=lambda i: (round(float(ang[i]), 9), -lengths[i]))
    out = []
    for k, i in enumerate(order):
        w = walls[i]
        out.append(replace(w, id=f"w{k}"))
    return out
