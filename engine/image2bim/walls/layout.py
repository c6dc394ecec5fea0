"""A coherent plan: walls on the plan's directions, two faces of one wall paired, no two walls crossing.

* ``snap_directions`` (on faces, before they are measured): the orient stage put the plan axes on the
  dominant wall direction, so the Manhattan directions are near 0 and 90 degrees; the faces near
  them fix the pair exactly (``square_frame``: their Tukey-weighted mean angle modulo 90, weighted
  by points). A face within ``snap_angle_deg`` of one is turned onto it (its offset refitted with
  the direction fixed); faces off both seed groups of faces of about their direction, decided on
  each group's mean: an oblique direction when off by more than ``snap_angle_deg`` and its faces
  hold ``oblique_min_points`` points together (a real slanted wall), onto the frame when within it,
  else each face on its own (an off one dropped: a plane through clutter or two walls);
* ``drop_crossing_faces`` (on the faces on those directions, before they are measured): a face whose
  line crosses a stronger one's away from both their ends is dropped, as ``remove_crossings`` would
  drop its wall, and its points go to the faces they lie on and continue;
* ``pair_faces`` (on walls, once their normals face the cameras): two parallel faces seen from
  opposite sides, ``min_thickness_m`` to ``max_thickness_m`` apart and overlapping along most of the
  shorter, are the two faces of one wall: it keeps the better-seen face (more points) with the
  ``thickness`` between them, spanning both faces' extents;
* ``remove_crossings`` (after the corners are closed): where two walls cross away from their ends,
  the one that only overshoots (the crossing within ``corner_snap_m`` of its end) is trimmed there,
  else the weaker one (fewer points) is dropped. Every wall dropped is returned with its reason.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..artifacts.walls import Wall
from ..geometry import plan
from ..options import WallOptions
from .faces import Face


def axis_angle(n: np.ndarray) -> float:
    """The direction of a plan normal modulo 180 degrees, in [0, 180)."""
    return math.degrees(math.atan2(n[1], n[0])) % 180.0


def direction_gap(a: float, b: float, period: float = 180.0) -> float:
    """Smallest difference of two directions modulo ``period`` degrees (180: plan axes)."""
    d = abs(a - b) % period
    return min(d, period - d)


def _signed_gap(a: float, b: float, period: float = 180.0) -> float:
    """``a - b`` for directions of the given period, in [-period/2, period/2)."""
    return (a - b + 0.5 * period) % period - 0.5 * period


def square_frame(faces: list, options: WallOptions) -> float:
    """The building's square frame, degrees modulo 90: a Tukey-weighted mean of the angles of the faces
    near the plan axes, weighted by their points too. The orient stage put the axes on the dominant
    wall direction from local normals; the faces fix it better. A face's weight falls to 0 at
    ``snap_angle_deg`` from the frame: a face 4.9 degrees off (a real facade bent by its
    reconstruction) pulled a plain mean by 0.24 degrees, and one seed's run had it and another's
    (at 5.2 degrees) not, which turned every wall by that much between the two runs."""
    c = options.snap_angle_deg
    angles = np.array([axis_angle(f.n) for f in faces]) % 90.0
    points = np.array([len(f.points) for f in faces], float)
    near = np.abs(_signed_gap(angles, 0.0, 90.0)) <= c
    if not near.any():
        return 0.0
    quad = np.radians(4.0 * angles[near])  # period 90 degrees becomes 360
    theta = math.degrees(math.atan2(points[near] @ np.sin(quad), points[near] @ np.cos(quad))) / 4.0
    for _ in range(50):
        d = _signed_gap(angles, theta, 90.0)
        r = d / c
        w = points * np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        if w.sum() <= 0:
            break
        step = float(w @ d / w.sum())
        theta += step
        if abs(step) < 1e-9:
            break
    return theta % 90.0


def mean_axis(angles_deg, weights) -> float:
    """The weighted mean of axis directions (degrees modulo 180): of the doubled angles, so that 1
    and 179 degrees average to 0, not 90."""
    w = np.asarray(weights, float)
    doubled = np.radians(2.0 * np.asarray(angles_deg, float))
    return math.degrees(0.5 * math.atan2(w @ np.sin(doubled), w @ np.cos(doubled))) % 180.0


OFF_DIRECTIONS = "is off the plan's directions"
"""The words of a dropped face's reason that say it was dropped as an oblique face with too few points
(``snap_directions``; ``walls._foot_label`` looks for them)."""


def snap_directions(faces: list, options: WallOptions) -> tuple[list, list[dict]]:
    """Faces turned onto the plan's directions, and the ones dropped with why (see the module docstring).

    The faces off the square frame (``square_frame``) seed clusters of faces, strongest first: a face
    joins the seed within ``snap_angle_deg`` of it, a face near the frame only when nearer to the seed
    than to the frame. A cluster is decided on its point-weighted mean direction, not face by face:
    off the frame by more than ``snap_angle_deg`` with ``oblique_min_points`` points, it is an oblique
    direction for all its faces; within it, all its faces go onto the frame; else each face on its own.
    On one facade's two runs, its bent faces came at 4.9 and 6.4 degrees, then at 5.2 and 5.9: face by
    face, one run had a fifth (oblique) wall and the other not; the clusters' means, 5.7 and 5.5
    degrees, decide both runs alike."""
    from .faces import Face

    if options.snap_angle_deg <= 0 or not faces:
        return faces, []
    tol = options.snap_angle_deg
    theta = square_frame(faces, options)
    axes = [theta % 180.0, (theta + 90.0) % 180.0]
    angles = [axis_angle(f.n) for f in faces]
    off_axes = [min(direction_gap(a, d) for d in axes) for a in angles]
    order = sorted(range(len(faces)), key=lambda i: -len(faces[i].points))
    seeds, members = [], {}
    for i in order:
        if off_axes[i] <= tol:
            continue
        seed = next((s for s in seeds if direction_gap(angles[i], angles[s]) <= tol), None)
        if seed is None:
            seeds.append(i)
            members[i] = [i]
        else:
            members[seed].append(i)
    for i in order:
        if off_axes[i] > tol:
            continue
        gaps = {s: direction_gap(angles[i], angles[s]) for s in seeds}
        near = [s for s in seeds if gaps[s] <= tol and gaps[s] < off_axes[i]]
        if near:
            members[min(near, key=gaps.get)].append(i)
    directions, assigned = list(axes), {}
    for s in seeds:
        c = members[s]
        w = np.array([len(faces[i].points) for i in c], float)
        mean = mean_axis([angles[i] for i in c], w)
        if min(direction_gap(mean, d) for d in axes) <= tol:
            assigned.update({i: min(axes, key=lambda d: direction_gap(angles[i], d)) for i in c})
        elif w.sum() >= options.oblique_min_points:
            directions.append(mean)
            assigned.update({i: mean for i in c})
    out, dropped = [], []
    for i, f in enumerate(faces):
        angle = angles[i]
        best = assigned.get(i, min(directions, key=lambda d: direction_gap(angle, d)))
        if i not in assigned and direction_gap(angle, best) > tol:
            start, end = _face_ends(f)
            dropped.append({"start": start, "end": end, "reason": (
                f"direction {angle:.1f} degrees {OFF_DIRECTIONS} and its faces hold fewer than "
                f"oblique_min_points ({options.oblique_min_points}) points")})
            continue
        n = np.array([math.cos(math.radians(best)), math.sin(math.radians(best))])
        n = n if n @ f.n >= 0 else -n
        out.append(Face(n, _offset(f.points[:, :2], n, options.face_distance_m), f.points, f.conf))
    return out, dropped


def _offset(xy: np.ndarray, n: np.ndarray, band: float) -> float:
    """The offset rho of the line ``n . xy = rho`` with ``n`` fixed: Tukey-weighted, from the median."""
    d = xy @ n
    rho = float(np.median(d))
    for _ in range(30):
        r = (d - rho) / band
        w = np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        if w.sum() <= 0:
            break
        new = float(w @ d / w.sum())
        if abs(new - rho) < 1e-9 * band:
            return new
        rho = new
    return rho


def _face_ends(f) -> tuple[list[float], list[float]]:
    lo, hi = f.extent()
    a, b = f.n * f.rho + lo * f.u, f.n * f.rho + hi * f.u
    return [round(float(a[0]), 4), round(float(a[1]), 4)], [round(float(b[0]), 4), round(float(b[1]), 4)]


def drop_crossing_faces(faces: list, options: WallOptions) -> tuple[list, list[dict]]:
    """Faces whose lines cross another face's farther than ``corner_snap_m`` from both their ends
    dropped, the weakest (fewest points) first, and their points given to the faces they lie on;
    the faces left and the dropped ones with why.

    ``remove_crossings`` would drop such a face's wall from the plan at the end, and its points with
    it. A plane a few degrees off the facade, through the points of two of its faces, took those
    points from the faces' ends: on the 11 Sceaux photos, a RANSAC plane at 5.7 degrees was found
    with one seed's points and not with the other's, and the front wall's end moved 2.2 m between the
    two runs. Each of the dropped face's points joins the nearest face within ``face_distance_m``
    of it whose points it continues (no gap wider than ``max_gap_m``), else the next nearest; a
    face of its own direction gets none (collinear beyond a gap, it would be given them back)."""
    faces = list(faces)
    dropped = []
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    while True:
        worst = None
        ends = [_face_ends(f) for f in faces]
        for i in range(len(faces)):
            for j in range(i + 1, len(faces)):
                if plan.segment_crossing(*ends[i], *ends[j], options.corner_snap_m, options.corner_snap_m) is None:
                    continue
                weak, strong = (i, j) if len(faces[i].points) < len(faces[j].points) else (j, i)
                if worst is None or len(faces[weak].points) < len(faces[worst[0]].points):
                    worst = (weak, strong)
        if worst is None:
            return faces, dropped
        weak, strong = worst
        strong_points = len(faces[strong].points)
        f = faces.pop(weak)
        xy = f.points[:, :2]
        dist = np.array([np.abs(xy @ g.n - g.rho) if abs(g.n @ f.n) < cos_tol else np.full(len(xy), np.inf)
                         for g in faces]).reshape(len(faces), len(xy))
        left = np.ones(len(xy), bool)
        for choice in np.argsort(dist, axis=0, kind="stable"):  # each point's nearest face, then the next
            for k in range(len(faces)):
                offered = left & (choice == k) & (dist[k] <= options.face_distance_m)
                if offered.any():
                    faces[k], joined = _continued(faces[k], f, np.flatnonzero(offered), options)
                    left[joined] = False
        start, end = _face_ends(f)
        dropped.append({"start": start, "end": end, "reason": (
            f"crosses a stronger face ({strong_points} points against {len(f.points)}) away from both their "
            f"ends; {int((~left).sum())} of its points joined the faces they lie on")})


def _continued(g, f, which: np.ndarray, options: WallOptions):
    """Face ``g`` with those of face ``f``'s points ``which`` that continue its own along its line (no
    gap wider than ``max_gap_m`` between them and its points), its offset refitted with its
    direction kept; and the indices of ``which`` that joined."""
    s = np.concatenate([g.points[:, :2] @ g.u, f.points[which, :2] @ g.u])
    order = np.argsort(s, kind="stable")
    runs = np.empty(len(s), np.int64)
    runs[order] = np.concatenate([[0], np.cumsum(np.diff(s[order]) > options.max_gap_m)])
    own = len(g.points)
    keep = np.isin(runs[own:], runs[:own])
    if not keep.any():
        return g, which[:0]
    pts = np.concatenate([g.points, f.points[which[keep]]])
    return (Face(g.n, _offset(pts[:, :2], g.n, options.face_distance_m), pts,
                 np.concatenate([g.conf, f.conf[which[keep]]])), which[keep])


def pair_faces(walls: list[Wall], options: WallOptions) -> list[Wall]:
    """Walls with the two faces of one wall made one, with its thickness (see the module docstring)."""
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    cands = []
    for i, a in enumerate(walls):
        na, pa = np.array(a.normal), np.array(a.start)
        da = (np.array(a.end) - pa) / a.length
        for j in range(i + 1, len(walls)):
            b = walls[j]
            nb = np.array(b.normal)
            if na @ nb > -cos_tol:
                continue
            mid_b = 0.5 * (np.array(b.start) + np.array(b.end))
            gap = -float((mid_b - pa) @ na)  # b's face lies behind a's
            gap_b = -float((0.5 * (pa + np.array(a.end)) - np.array(b.start)) @ nb)
            if not (options.min_thickness_m <= gap <= options.max_thickness_m) or gap_b < options.min_thickness_m:
                continue
            s = sorted([float((np.array(b.start) - pa) @ da), float((np.array(b.end) - pa) @ da)])
            overlap = min(a.length, s[1]) - max(0.0, s[0])
            if overlap <= 0.5 * min(a.length, b.length):
                continue
            cands.append((-overlap, i, j, 0.5 * (gap + gap_b)))
    used, merged = set(), {}
    for _, i, j, thickness in sorted(cands):
        if i in used or j in used:
            continue
        used |= {i, j}
        keep, other = (walls[i], walls[j]) if walls[i].inlier_count >= walls[j].inlier_count else (walls[j], walls[i])
        merged[i] = _paired(keep, other, thickness)
    out = []
    for i, w in enumerate(walls):
        if i in merged:
            out.append(merged[i])
        elif i not in used:
            out.append(w if w.thickness is not None or options.default_thickness_m is None
                       else replace(w, thickness=options.default_thickness_m))
    return out


def _paired(keep: Wall, other: Wall, thickness: float) -> Wall:
    """``keep``'s face spanning both faces' extents, with ``thickness`` and both faces' support."""
    p, d = np.array(keep.start), (np.array(keep.end) - np.array(keep.start)) / keep.length
    s = [0.0, keep.length, float((np.array(other.start) - p) @ d), float((np.array(other.end) - p) @ d)]
    start, end = p + min(s) * d, p + max(s) * d
    base = min(keep.base_z, other.base_z)
    top = max(keep.base_z + keep.height, other.base_z + other.height)
    n = keep.inlier_count + other.inlier_count
    conf = (keep.confidence * keep.inlier_count + other.confidence * other.inlier_count) / max(n, 1)
    return replace(keep, start=(float(start[0]), float(start[1])), end=(float(end[0]), float(end[1])),
                   base_z=base, height=top - base, confidence=float(min(1.0, conf)), inlier_count=n,
                   thickness=float(thickness), sources=tuple(dict.fromkeys(keep.sources + other.sources)),
                   views=max(keep.views, other.views))


#: Ends closer than this to a crossing meet it (metres, or units): a wall just trimmed back to the
#: crossing ends there up to rounding, and counting that as a crossing again trimmed it forever.
_AT_END_M = 1e-6


def _crossing(a: Wall, b: Wall) -> tuple[float, float] | None:
    """Where the face lines of ``a`` and ``b`` cross, away from both their ends: the fractions
    along each, or None."""
    return plan.segment_crossing(a.start, a.end, b.start, b.end, _AT_END_M, _AT_END_M)


def remove_crossings(walls: list[Wall], options: WallOptions) -> tuple[list[Wall], list[dict]]:
    """No two face lines cross except at a join (see the module docstring); the dropped walls with why."""
    walls = list(walls)
    dropped = []
    tol = options.corner_snap_m
    changed = True
    # Each pass trims an end onto a crossing (it crosses no more) or drops a wall, so 2 n^2 + 1
    # passes always suffice; the bound keeps a rounding case from looping.
    passes = 2 * len(walls) ** 2 + 1
    while changed and passes > 0:
        passes -= 1
        changed = False
        for i in range(len(walls)):
            for j in range(i + 1, len(walls)):
                x = _crossing(walls[i], walls[j])
                if x is None:
                    continue
                fixed = False
                for k, t in ((i, x[0]), (j, x[1])):
                    w = walls[k]
                    if min(t, 1.0 - t) * w.length <= tol:  # overshoots by a little: trim it back
                        p = np.array(w.start) + t * (np.array(w.end) - np.array(w.start))
                        which = "start" if t < 0.5 else "end"
                        walls[k] = replace(w, **{which: (float(p[0]), float(p[1]))})
                        fixed = True
                        break
                if not fixed:
                    weak, strong = (i, j) if walls[i].inlier_count < walls[j].inlier_count else (j, i)
                    w = walls[weak]
                    dropped.append({"start": [round(v, 4) for v in w.start], "end": [round(v, 4) for v in w.end],
                                    "reason": f"crosses a stronger wall ({walls[strong].inlier_count} points against "
                                              f"{w.inlier_count}) away from both their ends"})
                    del walls[weak]
                changed = True
                break
            if changed:
                break
    return walls, dropped


def back_line(w: Wall, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The face line of ``w`` a plan ``point`` meets: its measured face, or with a thickness and the
    point behind the face, its other face; as (a point on it, unit direction)."""
    p, d = np.array(w.start), (np.array(w.end) - np.array(w.start)) / w.length
    n = np.array(w.normal)
    if w.thickness and float((point - p) @ n) < -0.5 * w.thickness:
        p = p - n * w.thickness
    return p, d
