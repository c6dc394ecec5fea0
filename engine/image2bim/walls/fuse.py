"""Point-based faces and mask-line faces made one plan (issue 14).

``fuse_walls(point_walls, boundary_walls, wall_points, options)``: a mask-line face and a point face
(normals toward the cameras) on one wall: parallel within ``merge_angle_deg``, the same side, offsets
within ``boundary_merge_m`` (or their errors' ``fusion_sigmas``), overlapping along the wall. Their
offsets are combined by inverse variance when they agree within ``fusion_sigmas`` combined standard
errors; else the one with the smaller error is kept (and the record says so). The point face's error
is the scatter of its points about the face over the square root of their number, at least
``boundary_min_se_m``. The fused face keeps the point face's direction, spans both extents, and
takes the top of the mask line's ceiling contacts when it has them; a mask line along several
collinear point faces (a doorway between them) does not extend them. Mask-line faces that match no
point face are added; point faces that match none stay as they were. A point face that agrees with no
mask-line face of its own side but with one seen from the other side is a thin wall's two sides'
points in one plane, turned the wrong way: it is turned to that side first.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..artifacts.walls import Wall
from ..options import WallOptions
from .sides import flipped


def point_offset_se(w: Wall, points: np.ndarray, options: WallOptions) -> float:
    """Standard error of a point face's offset: its points' scatter about the face / sqrt(count)."""
    n, p0 = np.array(w.normal), np.array(w.start)
    u = (np.array(w.end) - p0) / max(w.length, 1e-12)
    d = (points[:, :2] - p0) @ n
    s = (points[:, :2] - p0) @ u
    on = (np.abs(d) <= options.face_distance_m) & (s >= 0) & (s <= w.length)
    if on.sum() < 3:
        return options.face_distance_m
    return max(float(np.std(d[on]) / math.sqrt(on.sum())), options.boundary_min_se_m)


def _overlap(a: Wall, b: Wall) -> float:
    p0 = np.array(a.start)
    u = (np.array(a.end) - p0) / a.length
    s = sorted([float((np.array(b.start) - p0) @ u), float((np.array(b.end) - p0) @ u)])
    return min(a.length, s[1]) - max(0.0, s[0])


def fuse_walls(point_walls: list[Wall], line_walls: list[Wall], points: np.ndarray,
               options: WallOptions) -> tuple[list[Wall], list[dict]]:
    """The walls of both sources (module docstring) and, per matched pair, the fusion record."""
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    out = [replace(w, sources=("points",), offset_se=point_offset_se(w, points, options)) for w in point_walls]
    flips = []
    for i, a in enumerate(out):
        if _agrees(a, line_walls, 1.0, options) is None:
            c = _agrees(a, line_walls, -1.0, options)
            if c is not None:  # a thin wall's points of both sides in one plane, turned the wrong way
                out[i] = replace(flipped(a), sources=a.sources, offset_se=a.offset_se)
                flips.append({"start": list(a.start), "end": list(a.end), "normal": [float(v) for v in c.normal],
                              "points_offset": round(-a.plane[3], 5), "lines_offset": round(-c.plane[3], 5),
                              "kept": "lines", "why": "the points' face lies on the face the masks see from the other "
                              "side and on none seen from its own: turned to that side"})
    records, used = flips, set()
    for b in sorted(line_walls, key=lambda w: -w.inlier_count):
        nb = np.array(b.normal)
        best, best_gap = None, math.inf
        for i, a in enumerate(out):
            if i in used or np.array(a.normal) @ nb < cos_tol:
                continue
            gap = abs(float((0.5 * (np.array(b.start) + np.array(b.end)) - np.array(a.start)) @ np.array(a.normal)))
            limit = max(options.boundary_merge_m, options.fusion_sigmas * math.hypot(a.offset_se, b.offset_se))
            if gap <= limit and _overlap(a, b) > 0 and gap < best_gap:
                best, best_gap = i, gap
        if best is None:
            out.append(b)
            continue
        used.add(best)
        # A mask line along several collinear point faces (a doorway between them) lends them its offset
        # but not its extent: it would bridge the doorway.
        alone = sum(np.array(a.normal) @ nb >= cos_tol and _overlap(a, b) > 0 and abs(float(
            (0.5 * (np.array(b.start) + np.array(b.end)) - np.array(a.start)) @ np.array(a.normal)))
            <= options.boundary_merge_m for a in out[:len(point_walls)]) <= 1
        out[best], record = _fused(out[best], b, options, alone)
        records.append(record)
    return out, records


def _agrees(a: Wall, line_walls: list[Wall], side: float, options: WallOptions) -> Wall | None:
    """The mask-line face on ``a``'s line (normal ``side`` times a's) within ``fusion_sigmas``, or None."""
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    na, pa = np.array(a.normal), np.array(a.start)
    for b in line_walls:
        if side * float(np.array(b.normal) @ na) < cos_tol or b.offset_se is None:
            continue
        gap = abs(float((0.5 * (np.array(b.start) + np.array(b.end)) - pa) @ na))
        if gap <= options.fusion_sigmas * math.hypot(a.offset_se, b.offset_se) and _overlap(a, b) > 0:
            return b
    return None


def _fused(a: Wall, b: Wall, options: WallOptions, extend: bool = True) -> tuple[Wall, dict]:
    """Point face ``a`` and mask-line face ``b`` of one wall as one face, and what was done."""
    n = np.array(a.normal)
    rho_a = -a.plane[3]
    rho_b = float(0.5 * (np.array(b.start) + np.array(b.end)) @ n)
    se_a, se_b = float(a.offset_se), float(b.offset_se)
    combined = math.hypot(se_a, se_b)
    sigmas = abs(rho_a - rho_b) / combined
    record = {"points_offset": round(rho_a, 5), "points_se": round(se_a, 5), "lines_offset": round(rho_b, 5),
              "lines_se": round(se_b, 5), "lines_views": int(b.views), "sigmas": round(sigmas, 2)}
    if sigmas <= options.fusion_sigmas:
        wa, wb = 1.0 / se_a ** 2, 1.0 / se_b ** 2
        rho, se = (wa * rho_a + wb * rho_b) / (wa + wb), 1.0 / math.sqrt(wa + wb)
        record["kept"] = "both"
        record["why"] = f"agree within {options.fusion_sigmas} combined standard errors: inverse-variance mean"
        sources = ("points",) + tuple(s for s in b.sources if s != "points")
    else:
        keep_points = se_a <= se_b
        rho, se = (rho_a, se_a) if keep_points else (rho_b, se_b)
        record["kept"] = "points" if keep_points else "lines"
        record["why"] = (f"differ by {sigmas:.1f} combined standard errors (more than fusion_sigmas "
                         f"{options.fusion_sigmas}): the smaller error kept")
        sources = ("points",) if keep_points else tuple(b.sources)
    record["offset"], record["se"] = round(rho, 5), round(se, 5)
    record["normal"] = [float(v) for v in n]
    u = (np.array(a.end) - np.array(a.start)) / a.length
    s = [float(np.array(p) @ u) for p in ((a.start, a.end, b.start, b.end) if extend else (a.start, a.end))]
    start, end = n * rho + min(s) * u, n * rho + max(s) * u
    top_a, top_b = a.base_z + a.height, b.base_z + b.height
    top = top_b if b.height_from == "ceiling_line" else top_a
    # A foot the masks saw on the floor is the wall's foot, as a head on the ceiling line is its head:
    # the points may stop above it (furniture, a dark skirting). An L-room's inner wall had no point
    # below 0.48 m, out of ``level_snap_m``'s reach, and stood 0.48 m too short.
    base = min(a.base_z, b.base_z) if "floor_line" in b.sources else a.base_z
    fused = replace(a, start=(float(start[0]), float(start[1])), end=(float(end[0]), float(end[1])),
                    base_z=base, height=float(max(top - base, 1e-3)), plane=(a.plane[0], a.plane[1], 0.0, -float(rho)),
                    sources=sources, views=int(b.views), offset_se=float(se),
                    height_from="ceiling_line" if b.height_from == "ceiling_line" else (a.height_from or "points"),
                    confidence=float(max(a.confidence, b.confidence)))
    record["start"], record["end"] = list(fused.start), list(fused.end)
    return fused, record
