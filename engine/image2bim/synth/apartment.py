"""The ``apartment`` scene: three rooms behind thick exterior walls, thin partitions with open doorways,
and a hand-held walk through every room.

Plan (metres, z up): the inner faces of the exterior walls bound ``[0, W] x [0, D]`` (W 9-11, D
6.5-8, walls 0.25-0.35 thick, solid outside). A partition at ``x = a`` (0.10-0.15 thick) splits off the
left room R1; a second one at ``y = b`` (0.10-0.15) splits the right part into R2 (below) and R3
(above). Doorways without leaves join R1-R2 and R2-R3; the entrance (a door with a leaf) is in the
south wall; every room has a window or two on its exterior walls.

Truth (``gt_bim.json``, schema 1.1): each straight exterior side is one wall (its inner face, normal
into the flat, the exterior thickness); each partition is one wall with its thickness, its face on
R1's side (the vertical one) or R2's (the horizontal one), normal toward that room; ``rooms`` are the
three inner-face polygons; one level. An open doorway's box spans its wall's thickness.

Masks: an open doorway is labelled door where a view looks through it (``Building.portals``: label-only
quads in the doorway the renderer intersects besides the mesh), as a segmentation of a doorway would;
its reveals are door-labelled faces as every opening's are.

The walk: one loop per room (``cameras.walk_path``), each turned so that it ends by the door to the
next room, and a few frames through each doorway between them, joined to the loops by frames that
turn and step gradually (``_bridge``).
"""

from __future__ import annotations

import numpy as np

from .. import labels as L
from . import cameras
from .mesh import Hole, MeshBuilder, add_wall, M_CEILING, M_FLOOR, M_WALL

TRANSIT_FRAMES = 4
"""Frames walked through each doorway between two rooms' loops."""
BRIDGE_STEP_M = 0.4
BRIDGE_TURN_DEG = 25.0
"""Between a loop and a doorway, frames at most this far and this much turned apart (``_bridge``), as a
hand-held video's are: seed 31's walk turned 121 degrees between two frames at a doorway, no feature
matched across, and SfM split the walk in two."""


def _rect(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def apartment(seed: int, rng: np.random.Generator, building_cls, wall_cls, opening_cls, gt_fn):
    """The Building of an apartment (see the module docstring); the classes come from ``buildings``."""
    W, D = float(rng.uniform(9.0, 11.0)), float(rng.uniform(6.5, 8.0))
    height = float(rng.uniform(2.5, 2.9))
    te, tp, tq = float(rng.uniform(0.25, 0.35)), float(rng.uniform(0.10, 0.15)), float(rng.uniform(0.10, 0.15))
    a, b = W * float(rng.uniform(0.40, 0.50)), D * float(rng.uniform(0.45, 0.55))
    x1, x2 = a - tp / 2, a + tp / 2  # the vertical partition's faces
    y1, y2 = b - tq / 2, b + tq / 2  # the horizontal one's
    P = lambda *xy: np.array(xy, dtype=float)  # noqa: E731
    walls = [
        wall_cls(P(0, 0), P(W, 0), P(0, 1), height, te),      # 0 south
        wall_cls(P(W, 0), P(W, D), P(-1, 0), height, te),     # 1 east
        wall_cls(P(W, D), P(0, D), P(0, -1), height, te),     # 2 north
        wall_cls(P(0, D), P(0, 0), P(1, 0), height, te),      # 3 west
        wall_cls(P(x1, 0), P(x1, D), P(-1, 0), height, tp),   # 4 the vertical partition, seen from R1
        wall_cls(P(W, y1), P(x2, y1), P(0, -1), height, tq),  # 5 the horizontal one, seen from R2
    ]
    rooms = {"R1": _rect(0, 0, x1, D), "R2": _rect(x2, 0, W, y1), "R3": _rect(x2, y2, W, D)}
    door_h = float(rng.uniform(2.0, 2.2))
    dw = lambda: float(rng.uniform(0.8, 1.0))  # noqa: E731
    openings = []
    w1 = dw()
    u1 = float(rng.uniform(0.5, y1 - w1 - 0.5))  # R1-R2, along the vertical partition from y = 0
    openings.append(opening_cls("door", 4, u1, u1 + w1, 0.0, door_h, tp))
    w2 = dw()
    u2 = float(rng.uniform(0.5, (W - x2) - w2 - 0.5))  # R2-R3, along the horizontal one from x = W
    openings.append(opening_cls("door", 5, u2, u2 + w2, 0.0, door_h, tq))
    w3 = dw()
    u3 = float(rng.uniform(0.6, x1 - w3 - 0.6))  # the entrance, into R1 through the south wall
    openings.append(opening_cls("door", 0, u3, u3 + w3, 0.0, door_h, 0.08))
    # Windows: one or two per room on its exterior walls, clear of doors and partitions.
    spans = [(3, 0.6, D - 0.6), (2, W - x1 + 0.6, W - 0.6), (0, x2 + 0.6, W - 0.6), (1, 0.6, y1 - 0.6),
             (1, y2 + 0.6, D - 0.6), (2, 0.6, W - x2 - 0.6)]
    taken = [(0, u3 - 0.3, u3 + w3 + 0.3)]
    for wi, lo, hi in spans:
        width = float(rng.uniform(0.8, 1.4))
        for _ in range(50):
            u = float(rng.uniform(lo, hi - width))
            if hi - lo > width and not any(wj == wi and u < e and s < u + width for wj, s, e in taken):
                break
        else:
            continue
        taken.append((wi, u - 0.3, u + width + 0.3))
        sill = float(rng.uniform(0.8, 1.0))
        openings.append(opening_cls("window", wi, u, u + width, sill, sill + min(float(rng.uniform(1.0, 1.4)),
                                                                                 height - 0.3 - sill), 0.12))

    mb = MeshBuilder()
    portals = []
    for i, w in enumerate(walls):
        holes = [Hole(o.u0, o.u1, o.v0, o.v1, L.WINDOW if o.kind == "window" else L.DOOR, o.depth,
                      leaf=not (o.kind == "door" and i >= 4)) for o in openings if o.wall == i]
        ext = te if i < 4 else 0.0  # the exterior solid closes the outer corners; partitions abut
        add_wall(mb, w.start, w.end, -w.normal, 0.0, w.height, w.thickness, holes, ext, ext, M_WALL)
        for o in openings:
            if o.wall == i and o.kind == "door" and i >= 4:
                d = w.direction
                for depth in (0.0, w.thickness):  # both faces: seen from either room
                    c = [np.array([*(w.start + d * u - w.normal * depth), v]) for u, v in
                         ((o.u0, o.v0), (o.u1, o.v0), (o.u1, o.v1), (o.u0, o.v1))]
                    portals.append((np.array(c), L.DOOR))
    lo, hi = np.array([-1.0, -1.0]), np.array([W + 1.0, D + 1.0])
    mb.add_quad((lo[0], lo[1], 0), (hi[0], lo[1], 0), (hi[0], hi[1], 0), (lo[0], hi[1], 0), L.FLOOR, M_FLOOR)
    mb.add_quad((lo[0], lo[1], height), (hi[0], lo[1], height), (hi[0], hi[1], height), (lo[0], hi[1], height),
                L.CEILING, M_CEILING)

    gt = gt_fn("apartment", walls, openings)
    gt["schema_version"] = "1.1"
    gt["levels"] = [{"id": "L1", "name": "Level 1", "elevation": 0.0, "height": round(height, 9)}]
    for key in ("walls", "windows", "doors"):
        for item in gt[key]:
            item["level_id"] = "L1"
    gt["rooms"] = [{"id": name, "level_id": "L1", "polygon": [[round(float(x), 9), round(float(y), 9)] for x, y in poly],
                    "height": round(height, 9), "area": round(float(np.prod(np.ptp(poly, axis=0))), 9)}
                   for name, poly in rooms.items()]

    door_centre = lambda o: walls[o.wall].start + walls[o.wall].direction * 0.5 * (o.u0 + o.u1)  # noqa: E731
    d12, d23 = door_centre(openings[0]), door_centre(openings[1])
    path_seed = int(rng.integers(2**31))

    order = [("R1", d12), ("R2", d23), ("R3", None)]

    def walk(counts, n: int):
        r = np.random.default_rng([path_seed, n])
        poses = []
        prev_exit = None
        for (name, exit_door), k in zip(order, counts):
            loop = cameras.walk_path(rooms[name], int(k), r, height)
            if exit_door is not None:  # end the loop at the frame nearest the door to the next room
                last = int(np.argmin([np.linalg.norm(p.center[:2] - exit_door) for p in loop]))
                loop = loop[last + 1:] + loop[:last + 1]
            if prev_exit is not None:
                through = _through(prev_exit, rooms[name], r, height)
                poses += _bridge(poses[-1], through[0], r) + through + _bridge(through[-1], loop[0], r)
            poses += loop
            prev_exit = (exit_door, rooms[name])
        return poses

    def path(n: int):
        per = np.array([np.ptp(rooms[k], axis=0).sum() for k, _ in order])

        def shares(loops):
            counts = np.maximum(8, np.round(loops * per / per.sum()).astype(int))
            counts[-1] = max(8, loops - counts[:-1].sum())
            return counts

        # The bridges take frames from the loops, shared by the rooms' sizes; how many they take
        # depends on where the loops start, so a few rounds settle it, and the last room evens it out.
        bridges = 0
        for _ in range(6):
            counts = shares(n - TRANSIT_FRAMES * 2 - bridges)
            poses = walk(counts, n)
            if len(poses) == n:
                return poses
            bridges = len(poses) - int(counts.sum()) - TRANSIT_FRAMES * 2
        counts[-1] = max(8, counts[-1] + n - len(poses))
        return walk(counts, n)[:n]

    info = {"rooms": len(rooms), "partition_thickness_m": [round(tp, 6), round(tq, 6)],
            "exterior_thickness_m": round(te, 6)}
    building = building_cls("apartment", seed, True, mb.build(), walls, openings, door_h, path, gt, info)
    building.portals = portals
    return building


def _bridge(a, b, rng) -> list:
    """Frames between poses ``a`` and ``b`` (not included): the eye moves on a straight line and the
    view turns about the vertical, in equal steps of at most ``BRIDGE_STEP_M`` and ``BRIDGE_TURN_DEG``."""
    look_a, look_b = a.R[2], b.R[2]  # each camera's z axis in the world: where it looks
    yaw_a, yaw_b = np.arctan2(look_a[1], look_a[0]), np.arctan2(look_b[1], look_b[0])
    turn = (yaw_b - yaw_a + np.pi) % (2 * np.pi) - np.pi
    steps = int(max(np.ceil(np.linalg.norm(b.center - a.center) / BRIDGE_STEP_M),
                    np.ceil(abs(np.degrees(turn)) / BRIDGE_TURN_DEG), 1))
    out = []
    for k in range(1, steps):
        f = k / steps
        yaw = yaw_a + turn * f
        eye = (1 - f) * a.center + f * b.center + np.array([*rng.normal(0, 0.02, 2), rng.normal(0, 0.01)])
        out.append(cameras.jittered_pose(eye, np.array([np.cos(yaw), np.sin(yaw), 0.0]), rng.normal(0, np.radians(1)),
                                         np.radians(-3.0), rng.normal(0, np.radians(1))))
    return out


def _through(exit_info, next_room, rng, height):
    """Frames from in front of a doorway, through it, into the next room, looking ahead."""
    door, room = exit_info
    inside = cameras._centroid(next_room)
    here = cameras._centroid(room)
    ahead = inside - here
    ahead /= np.linalg.norm(ahead)
    # The doorway is crossed along the wall's normal direction nearest to "ahead".
    axis = np.array([np.sign(ahead[0]), 0.0]) if abs(ahead[0]) > abs(ahead[1]) else np.array([0.0, np.sign(ahead[1])])
    out = []
    for t in np.linspace(-1.0, 1.0, TRANSIT_FRAMES):
        xy = door + axis * t
        eye = np.array([xy[0], xy[1], 1.6 + rng.normal(0, 0.01)])
        out.append(cameras.jittered_pose(eye, np.array([axis[0], axis[1], 0.0]), rng.normal(0, np.radians(2)),
                                         np.radians(-3.0), rng.normal(0, np.radians(1))))
    return out
