"""Stage "walls": wall faces from the wall-labelled points (paper, sections 3.2.2-3.2.3).

``extract_walls(ws, options)`` reads ``ws.cloud`` through the orient stage's alignment (world
frame, metres, z up) and the camera poses, and writes ``ws.walls_json``::

    {"frame": "world", "units": "m", "walls": [{"id": "w0", "start": [x, y], "end": [x, y],
      "normal": [nx, ny], "base_z": z, "height": h, "confidence": 0..1, "inlier_count": n,
      "plane": [a, b, c, d]}, ...]}

``start``/``end`` are the ends of the measured face line, ``normal`` (unit, plan) points from the
face toward the cameras that saw it and is on the left of start -> end (an interior room's walls
run counter-clockwise), ``plane`` is ``a x + b y + c z + d = 0`` with (a, b, c) that normal.

Steps, with the paper's parameters as the defaults in ``WallOptions``:

1. wall points (label 1): statistical outlier removal (20 neighbours, ratio 3.0), then voxel
   down-sampling (0.01 m), both open3d;
2. repeated RANSAC planes (open3d ``segment_plane``, 0.3 m, 1000 iterations) until ``max_walls``
   tries or fewer than 100 points remain; planes more than ``max_normal_z`` off vertical are not
   walls. The 0.3 m band is far too coarse for a face measured to a centimetre and may straddle
   two walls at a corner, so a second RANSAC at ``face_distance_m`` on its inliers picks the one
   face, which is refitted as a vertical plane by least squares on the points within
   ``face_distance_m``; only those belong to the wall and leave the pool (so the ends of the
   walls across a corner are not eaten by the 0.3 m band);
3. a face's points are split along the line where they leave a gap wider than ``max_gap_m``, so
   collinear walls become separate walls; each piece is refitted;
4. near-duplicate faces (within ``merge_angle_deg`` and ``merge_distance_m``, overlapping) are
   merged, as the paper's Revit step does (0.1 m, 5 degrees); a weak face within the 0.3 m band
   of a much stronger parallel one (``shadow_ratio``) is part of that wall and dropped;
5. per wall: the face line's ends are the extreme projections of its points on the line (the
   paper's PCA line; ``end_percentile`` for robust ends), extended over wall points on the face
   that the outlier filter dropped where a sparse cloud thins out (``end_extend_step_m``); base
   and height from its points' z (``height_percentile``), moved to the floor and the ceiling
   next to the wall when within ``level_snap_m`` of them; faces lower than
   ``min_wall_height_m`` (parapets) are dropped; confidence = inlier support x mean label
   confidence;
6. the normal is turned toward the cameras that see the face: in their image, in front, and
   not hidden behind another wall (a drone across the building has the far walls in its image);
7. the plan is tidied, because sparse points thin out at corners and the footprint must close:
   two ends of non-parallel walls whose lines meet ahead of both within ``corner_extend_m``
   (or behind by at most ``corner_snap_m``) both move to that intersection, nearest pairs
   first; an end left over moves onto a wall it nearly touches (T-junction, ``corner_snap_m``).

Without a metric scale (orient "unscaled") every metre option applies to reconstruction units.
Ids ``w0, w1, ...`` go counter-clockwise around the middle of the walls, starting at -x.
``load_walls(ws)`` reads the file back as ``Wall`` objects.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass

import numpy as np

from .atomic import write_json
from .errors import InputError, StageError
from .geometry.camera import View, project
from .labels import CEILING, FLOOR, WALL
from .options import WallOptions
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, record_stage
from .workspace import Workspace

STAGE = "walls"


@dataclass(frozen=True)
class Wall:
    """One measured wall face, world frame, metres, z up (see the module docstring)."""

    id: str
    start: tuple[float, float]
    end: tuple[float, float]
    normal: tuple[float, float]
    base_z: float
    height: float
    confidence: float
    inlier_count: int
    plane: tuple[float, float, float, float]

    @property
    def length(self) -> float:
        return float(math.dist(self.start, self.end))

    def to_dict(self) -> dict:
        return {"id": self.id, "start": [float(v) for v in self.start], "end": [float(v) for v in self.end],
                "normal": [float(v) for v in self.normal], "base_z": float(self.base_z),
                "height": float(self.height), "confidence": float(self.confidence),
                "inlier_count": int(self.inlier_count), "plane": [float(v) for v in self.plane]}

    @staticmethod
    def from_dict(d: dict) -> "Wall":
        return Wall(str(d["id"]), tuple(float(v) for v in d["start"][:2]), tuple(float(v) for v in d["end"][:2]),
                    tuple(float(v) for v in d["normal"][:2]), float(d["base_z"]), float(d["height"]),
                    float(d["confidence"]), int(d.get("inlier_count", 0)),
                    tuple(float(v) for v in d.get("plane", [d["normal"][0], d["normal"][1], 0.0, 0.0])))


@dataclass
class WallsResult:
    walls: list[Wall]
    skipped: bool = False
    counts: dict | None = None


@dataclass
class _Face:
    """Working state of one face: plan normal n (2,), offset rho (n . xy = rho), its points."""

    n: np.ndarray
    rho: float
    points: np.ndarray
    conf: np.ndarray

    @property
    def u(self) -> np.ndarray:
        return np.array([self.n[1], -self.n[0]])  # the normal is on the left of u

    def extent(self, pct: float = 0.0) -> tuple[float, float]:
        s = self.points[:, :2] @ self.u
        if pct > 0:
            lo, hi = np.percentile(s, [pct, 100.0 - pct])
            return float(lo), float(hi)
        return float(s.min()), float(s.max())


def extract_walls(ws: Workspace, options: WallOptions = WallOptions(),
                  progress: Progress | None = None) -> WallsResult:
    """Find the wall faces in the labelled cloud and write ``ws.walls_json``."""
    from .orient import world_cloud, world_views

    progress = progress or Progress()
    for path in (ws.cloud, ws.alignment_json):
        if not path.exists():
            raise StageError(STAGE, f"missing {path}; the cloud and orient stages must run first")
    inputs = [ws.cloud, ws.alignment_json] + ([ws.poses_json] if ws.poses_json.exists() else [])
    fingerprint = {"options": options_dict(options), "inputs": [file_signature(p) for p in inputs],
                   "versions": _versions()}
    if is_fresh(ws, STAGE, fingerprint, [ws.walls_json]):
        return WallsResult(load_walls(ws), skipped=True)

    t0 = time.perf_counter()
    cloud = world_cloud(ws)
    views = world_views(ws) if ws.poses_json.exists() else []
    wall = cloud.subset(cloud.labels == WALL)
    if len(wall) < options.min_points:
        raise StageError(STAGE, f"no wall found; {ws.cloud} has {len(wall)} wall-labelled points "
                         f"(need at least {options.min_points})")
    progress.update(0.02, message="filter")
    pts, conf = _clean(wall.points, wall.confidence.astype(float), options)
    faces = _ransac_faces(pts, conf, options, progress)
    pieces = [p for f in faces for p in _split(f, options)]
    pieces = _drop_shadows(_merge_duplicates(pieces, options), options)
    if not pieces:
        raise StageError(STAGE, f"no wall found; no vertical plane with at least {options.min_points} "
                         f"points among the {len(pts)} wall points of {ws.cloud}")
    progress.update(0.9, message="tidy")
    walls = [_to_wall(f, wall.points, options) for f in pieces]
    walls = [_to_levels(w, cloud.points[cloud.labels == FLOOR], cloud.points[cloud.labels == CEILING], options)
             for w in walls]
    walls = [w for w in walls if w.height >= options.min_wall_height_m]
    walls = _close_corners(_face_cameras(walls, views, wall.points), options)
    if not walls:
        raise StageError(STAGE, f"no wall found; every vertical face in {ws.cloud} is lower than "
                         f"{options.min_wall_height_m} m")
    walls = _ordered(walls)
    write_json(ws.walls_json, {"frame": "world", "units": "m", "walls": [w.to_dict() for w in walls]})
    counts = {"wall_points": int(len(wall)), "filtered_points": int(len(pts)), "planes": len(faces),
              "walls": len(walls)}
    record_stage(ws, STAGE, fingerprint, [ws.walls_json], time.perf_counter() - t0, counts)
    progress.update(1.0, message=f"{len(walls)} walls")
    return WallsResult(walls, skipped=False, counts=counts)


def load_walls(ws: Workspace) -> list[Wall]:
    """The walls the walls stage wrote; InputError naming the file when it is missing or bad."""
    path = ws.walls_json
    if not path.exists():
        raise InputError(f"{path}: no walls; the walls stage must run first")
    try:
        return [Wall.from_dict(d) for d in json.loads(path.read_text(encoding="utf-8"))["walls"]]
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise InputError(f"{path}: not a valid wall list ({exc})") from exc


def _versions() -> dict:
    import open3d

    return {"numpy": np.__version__, "open3d": open3d.__version__}


def _clean(points: np.ndarray, conf: np.ndarray, options: WallOptions) -> tuple[np.ndarray, np.ndarray]:
    """Statistical outlier removal then voxel down-sampling; the confidence rides in the colour."""
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.colors = o3d.utility.Vector3dVector(np.column_stack([conf, conf, conf]))
    if len(points) > options.outlier_neighbors:
        pcd, _ = pcd.remove_statistical_outlier(options.outlier_neighbors, options.outlier_std_ratio)
    if options.voxel_size_m > 0:
        pcd = pcd.voxel_down_sample(options.voxel_size_m)
    return np.asarray(pcd.points).copy(), np.asarray(pcd.colors)[:, 0].copy()


def _fit_line(xy: np.ndarray, n: np.ndarray, rho: float, bands) -> tuple[np.ndarray, float, np.ndarray]:
    """Total least squares line n . xy = rho on the points within each band in turn (metres)."""
    mask = np.ones(len(xy), bool)
    for band in bands:
        near = np.abs(xy @ n - rho) <= band
        if near.sum() < 3:
            break
        mask = near
        c = xy[mask].mean(axis=0)
        _, _, vt = np.linalg.svd(xy[mask] - c, full_matrices=False)
        new = vt[1] if vt[1] @ n >= 0 else -vt[1]
        n, rho = new, float(new @ c)
    return n, rho, np.abs(xy @ n - rho) <= bands[-1]


def _ransac_faces(pts, conf, options: WallOptions, progress: Progress) -> list[_Face]:
    import open3d as o3d

    o3d.utility.random.seed(options.seed)
    remaining = np.arange(len(pts))
    faces: list[_Face] = []
    bands = [options.face_distance_m] * 4
    for attempt in range(options.max_walls):
        if len(remaining) < options.min_points:
            break
        progress.update(0.05 + 0.8 * (1.0 - len(remaining) / len(pts)),
                        message=f"plane {attempt + 1}, {len(remaining)} points left")
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[remaining]))
        model, inliers = pcd.segment_plane(options.ransac_distance_m, 3, options.ransac_iterations)
        inliers = np.asarray(inliers, dtype=int)
        if len(inliers) < options.min_points:
            break
        a, b, c, d = (float(v) for v in model)
        norm3 = math.sqrt(a * a + b * b + c * c)
        horiz = math.hypot(a, b)
        if abs(c) / norm3 > options.max_normal_z or horiz == 0:
            remaining = np.delete(remaining, inliers)
            continue
        # Within the coarse band a plane may straddle two walls meeting at a corner; a second,
        # fine RANSAC on its inliers picks the one face that holds the most points.
        sub = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[remaining[inliers]]))
        fine, _ = sub.segment_plane(options.face_distance_m, 3, options.ransac_iterations)
        fa, fb, fc, fd = (float(v) for v in fine)
        if math.hypot(fa, fb) > 0 and abs(fc) / math.sqrt(fa * fa + fb * fb + fc * fc) <= options.max_normal_z:
            a, b, c, d, horiz = fa, fb, fc, fd, math.hypot(fa, fb)
        zm = float(pts[remaining[inliers], 2].mean())
        n0 = np.array([a, b]) / horiz
        rho0 = -(d + c * zm) / horiz
        n, rho, near = _fit_line(pts[remaining, :2], n0, rho0, bands)
        if near.sum() < options.min_points:
            remaining = np.delete(remaining, inliers)
            continue
        idx = remaining[near]
        faces.append(_Face(n, rho, pts[idx], conf[idx]))
        remaining = remaining[~near]
    return faces


def _split(face: _Face, options: WallOptions) -> list[_Face]:
    """Pieces of a face separated by gaps wider than ``max_gap_m`` along the line, each refitted."""
    s = face.points[:, :2] @ face.u
    order = np.argsort(s)
    breaks = np.nonzero(np.diff(s[order]) > options.max_gap_m)[0] + 1
    out = []
    for part in np.split(order, breaks):
        if len(part) < options.min_wall_points or np.ptp(s[part]) < options.min_wall_length_m:
            continue
        p = face.points[part]
        n, rho, _ = _fit_line(p[:, :2], face.n, face.rho, [options.face_distance_m])
        out.append(_Face(n, rho, p, face.conf[part]))
    return out


def _merge_duplicates(faces: list[_Face], options: WallOptions) -> list[_Face]:
    """Merge faces that are nearly the same plane and overlap or touch along it."""
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    faces = sorted(faces, key=lambda f: -len(f.points))
    merged = True
    while merged:
        merged = False
        for i in range(len(faces)):
            for j in range(i + 1, len(faces)):
                a, b = faces[i], faces[j]
                if abs(a.n @ b.n) < cos_tol:
                    continue
                mid_b = b.points[:, :2].mean(axis=0)
                mid_a = a.points[:, :2].mean(axis=0)
                if abs(mid_b @ a.n - a.rho) > options.merge_distance_m or \
                        abs(mid_a @ b.n - b.rho) > options.merge_distance_m:
                    continue
                lo_a, hi_a = a.extent()
                sb = b.points[:, :2] @ a.u
                if sb.min() > hi_a + options.max_gap_m or sb.max() < lo_a - options.max_gap_m:
                    continue
                p = np.concatenate([a.points, b.points])
                c = np.concatenate([a.conf, b.conf])
                n, rho, _ = _fit_line(p[:, :2], a.n, a.rho,
                                      [options.merge_distance_m, options.face_distance_m])
                faces[i] = _Face(n, rho, p, c)
                del faces[j]
                merged = True
                break
            if merged:
                break
    return faces


def _drop_shadows(faces: list[_Face], options: WallOptions) -> list[_Face]:
    """Drop weak faces inside a much stronger parallel face's RANSAC band.

    The paper's wall is every point within ``ransac_distance_m`` of its plane; we keep only the
    face band, so what lies a little behind a face (window frames and panes voted "wall" at the
    openings' edges) can come back as a plane of its own. Such a face, parallel within
    ``merge_angle_deg``, within ``ransac_distance_m`` and overlapping a face with at least
    ``1 / shadow_ratio`` times its points, is part of that wall. Two faces of one thick wall
    (both seen) hold comparable numbers of points and stay.
    """
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    keep = []
    for i, f in enumerate(faces):
        mid = f.points[:, :2].mean(axis=0)
        shadowed = False
        for j, g in enumerate(faces):
            if j == i or len(f.points) > options.shadow_ratio * len(g.points) or abs(f.n @ g.n) < cos_tol:
                continue
            if abs(mid @ g.n - g.rho) > options.ransac_distance_m:
                continue
            lo, hi = g.extent()
            s = f.points[:, :2] @ g.u
            if min(hi, s.max()) - max(lo, s.min()) > 0.5 * np.ptp(s):
                shadowed = True
                break
        if not shadowed:
            keep.append(f)
    return keep


def _to_wall(face: _Face, raw: np.ndarray, options: WallOptions) -> Wall:
    """The wall of a face; its normal's sign is still arbitrary (``_face_cameras`` fixes it)."""
    z = face.points[:, 2]
    if options.height_percentile > 0:
        zlo, zhi = np.percentile(z, [options.height_percentile, 100.0 - options.height_percentile])
    else:
        zlo, zhi = float(z.min()), float(z.max())
    n = face.n
    lo, hi = _extend_ends(face, raw, *face.extent(options.end_percentile), options)
    foot = face.n * face.rho
    start, end = foot + lo * face.u, foot + hi * face.u
    support = min(1.0, len(face.points) / options.full_support_points)
    confidence = float(np.clip(support * float(np.mean(face.conf)), 0.0, 1.0))
    return Wall("", (float(start[0]), float(start[1])), (float(end[0]), float(end[1])),
                (float(n[0]), float(n[1])), float(zlo), float(max(zhi - zlo, 1e-3)), confidence,
                int(len(face.points)), (float(n[0]), float(n[1]), 0.0, -float(face.rho)))


def _to_levels(w: Wall, floor: np.ndarray, ceiling: np.ndarray, options: WallOptions) -> Wall:
    """Move the wall's base to the floor and its top to the ceiling when they are this near.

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
    if ceil_z is not None and abs(top - ceil_z) <= options.level_snap_m:
        top = ceil_z
    if top - base <= 0:
        return w
    return Wall(w.id, w.start, w.end, w.normal, float(base), float(top - base), w.confidence, w.inlier_count,
                w.plane)


def _extend_ends(face: _Face, raw: np.ndarray, lo: float, hi: float, options: WallOptions) -> tuple[float, float]:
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
    return -_walk(-lo, -s[s < lo][::-1], options.end_extend_step_m), _walk(hi, s[s > hi], options.end_extend_step_m)


def _walk(end: float, beyond: np.ndarray, step: float) -> float:
    """Advance ``end`` over the ascending values ``beyond`` it while each is within ``step`` of the last."""
    for v in beyond:
        if v - end > step:
            break
        end = float(v)
    return end


def _flipped(w: Wall) -> Wall:
    """The same face seen from the other side: normal negated, start and end swapped."""
    a, b, c, d = w.plane
    return Wall(w.id, w.end, w.start, (-w.normal[0], -w.normal[1]), w.base_z, w.height, w.confidence,
                w.inlier_count, (-a, -b, -c, -d))


def _face_cameras(walls: list[Wall], views: list[View], raw: np.ndarray) -> list[Wall]:
    """Turn each wall's normal toward the cameras that saw it.

    A camera saw a point of the face when the point is in its image, in front of it, and the
    straight line between them passes no other wall (within that wall's height): a drone on
    the far side of a building has the far walls in its image too, behind the near ones. Each
    such camera votes for the side it stands on. Without any camera the walls are taken to
    be seen from the middle of all wall points (an interior).
    """
    out = []
    segs = [(np.array(w.start), np.array(w.end), w.base_z, w.base_z + w.height) for w in walls]
    centres = np.array([v.pose.center for v in views]) if views else np.zeros((0, 3))
    for i, w in enumerate(walls):
        a0, a1 = np.array(w.start), np.array(w.end)
        zmid = w.base_z + 0.5 * w.height
        samples = np.array([[*(a0 + t * (a1 - a0)), zmid] for t in np.linspace(0.0, 1.0, 7)[1:-1]])
        n = np.array(w.normal)
        votes, fallback = 0.0, 0.0
        for vi, v in enumerate(views):
            uv, depth = project(samples, v.intrinsics, v.pose)
            k = v.intrinsics
            seen = (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] >= 0) & (uv[:, 1] < k.height)
            for j, (b0, b1, zb0, zb1) in enumerate(segs):
                if j != i and seen.any():
                    seen &= ~_blocked(centres[vi], samples, b0, b1, zb0, zb1)
            side = np.sign((centres[vi, :2] - samples[:, :2]) @ n)
            votes += float(side[seen].sum())
            fallback += float(side.sum())
        if votes == 0.0:
            votes = fallback
        if votes == 0.0:
            votes = float((raw[:, :2].mean(axis=0) - samples[:, :2].mean(axis=0)) @ n)
        out.append(w if votes >= 0 else _flipped(w))
    return out


def _blocked(c: np.ndarray, pts: np.ndarray, b0, b1, zb0: float, zb1: float) -> np.ndarray:
    """(n,) bool: the segment from camera centre ``c`` (3,) to each point (n, 3) crosses wall b0-b1."""
    d = pts[:, :2] - c[:2]
    e = b1 - b0
    denom = d[:, 0] * e[1] - d[:, 1] * e[0]
    rel = b0 - c[:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[0] * e[1] - rel[1] * e[0]) / denom  # along camera -> point
        r = (rel[0] * d[:, 1] - rel[1] * d[:, 0]) / denom  # along the other wall
    z = c[2] + t * (pts[:, 2] - c[2])
    return (np.abs(denom) > 1e-12) & (t > 0) & (t < 0.999) & (r >= 0) & (r <= 1) & (z >= zb0) & (z <= zb1)


def _replace_end(w: Wall, which: str, p) -> Wall:
    start, end = (tuple(p), w.end) if which == "start" else (w.start, tuple(p))
    return Wall(w.id, (float(start[0]), float(start[1])), (float(end[0]), float(end[1])), w.normal,
                w.base_z, w.height, w.confidence, w.inlier_count, w.plane)


def _end(w: Wall, which: str) -> tuple[np.ndarray, np.ndarray]:
    """A wall end's point (2,) and the unit plan direction pointing out of the wall there."""
    p, q = (np.array(w.start), np.array(w.end)) if which == "start" else (np.array(w.end), np.array(w.start))
    return p, (p - q) / np.linalg.norm(p - q)


def _intersection(p, d, q, e) -> np.ndarray | None:
    """Where the lines p + t d and q + r e meet (plan), None when they are parallel."""
    cross = d[0] * e[1] - d[1] * e[0]
    if abs(cross) < 1e-12:
        return None
    rel = q - p
    return p + (rel[0] * e[1] - rel[1] * e[0]) / cross * d


def _crosses(a, b, walls: list[Wall], skip: set) -> bool:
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


def _close_corners(walls: list[Wall], options: WallOptions) -> list[Wall]:
    """Close the plan: pairs of wall ends meet at their lines' intersection; then T-junctions.

    A corner is two ends of non-parallel walls whose lines meet ahead of both (or behind by at
    most ``corner_snap_m``), each within ``corner_extend_m``: sparse clouds leave corners without
    points over a metre or more (little texture, grazing views). Pairs are taken cheapest first
    (the summed moves); an extension may not cross another wall. An end left over moves onto a
    non-parallel wall's line when that is within ``corner_snap_m`` of it and of that wall.
    """
    sin_min = math.sin(math.radians(options.snap_min_angle_deg))
    tol, reach = options.corner_snap_m, max(options.corner_extend_m, options.corner_snap_m)
    keys = [(i, which) for i in range(len(walls)) for which in ("start", "end")]
    pairs = []
    for x, (i, a) in enumerate(keys):
        p, d = _end(walls[i], a)
        for j, b in keys[x + 1:]:
            if j == i:
                continue
            q, e = _end(walls[j], b)
            if abs(d[0] * e[1] - d[1] * e[0]) < sin_min:
                continue
            meet = _intersection(p, d, q, e)
            ti, tj = float((meet - p) @ d), float((meet - q) @ e)
            if -tol <= ti <= reach and -tol <= tj <= reach:
                pairs.append((abs(ti) + abs(tj), i, a, j, b, meet))
    new = list(walls)
    done: set = set()
    for _, i, a, j, b, meet in sorted(pairs, key=lambda c: c[0]):
        if (i, a) in done or (j, b) in done:
            continue
        pi, _ = _end(walls[i], a)
        pj, _ = _end(walls[j], b)
        if _crosses(pi, meet, walls, {i, j}) or _crosses(pj, meet, walls, {i, j}):
            continue
        wi, wj = _replace_end(new[i], a, meet), _replace_end(new[j], b, meet)
        if wi.length >= options.min_wall_length_m and wj.length >= options.min_wall_length_m:
            new[i], new[j] = wi, wj
            done |= {(i, a), (j, b)}
    for i, a in keys:
        if (i, a) in done:
            continue
        p, d = _end(new[i], a)
        best, best_d = None, tol
        for j, o in enumerate(new):
            if j == i:
                continue
            b0, b1 = np.array(o.start), np.array(o.end)
            e = (b1 - b0) / np.linalg.norm(b1 - b0)
            if abs(d[0] * e[1] - d[1] * e[0]) < sin_min:
                continue
            meet = _intersection(p, d, b0, e)
            r = float(np.clip((meet - b0) @ e, 0.0, np.linalg.norm(b1 - b0)))
            dist = float(np.linalg.norm(meet - p))
            if dist <= best_d and float(np.linalg.norm(b0 + r * e - meet)) <= tol:
                best, best_d = meet, dist
        if best is not None:
            cand = _replace_end(new[i], a, best)
            if cand.length >= options.min_wall_length_m:
                new[i] = cand
    return new


def _ordered(walls: list[Wall]) -> list[Wall]:
    """Counter-clockwise around the length-weighted middle, from -x; ids w0, w1, ..."""
    mids = np.array([[(w.start[0] + w.end[0]) / 2, (w.start[1] + w.end[1]) / 2] for w in walls])
    lengths = np.array([w.length for w in walls])
    centre = (mids * lengths[:, None]).sum(axis=0) / lengths.sum()
    ang = np.arctan2(mids[:, 1] - centre[1], mids[:, 0] - centre[0])
    order = sorted(range(len(walls)), key=lambda i: (round(float(ang[i]), 9), -lengths[i]))
    out = []
    for k, i in enumerate(order):
        w = walls[i]
        out.append(Wall(f"w{k}", w.start, w.end, w.normal, w.base_z, w.height, w.confidence,
                        w.inlier_count, w.plane))
    return out


__all__ = ["Wall", "WallsResult", "extract_walls", "load_walls"]
