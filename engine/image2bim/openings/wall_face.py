"""A wall's measured face as a vertical plane: wall coordinates, rays onto it, which wall a point or ray meets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..artifacts.walls import Wall
from ..geometry.camera import View
from ..options import OpeningOptions


@dataclass(frozen=True)
class WallFace:
    """A wall's measured face as a vertical plane, world frame, metres, z up.

    ``origin`` is ``start`` at z = 0, ``direction`` the unit plan vector start -> end, ``normal`` the
    unit plan normal toward the cameras; wall coordinates are u (metres along ``direction`` from
    ``start``), z (world) and n (signed distance from the face, positive toward the cameras).
    A wall with a ``thickness`` (both faces seen) also has its other face, ``thickness`` behind,
    facing the other way: views from that side meet it there, in the same u, z.
    """

    id: str
    start: np.ndarray
    direction: np.ndarray
    normal: np.ndarray
    length: float
    base_z: float
    top_z: float
    thickness: float = 0.0

    @staticmethod
    def from_wall(wall: Wall) -> "WallFace":
        return WallFace.from_dict(wall.to_dict())

    @staticmethod
    def from_dict(d: dict) -> "WallFace":
        start = np.asarray(d["start"], dtype=float)[:2]
        end = np.asarray(d["end"], dtype=float)[:2]
        length = float(np.linalg.norm(end - start))
        if length <= 0:
            raise ValueError(f"wall {d.get('id')!r} has start == end")
        direction = (end - start) / length
        normal = np.asarray(d["normal"], dtype=float)[:2]
        # The face line is authoritative; the normal only picks the side, so make it exactly perpendicular.
        perp = np.array([-direction[1], direction[0]])
        normal = perp if perp @ normal >= 0 else -perp
        base = float(d["base_z"])
        return WallFace(str(d["id"]), start, direction, normal, length, base, base + float(d["height"]),
                        float(d.get("thickness") or 0.0))

    def to_wall(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) world points -> (n, 3) wall coordinates u, z, n."""
        rel = points[:, :2] - self.start
        out = np.empty((len(points), 3))
        out[:, 0], out[:, 1], out[:, 2] = rel @ self.direction, points[:, 2], rel @ self.normal
        return out

    def to_world(self, u: float, z: float, n: float = 0.0) -> np.ndarray:
        xy = self.start + self.direction * u + self.normal * n
        return np.array([xy[0], xy[1], z])

    def within_extent(self, u: np.ndarray, z: np.ndarray, margin: float) -> np.ndarray:
        return ((u >= -margin) & (u <= self.length + margin)
                & (z >= self.base_z - margin) & (z <= self.top_z + margin))

    def ray_hits(self, origins: np.ndarray, dirs: np.ndarray, side: int = 1) -> np.ndarray:
        """Ray parameter t (metres along unit ``dirs``) where each ray meets the face plane (``side``
        1) or the other face's (-1, ``thickness`` behind); inf if never."""
        n3 = np.array([self.normal[0], self.normal[1], 0.0])
        denom = dirs @ n3
        plane = self.start if side > 0 else self.start - self.normal * self.thickness
        # Divided only where the ray is not parallel (np.errstate cost more than the division).
        t = np.divide((np.array([plane[0], plane[1], 0.0]) - origins) @ n3, denom, out=np.full(len(denom), np.inf),
                      where=np.abs(denom) >= 1e-9)
        t[~np.isfinite(t)] = np.inf
        return t


def host_of(walls: list[WallFace], point: np.ndarray, options: OpeningOptions) -> tuple[int | None, float]:
    """Index of the wall whose face plane is nearest to ``point`` among those whose extent holds it."""
    best, best_d = None, np.inf
    for i, w in enumerate(walls):
        u, z, n = w.to_wall(point[None])[0]
        if w.within_extent(np.array([u]), np.array([z]), options.wall_extent_margin_m)[0] and abs(n) < best_d:
            best, best_d = i, abs(n)
    return best, best_d


def first_wall_hit(walls, origins, dirs, margin) -> tuple[np.ndarray, np.ndarray]:
    """Per ray: index of the first wall face it meets in front of the camera (-1: none), and t
    (``first_wall_hits`` without the side)."""
    idx, t, _ = first_wall_hits(walls, origins, dirs, margin)
    return idx, t


def first_wall_hits(walls, origins, dirs, margin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per ray: index of the first wall face it meets in front of the camera (-1: none), t, and the
    side (1: the measured face, -1: a thick wall's other face).

    Only faces seen from their front (the side their normal points to) count. A hit within a wall's
    measured extent wins over one that only falls within ``margin`` of it: past a corner, a wall's
    margin lies in front of its neighbour's face and must not capture the neighbour's openings.
    """
    n_rays = len(origins)
    best = {tier: (np.full(n_rays, -1), np.full(n_rays, np.inf), np.ones(n_rays, int)) for tier in ("strict", "margin")}
    for i, w in enumerate(walls):
        toward = dirs @ np.array([w.normal[0], w.normal[1], 0.0])
        for side in ((1, -1) if w.thickness > 0 else (1,)):
            t = w.ray_hits(origins, dirs, side)
            front = toward < 0 if side > 0 else toward > 0
            hit = origins + dirs * np.where(np.isfinite(t), t, 0.0)[:, None]
            uzn = w.to_wall(hit)
            ahead = (t > 1e-6) & np.isfinite(t) & front
            for tier, m in (("strict", 0.0), ("margin", margin)):
                idx, best_t, sides = best[tier]
                ok = ahead & w.within_extent(uzn[:, 0], uzn[:, 1], m) & (t < best_t)
                best_t[ok], idx[ok], sides[ok] = t[ok], i, side
    idx, t, side = best["strict"]
    fallback = idx < 0
    for a, b in zip((idx, t, side), best["margin"]):
        a[fallback] = b[fallback]
    return idx, t, side


def views_expecting(walls, wall_index, centre, views: list[View], margin: float) -> int:
    """How many views have ``centre`` (on wall ``wall_index``'s face) in their image, unoccluded."""
    if not views:
        return 0
    # All views at once (a projection a view took 33 us, 150 views for each of a facade's 145 openings).
    rot = np.array([v.pose.R for v in views])
    pc = rot @ np.asarray(centre, dtype=float) + np.array([v.pose.t for v in views])  # camera frames
    k = np.array([[v.intrinsics.fx, v.intrinsics.fy, v.intrinsics.cx, v.intrinsics.cy, v.intrinsics.width,
                   v.intrinsics.height] for v in views])
    z = pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        px = k[:, 0] * pc[:, 0] / z + k[:, 2]
        py = k[:, 1] * pc[:, 1] / z + k[:, 3]
    inside = (z > 0) & (0 <= px) & (px < k[:, 4]) & (0 <= py) & (py < k[:, 5])
    origins = np.array([v.pose.center for v in views])
    dirs = centre - origins
    dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
    hosts, _ = first_wall_hit(walls, origins, dirs, margin)
    return int(np.sum(inside & (hosts == wall_index)))
