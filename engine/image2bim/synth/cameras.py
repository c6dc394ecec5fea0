"""Camera paths: a hand-held walk through a room and the paper's drone flight around a block.

Poses are ``cam_from_world`` (OpenCV camera frame, world metres, z up), ordered along the path so
consecutive frames overlap strongly (what sequential matching expects). A path is spread over the
number of frames asked for, so 20 frames are not the first 20 of 40.

- ``walk_path``: one loop ``WALK_INSET_M`` inside the walls at 1.5-1.7 m eye height, looking
  across the room (the inward normal of the path blended with the direction to the room's
  centroid, smoothed over a metre at the corners), a few degrees down, with small random jitter
  of position (3 cm), yaw and pitch (3 degrees) and roll (2 degrees).
- ``drone_path``: the paper's flight (section 3.1.1): five passes around the block at the
  paper's heights scaled to the building and a circle above it looking down.
"""

from __future__ import annotations

import numpy as np

from ..geometry.camera import Pose

WALK_INSET_M = 1.0
"""The walk keeps this far from the walls, metres (smaller in narrow rooms)."""
WALK_HEIGHT_M = (1.5, 1.7)
"""Eye height range of the hand-held walk, metres."""
WALK_PITCH_DEG = -3.0
"""Mean view elevation of the walk, degrees (slightly down, as a hand-held camera)."""


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def jittered_pose(eye, direction, yaw: float, pitch: float, roll: float) -> Pose:
    """Camera at ``eye`` looking along ``direction`` (world), turned by small angles in radians.

    yaw turns about the world vertical, pitch raises the view (positive up), roll about the view axis.
    """
    d = np.asarray(direction, dtype=float)
    d = _rot("z", yaw) @ d
    horiz = np.hypot(d[0], d[1])
    elev = np.arctan2(d[2], horiz) + pitch
    d = np.array([d[0] / horiz * np.cos(elev), d[1] / horiz * np.cos(elev), np.sin(elev)])
    base = Pose.look_at(eye, np.asarray(eye, dtype=float) + d)
    R = _rot("z", roll) @ base.R  # roll about the camera's own z (optical) axis
    return Pose(R, -R @ np.asarray(eye, dtype=float))


def _inset(poly: np.ndarray, r: float) -> np.ndarray:
    """A counter-clockwise polygon with every edge moved ``r`` inward (adjacent offset lines intersected)."""
    n = len(poly)
    out = []
    for i in range(n):
        a0, a1 = poly[i - 1], poly[i]
        b0, b1 = poly[i], poly[(i + 1) % n]
        da, db = (a1 - a0) / np.linalg.norm(a1 - a0), (b1 - b0) / np.linalg.norm(b1 - b0)
        pa = a0 + r * np.array([-da[1], da[0]])
        pb = b0 + r * np.array([-db[1], db[0]])
        # pa + s*da = pb + t*db
        m = np.array([da, -db]).T
        s = np.linalg.solve(m, pb - pa)[0]
        out.append(pa + s * da)
    return np.array(out)


def _centroid(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2
    return np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6 * area)


def _loop_samples(poly: np.ndarray, n_dense: int = 2000):
    """Dense points along a closed polygon, their cumulative arc length and edge's left normals."""
    pts, normals = [], []
    closed = np.vstack([poly, poly[:1]])
    lengths = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    per = np.maximum(2, np.round(n_dense * lengths / lengths.sum()).astype(int))
    for i in range(len(poly)):
        t = np.arange(per[i]) / per[i]
        pts.append(closed[i] + t[:, None] * (closed[i + 1] - closed[i]))
        d = (closed[i + 1] - closed[i]) / lengths[i]
        normals.append(np.repeat([[-d[1], d[0]]], per[i], axis=0))
    pts = np.concatenate(pts)
    step = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    return pts, np.concatenate([[0.0], np.cumsum(step)[:-1]]), float(step.sum()), np.concatenate(normals)


def walk_path(room: np.ndarray, n: int, rng: np.random.Generator, room_height: float,
              pitch_deg: float = WALK_PITCH_DEG) -> list[Pose]:
    """A loop inside the room (counter-clockwise plan polygon, metres), looking across it at the walls.

    pitch_deg : mean view elevation, degrees (negative: down).
    """
    extent = np.ptp(room, axis=0).min()
    loop = _inset(room, min(WALK_INSET_M, 0.3 * extent))
    pts, s, total, normals = _loop_samples(loop)
    centre = _centroid(room)
    start = rng.uniform(0, total)
    # The inward normal turns 90 degrees at each corner; averaging it over about a metre of path
    # turns the view gradually so neighbouring frames still overlap.
    window = 1.0
    poses = []
    phase = rng.uniform(0, 2 * np.pi)
    for k in range(n):
        sk = (start + total * k / n) % total
        idx = int(np.searchsorted(s, sk, side="right") - 1)
        near = np.abs(((s - sk + total / 2) % total) - total / 2) < window
        normal = normals[near].mean(axis=0)
        normal /= np.linalg.norm(normal)
        to_centre = centre - pts[idx]
        to_centre /= max(np.linalg.norm(to_centre), 1e-9)
        look = normal + 0.6 * to_centre
        look = np.array([look[0], look[1], 0.0]) / np.linalg.norm(look)
        lo, hi = WALK_HEIGHT_M
        z = 0.5 * (lo + hi) + 0.06 * np.sin(phase + 6 * np.pi * k / n) + rng.normal(0, 0.015)
        eye = np.array([*(pts[idx] + rng.normal(0, 0.03, 2)), float(np.clip(z, lo, min(hi, room_height - 0.3)))])
        poses.append(jittered_pose(eye, look, rng.normal(0, np.radians(3)),
                                   np.radians(pitch_deg) + rng.normal(0, np.radians(3)), rng.normal(0, np.radians(2))))
    return poses


CORNER_DENSITY = 1.5
"""Extra frame density at the block's corners, relative to in front of a facade."""


def drone_standoff_m(building_height: float) -> float:
    """Horizontal distance of the passes from the nearest facade, metres: the block fills the view."""
    return float(np.clip(1.2 * building_height, 12.0, 30.0))


def _standoff_point(centre, half, direction, D):
    """Where the ray from ``centre`` along ``direction`` is ``D`` from the rectangle (half sizes ``half``)."""
    lo, hi = 0.0, float(np.hypot(*half)) + D + 1.0
    for _ in range(60):  # bisection: distance to the rectangle grows monotonically along the ray
        mid = 0.5 * (lo + hi)
        off = np.maximum(np.abs(direction * mid) - half, 0.0)
        lo, hi = (mid, hi) if np.hypot(*off) < D else (lo, mid)
    return centre + direction * 0.5 * (lo + hi)


def drone_path(footprint: np.ndarray, building_height: float, pass_heights, circle_height: float, n: int,
               rng: np.random.Generator) -> list[Pose]:
    """Five passes around the block at ``pass_heights`` (metres) and a circle above it looking down.

    Each pass keeps ``drone_standoff_m`` from the nearest facade (straight along each facade, round
    at the corners) and looks at the block's middle. Frames are spread by angle about the block,
    denser toward the corners, where the view of both facades changes fastest (spread evenly by
    distance, or even by angle, SIFT fails to match across the corners with 24 frames a pass).
    The circle (about a fifth of the frames) looks down at the block from ``circle_height``.
    """
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    centre2, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    D = drone_standoff_m(building_height)
    n_circle = max(1, int(round(0.2 * n)))
    n_pass = n - n_circle
    per_pass = [n_pass // len(pass_heights) + (1 if i < n_pass % len(pass_heights) else 0)
                for i in range(len(pass_heights))]
    # Around a corner the view of both facades changes fastest: frames are denser there.
    grid = np.linspace(-np.pi / 2, 1.5 * np.pi, 3601)
    corner = np.arctan2(half[1] + D / np.sqrt(2), half[0] + D / np.sqrt(2))
    density = np.ones_like(grid)
    for c in (corner, np.pi - corner, np.pi + corner, -corner):
        gap = np.angle(np.exp(1j * (grid - c)))
        density += CORNER_DENSITY * np.exp(-(gap / np.radians(20.0)) ** 2)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(grid))])
    cdf /= cdf[-1]
    poses = []
    for h, count in zip(pass_heights, per_pass):
        target_z = float(np.clip(h - 1.5, 0.3 * building_height, building_height - 3.0))
        for k in range(count):
            a = float(np.interp(k / count, cdf, grid))
            u = np.array([np.cos(a), np.sin(a)])
            p = _standoff_point(centre2, half, u, D)
            eye = np.array([*(p + rng.normal(0, 0.15, 2)), h + rng.normal(0, 0.1)])
            target = np.array([*centre2, target_z])
            poses.append(jittered_pose(eye, target - eye, rng.normal(0, np.radians(2)),
                                       rng.normal(0, np.radians(1.5)), rng.normal(0, np.radians(1))))
    centre = np.array([*centre2, 0.3 * building_height])
    radius = float(np.hypot(*half)) + 0.6 * D
    for k in range(n_circle):
        a = -np.pi / 2 + 2 * np.pi * k / n_circle
        eye = np.array([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), circle_height])
        poses.append(jittered_pose(eye, centre - eye, rng.normal(0, np.radians(1.5)),
                                   rng.normal(0, np.radians(1.5)), rng.normal(0, np.radians(1))))
    return poses
