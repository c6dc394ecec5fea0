"""A face measured as a wall (step 5): its face line's ends, its base and height, its confidence."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..artifacts.walls import Wall
from ..options import WallOptions

if TYPE_CHECKING:  # faces imports this module
    from .faces import Face


def to_wall(face: Face, raw: np.ndarray, options: WallOptions) -> Wall:
    """The wall of a face; its normal's sign is still arbitrary (``face_cameras`` fixes it)."""
    z = face.points[:, 2]
    if options.height_percentile > 0:
        zlo, zhi = np.percentile(z, [options.height_percentile, 100.0 - options.height_percentile])
    else:
        zlo, zhi = float(z.min()), float(z.max())
    n = face.n
    lo, hi = extend_ends(face, raw, *face.extent(options.end_percentile), options)
    foot = face.n * face.rho
    start, end = foot + lo * face.u, foot + hi * face.u
    support = min(1.0, len(face.points) / options.full_support_points)
    confidence = float(np.clip(support * float(np.mean(face.conf)), 0.0, 1.0))
    return Wall("", (float(start[0]), float(start[1])), (float(end[0]), float(end[1])),
                (float(n[0]), float(n[1])), float(zlo), float(max(zhi - zlo, 1e-3)), confidence,
                int(len(face.points)), (float(n[0]), float(n[1]), 0.0, -float(face.rho)))


def to_levels(w: Wall, floor: np.ndarray, ceiling: np.ndarray, options: WallOptions) -> Wall:
    """Move the wall's base to the floor and its top to the ceiling when they are this near; the
    top's source (``height_from``) is then "ceiling", else "points".

    Sparse points rarely reach the foot or the head of a wall (skirting, shadow, grazing views),
    so min/max z (the paper's) falls short. The levels are the median z of the floor (ceiling)
    points within ``level_search_m`` of the face line in plan; the floor falls back to z = 0
    (the orient stage's floor level) and the ceiling to all ceiling points.
    """
    if options.level_snap_m <= 0:
        return w
    a, b = np.array(w.start), np.array(w.end)

    def level(pts, fallback):
        if len(pts) == 0:
            return fallback
        d = b - a
        t = np.clip((pts[:, :2] - a) @ d / (d @ d), 0.0, 1.0)
        near = np.linalg.norm(a + t[:, None] * d - pts[:, :2], axis=1) <= options.level_search_m
        if near.sum() >= options.level_min_points:
            return float(np.median(pts[near, 2]))
        return fallback

    base, top = w.base_z, w.base_z + w.height
    floor_z = level(floor, 0.0)
    ceil_z = level(ceiling, float(np.median(ceiling[:, 2])) if len(ceiling) >= options.level_min_points else None)
    if abs(base - floor_z) <= options.level_snap_m:
        base = floor_z
    height_from = "points"
    if ceil_z is not None and abs(top - ceil_z) <= options.level_snap_m:
        top, height_from = ceil_z, "ceiling"
    if top - base <= 0:
        return replace(w, height_from="points")
    return replace(w, base_z=float(base), height=float(top - base), height_from=height_from)


def extend_ends(face: Face, raw: np.ndarray, lo: float, hi: float, options: WallOptions) -> tuple[float, float]:
    """Extend the face line's ends over wall points on the face that the outlier filter dropped.

    Statistical outlier removal also drops the genuine points where a sparse cloud thins out
    (walls seen only at grazing angles, corners), which would leave the wall short. Raw wall
    points on the face (within ``face_distance_m``) that continue the wall in steps no longer
    than ``end_extend_step_m`` extend it.
    """
    if options.end_extend_step_m <= 0:
        return lo, hi
    on_face = np.abs(raw[:, :2] @ face.n - face.rho) <= options.face_distance_m
    s = np.sort(raw[on_face, :2] @ face.u)
    return -walk(-lo, -s[s < lo][::-1], options.end_extend_step_m), walk(hi, s[s > hi], options.end_extend_step_m)


def walk(end: float, beyond: np.ndarray, step: float) -> float:
    """Advance ``end`` over the ascending values ``beyond`` it while each is within ``step`` of the last."""
    for v in beyond:
        if v - end > step:
            break
        end = float(v)
    return end


def shared_ceiling(walls: list[Wall], options: WallOptions) -> list[Wall]:
    """Each wall whose top came from its own points or is a lower bound (``height_from`` "points",
    "wall_top") raised to the ceiling the masks' ceiling lines show on the other walls of its storey
    (``height_from`` "ceiling_lines"); the others as they are.

    The storey's walls are those whose base lies within ``level_snap_m`` of this one's; it takes the
    median top of those whose top a ceiling line gave, when at least ``shared_ceiling_min_walls`` of
    them agree within ``level_snap_m`` (a flat ceiling; a sloping one leaves every wall its own), and
    only to raise it: a room's walls meet one ceiling, and a wall's highest points, or the highest
    wall pixels the photos show, stop short of it, never above (seed 130's L-room under mask noise
    0.2: one wall with no ceiling line of its own stood 0.41 m short of its 2.97 m).
    """
    heads = [w for w in walls if w.height_from == "ceiling_line"]
    if options.shared_ceiling_min_walls <= 0 or len(heads) < options.shared_ceiling_min_walls:
        return walls
    out = []
    for w in walls:
        tops = [h.base_z + h.height for h in heads if abs(h.base_z - w.base_z) <= options.level_snap_m]
        top = float(np.median(tops)) if tops else 0.0
        if w.height_from in ("points", "wall_top") and len(tops) >= options.shared_ceiling_min_walls \
                and max(tops) - min(tops) <= options.level_snap_m and top > w.base_z + w.height:
            w = replace(w, height=top - w.base_z, height_from="ceiling_lines")
        out.append(w)
    return out
