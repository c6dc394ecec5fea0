"""The wall faces of a labelled cloud and their points (steps 1-4 of the walls stage).

``clean`` filters the wall points (statistical outlier removal, voxels; open3d), ``with_face_band``
widens the face band to the points' measured thickness, ``find_faces``
asks ``geometry.planes.consensus_planes`` for the vertical planes most RANSAC runs agree on, and
the rest works on ``Face`` objects: ``split`` at gaps along the line, ``merge_duplicates`` (the
paper's 0.1 m / 5 degrees), ``drop_shadows`` (weak faces in a strong one's RANSAC band),
``merge_relief`` (a wall's relief joins it). Metres, world frame, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..geometry.camera import View
from ..geometry.planes import LocalPlanes, PlaneSearch, consensus_planes, face_thickness, refine_line
from ..options import WallOptions
from ..progress import Progress
from .measure import to_levels, to_wall
from .sides import face_cameras


@dataclass
class Face:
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


def clean(points: np.ndarray, conf: np.ndarray, options: WallOptions) -> tuple[np.ndarray, np.ndarray]:
    """Statistical outlier removal then voxel down-sampling; the confidence rides in the colour."""
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.colors = o3d.utility.Vector3dVector(np.column_stack([conf, conf, conf]))
    if len(points) > options.outlier_neighbors:
        pcd, _ = pcd.remove_statistical_outlier(options.outlier_neighbors, options.outlier_std_ratio)
    if options.voxel_size_m > 0:
        pcd = pcd.voxel_down_sample(options.voxel_size_m)
    return np.asarray(pcd.points).copy(), np.asarray(pcd.colors)[:, 0].copy()


def with_face_band(pts: np.ndarray, options: WallOptions) -> tuple[WallOptions, LocalPlanes, float]:
    """``options`` with ``face_distance_m`` widened to ``face_band_sigmas`` times the measured face
    thickness of the (n, 3) wall points ``pts`` where that is wider; the points' ``LocalPlanes`` (for
    the RANSAC runs) and the thickness (metres, world units)."""
    local = LocalPlanes(pts, options.ransac_neighbors)
    thickness = face_thickness(pts, options.ransac_neighbors, options.max_normal_z, local)
    band = max(options.face_distance_m, options.face_band_sigmas * thickness)
    return replace(options, face_distance_m=band), local, thickness


def find_faces(pts, conf, options: WallOptions, progress: Progress,
               local: LocalPlanes | None = None) -> tuple[list[Face], dict]:
    """The vertical faces most RANSAC runs agree on, each with the points nearest to it; and the
    counts of ``consensus_planes``. ``local``: the points' ``LocalPlanes`` when already built."""
    search = PlaneSearch(ransac_distance=options.ransac_distance_m, face_distance=options.face_distance_m,
                         iterations=options.ransac_iterations, max_planes=options.max_walls,
                         min_points=options.min_points, max_normal_z=options.max_normal_z,
                         neighbours=options.ransac_neighbors, seed=options.seed, runs=options.ransac_runs, consensus=options.consensus,
                         same_angle_deg=options.same_plane_angle_deg, same_offset=options.same_plane_offset_m)
    planes, counts = consensus_planes(pts, search, lambda f, text: progress.update(0.05 + 0.8 * f, message=text),
                                      local)
    return [Face(p.n, p.rho, pts[p.indices], conf[p.indices]) for p in planes], counts


def split(face: Face, options: WallOptions) -> list[Face]:
    """Pieces of a face separated by gaps wider than ``max_gap_m`` along the line, each refitted."""
    s = face.points[:, :2] @ face.u
    order = np.argsort(s)
    breaks = np.nonzero(np.diff(s[order]) > options.max_gap_m)[0] + 1
    out = []
    for part in np.split(order, breaks):
        if len(part) < options.min_wall_points or np.ptp(s[part]) < options.min_wall_length_m:
            continue
        p = face.points[part]
        n, rho, _ = refine_line(p[:, :2], face.n, face.rho, options.face_distance_m)
        out.append(Face(n, rho, p, face.conf[part]))
    return out


def merge_duplicates(faces: list[Face], options: WallOptions) -> list[Face]:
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
                n, rho, _ = refine_line(p[:, :2], a.n, a.rho, options.merge_distance_m)
                n, rho, _ = refine_line(p[:, :2], n, rho, options.face_distance_m)
                faces[i] = Face(n, rho, p, c)
                del faces[j]
                merged = True
                break
            if merged:
                break
    return faces


def drop_shadows(faces: list[Face], options: WallOptions) -> list[Face]:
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


def merge_relief(faces: list[Face], views: list[View], raw: np.ndarray, floor: np.ndarray,
                  ceiling: np.ndarray, options: WallOptions) -> list[Face]:
    """Fold the relief of a wall into it: parallel faces seen from the same side, within
    ``ransac_distance_m`` of a face with more points and mostly beside it along its length.

    A real facade is not one plane: pilasters, quoins, a projecting bay, window surrounds stand a
    few tens of centimetres proud of the wall, and each may hold enough points to be a face of its
    own, found by some RANSAC runs and not by others. The paper's wall is every point within
    ``ransac_distance_m`` of its plane, so such faces are part of the wall; here their points join
    it and its line is refitted from its own (robust refit: the relief's points lie outside its face
    band and do not move it). Faces seen from opposite sides (a thin wall's two faces) stay apart.
    """
    if len(faces) < 2:
        return faces
    walls = [to_levels(to_wall(f, raw, options), floor, ceiling, options) for f in faces]
    sides = [1.0 if w.normal == o.normal else -1.0 for w, o in zip(walls, face_cameras(walls, views, raw))]
    cos_tol = math.cos(math.radians(options.merge_angle_deg))
    order = sorted(range(len(faces)), key=lambda i: (-len(faces[i].points), i))
    absorbed: dict[int, list[int]] = {i: [] for i in order}
    gone: set = set()
    for x, i in enumerate(order):
        if i in gone:
            continue
        a, na = faces[i], sides[i] * faces[i].n
        lo, hi = a.extent()
        for j in order[x + 1:]:
            b = faces[j]
            if j in gone or na @ (sides[j] * b.n) < cos_tol:
                continue
            if abs(b.points[:, :2].mean(axis=0) @ a.n - a.rho) > options.ransac_distance_m:
                continue
            s = b.points[:, :2] @ a.u
            if min(hi, s.max()) - max(lo, s.min()) > 0.5 * min(hi - lo, np.ptp(s)):
                absorbed[i].append(j)
                gone.add(j)
    out = []
    for i in sorted(i for i in absorbed if i not in gone):
        f = faces[i]
        if absorbed[i]:
            members = [f] + [faces[j] for j in absorbed[i]]
            pts = np.concatenate([m.points for m in members])
            conf = np.concatenate([m.conf for m in members])
            n, rho, _ = refine_line(pts[:, :2], f.n, f.rho, options.face_distance_m)
            f = Face(n, rho, pts, conf)
        out.append(f)
    return out
