"""Camera paths: a hand-held walk through a room and the paper's drone flight around a block.

Poses are ``cam_from_world`` (OpenCV camera frame, world metres, z up), ordered along the path so
consecutive frames overlap strongly (what sequential matching expects).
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


def drone_standoff_m(building_height: float) -> float:
    """Horizontal distance of the passes from the facades, metres: the facade fills the view."""
    return float(np.clip(0.9 * building_height, 10.0, 25.0))


def drone_path(footprint: np.ndarray, building_height: float, pass_heights, circle_height: float, n: int,
               rng: np.random.Generator) -> list[Pose]:
    """Five passes around the block at ``pass_heights`` (metres) and a circle above it looking down.

    Each pass follows the facades at a fixed stand-off (straight along each facade, round at the
    corners, more frames where the view turns); the circle (about a fifth of the frames) looks at
    the block's middle from ``circle_height``.
    """
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    D = drone_standoff_m(building_height)
    n_circle = max(1, int(round(0.2 * n)))
    n_pass = n - n_circle
    per_pass = [n_pass // len(pass_heights) + (1 if i < n_pass % len(pass_heights) else 0)
                for i in range(len(pass_heights))]
    # Dense rounded rectangle around the block, parametrised by arc length plus turn.
    pts, looks, vlen = [], [], []
    sx, sy = hi - lo
    corners = [(hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1]), (lo[0], lo[1])]
    sides = [((lo[0] + sx / 2, lo[1] - D), (1.0, 0.0), sx / 2), ((hi[0] + D, lo[1]), (0.0, 1.0), sy),
             ((hi[0], hi[1] + D), (-1.0, 0.0), sx), ((lo[0] - D, hi[1]), (0.0, -1.0), sy),
             ((lo[0], lo[1] - D), (1.0, 0.0), sx / 2)]
    turn_weight = 0.6 * D  # metres of "path" per radian of turn
    for si, (p0, d, length) in enumerate(sides):
        m = max(2, int(length * 10))
        for t in np.arange(m) / m:
            pts.append(np.array(p0) + np.array(d) * length * t)
            looks.append(np.array([-d[1], d[0]]))  # inward: the block is on the left
            vlen.append(length / m)
        if si < 4:
            c = np.array(corners[si])
            a0 = np.arctan2(-looks[-1][1], -looks[-1][0])
            for t in np.arange(40) / 40:
                a = a0 + t * np.pi / 2
                pts.append(c + D * np.array([np.cos(a), np.sin(a)]))
                looks.append(-np.array([np.cos(a), np.sin(a)]))
                vlen.append((D + turn_weight) * (np.pi / 2) / 40)
    pts, looks = np.array(pts), np.array(looks)
    cum = np.concatenate([[0.0], np.cumsum(vlen)[:-1]])
    total = float(np.sum(vlen))
    poses = []
    for h, count in zip(pass_heights, per_pass):
        target_z = float(np.clip(h - 1.5, 1.0, building_height - 3.0))
        for k in range(count):
            i = int(np.searchsorted(cum, total * k / count, side="right") - 1)
            eye = np.array([*(pts[i] + rng.normal(0, 0.15, 2)), h + rng.normal(0, 0.1)])
            d = np.array([looks[i][0] * D, looks[i][1] * D, target_z - eye[2]])
            poses.append(jittered_pose(eye, d, rng.normal(0, np.radians(2)), rng.normal(0, np.radians(1.5)),
                                       rng.normal(0, np.radians(1))))
    centre = np.array([*(0.5 * (lo + hi)), 0.3 * building_height])
    radius = 0.5 * float(np.hypot(sx, sy)) + 0.6 * D
    for k in range(n_circle):
        a = -np.pi / 2 + 2 * np.pi * k / n_circle
        eye = np.array([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), circle_height])
        poses.append(jittered_pose(eye, centre - eye, rng.normal(0, np.radians(1.5)),
                                   rng.normal(0, np.radians(1.5)), rng.normal(0, np.radians(1))))
    return poses
