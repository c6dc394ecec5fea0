"""Up, the plan axes and the origin of a labelled cloud (sfm frame), before any metric scale.

Walls are vertical, so their normals are horizontal; floors and ceilings are level, so theirs are
vertical. Each labelled point gets a local plane normal from its nearest neighbours (counted in
points: no metric scale is needed); up is the direction most nearly perpendicular to the wall
normals and parallel to the floor and ceiling normals (``estimate_up``: first from the floor and
ceiling when there are enough, then both families, each normal weighted by the inverse of its
family's scatter), refined by
dropping the normals that disagree with it; the cameras (mostly upright photos) settle the sign and a single facade's
ambiguity. The plan axes follow the dominant wall direction; the origin is the plan middle of the
walls at the floor's height.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import StageError
from ..geometry.camera import View
from ..geometry.plan import rotation_2d
from ..labels import FLOOR, WALL
from ..options import OrientOptions

STAGE = "orient"


def local_normals(points: np.ndarray, options: OrientOptions, rng) -> np.ndarray:
    """(m, 3) unit normals of the flat neighbourhoods among (n, 3) points (sign arbitrary)."""
    return local_planes(points, options, rng)[1]


def local_planes(points: np.ndarray, options: OrientOptions, rng) -> tuple[np.ndarray, np.ndarray]:
    """The points (m, 3) of a fixed-seed sample of (n, 3) points whose neighbourhood is flat, and
    their unit normals (m, 3, sign arbitrary)."""
    from scipy.spatial import cKDTree

    k = options.normal_neighbors
    if len(points) <= k:
        return np.zeros((0, 3)), np.zeros((0, 3))
    sample = points
    if len(points) > options.max_normal_points:
        sample = points[rng.choice(len(points), options.max_normal_points, replace=False)]
    _, idx = cKDTree(points).query(sample, k=k)
    nb = points[idx]
    nb = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("mki,mkj->mij", nb, nb) / k
    evals, evecs = np.linalg.eigh(cov)
    total = evals.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        variation = np.where(total > 0, evals[:, 0] / total, 1.0)
    flat = variation <= options.max_surface_variation
    return sample[flat], evecs[flat, :, 0]


def camera_up(views: list[View]) -> np.ndarray | None:
    """Mean image-up direction (-y of the OpenCV camera) in the sfm frame, unit; None without views."""
    if not views:
        return None
    ups = np.array([-np.asarray(v.pose.R)[1] for v in views])
    mean = ups.mean(axis=0)
    norm = np.linalg.norm(mean)
    return mean / norm if norm > 1e-9 else None


def estimate_up(wall_n, flat_n, camera_up, options: OrientOptions) -> np.ndarray:
    """Unit up direction in the sfm frame (sign not yet fixed)."""
    use_walls = len(wall_n) >= options.min_surface_points
    use_flat = len(flat_n) >= options.min_surface_points
    if not use_walls and not use_flat:
        if camera_up is None:
            raise StageError(STAGE, "cannot find up: too few wall or floor points with a local plane, "
                             "and no camera poses")
        return camera_up
    sin_tol = math.sin(math.radians(options.upright_tolerance_deg))
    cos_tol = math.cos(math.radians(options.upright_tolerance_deg))
    least = math.sin(math.radians(options.up_min_normal_scatter_deg)) ** 2
    up = None
    for _ in range(options.up_iterations):
        # The first estimate is the floor's and ceiling's alone when there are enough: their normals
        # are up itself, while a blank wall's few points make normals that are no wall's (a plain
        # room's 57 of them, 21 degrees off horizontal at the median, tilted up by 6 degrees when the
        # two families counted alike). Then each family counts by the inverse of its own scatter
        # about the estimate, so a handful of stray normals cannot outweigh many good ones.
        walls = use_walls and (up is not None or not use_flat)
        both = walls and use_flat  # one family alone: its mean (the degenerate test below reads it)
        a = np.zeros((3, 3))
        if walls:
            sel = wall_n if up is None else wall_n[np.abs(wall_n @ up) <= sin_tol]
            if len(sel):
                a += sel.T @ sel / (max(float(np.mean((sel @ up) ** 2)), least) if both else len(sel))
        if use_flat:
            sel = flat_n if up is None else flat_n[np.abs(flat_n @ up) >= cos_tol]
            if len(sel):
                a -= sel.T @ sel / (max(float(np.mean(1.0 - (sel @ up) ** 2)), least) if both else len(sel))
        evals, evecs = np.linalg.eigh(a)
        new = evecs[:, 0]
        if not use_flat and evals[1] - evals[0] < options.degenerate_eigen_gap:
            # All walls face one way: up is anywhere in the plane of the two smallest directions;
            # the cameras' upright axis picks it.
            hint = camera_up if camera_up is not None else (up if up is not None else new)
            basis = evecs[:, :2]
            new = basis @ (basis.T @ hint)
            new /= np.linalg.norm(new)
        if up is not None and new @ up < 0:
            new = -new
        up = new
    return up


def orient_up_sign(up, camera_up, floor_pts, ceiling_pts, wall_pts) -> np.ndarray:
    """Flip ``up`` so it points up: by the cameras, else the floor lies below ceiling or walls."""
    if camera_up is not None and abs(up @ camera_up) > 0.1:
        return up if up @ camera_up > 0 else -up
    if len(floor_pts):
        above = ceiling_pts if len(ceiling_pts) else wall_pts
        if len(above):
            return up if np.median(above @ up) > np.median(floor_pts @ up) else -up
    return up


def rotation_to_z(up: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit ``up`` to +z by the shortest arc."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(up, z)
    c = float(up @ z)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def dominant_wall_angle(normals_up: np.ndarray, options: OrientOptions) -> float | None:
    """Angle (radians, -pi/4..pi/4) of the dominant wall normal direction modulo 90 degrees; None
    with fewer than ``min_surface_points`` wall normals."""
    h = normals_up[:, :2]
    mag = np.linalg.norm(h, axis=1)
    keep = mag >= math.cos(math.radians(options.upright_tolerance_deg))
    if keep.sum() < options.min_surface_points:
        return None
    return folded_peak_angle(np.arctan2(h[keep, 1], h[keep, 0]), options)


def folded_peak_angle(angles: np.ndarray, options: OrientOptions, weights: np.ndarray | None = None) -> float:
    """The dominant direction (radians, -pi/4..pi/4) of plan angles (radians) modulo 90 degrees: the
    peak of their folded histogram (180 bins, smoothed 1-2-3-2-1), refined by the circular mean of
    those within ``plan_axis_window_deg`` of it; each angle counts by its ``weights`` (None: alike)."""
    folded = 4.0 * np.asarray(angles, float)  # period 90 degrees becomes 360
    bins = 180
    hist, edges = np.histogram(np.angle(np.exp(1j * folded)), bins=bins, range=(-math.pi, math.pi),
                               weights=weights)
    kernel = np.array([1.0, 2.0, 3.0, 2.0, 1.0])
    smooth = sum(w * np.roll(hist, s) for w, s in zip(kernel, range(-2, 3)))
    peak = 0.5 * (edges[np.argmax(smooth)] + edges[np.argmax(smooth) + 1])
    near = np.abs(np.angle(np.exp(1j * (folded - peak)))) <= math.radians(4.0 * options.plan_axis_window_deg)
    if not near.any():
        return float(peak / 4.0)
    if weights is None:
        mean = np.angle(np.exp(1j * folded[near]).mean())
    else:
        mean = np.angle((np.asarray(weights, float)[near] * np.exp(1j * folded[near])).sum())
    return float(mean / 4.0)


def first_view_heading(views: list[View], rot: np.ndarray) -> np.ndarray | None:
    """Unit (2,) plan direction the first view faces, in the frame ``rot`` (3, 3) takes the sfm frame
    to (z up); None without views or for a view looking straight up or down with no image-up either.

    The camera's forward direction levelled: for a camera pitched by b, forward is (cos b d, sin b)
    and image-up (-sin b d, cos b), so d = up_z forward_xy - forward_z up_xy exactly; a photo taken
    straight down (a drone's) faces where its image-up points."""
    if not views:
        return None
    R = np.asarray(views[0].pose.R) @ rot.T  # cam_from_frame
    forward, image_up = R[2], -R[1]
    d = image_up[2] * forward[:2] - forward[2] * image_up[:2]
    norm = float(np.linalg.norm(d))
    return d / norm if norm > 1e-3 else None


def floor_outline_angle(floor_xy: np.ndarray, options: OrientOptions) -> float | None:
    """Angle (radians, -pi/4..pi/4) of the floor points' outline (n, 2, plan of a z-up frame): the
    side of the smallest box around them (rotating calipers over their convex hull), after dropping
    the points whose 8th neighbour is over 3 times the median such distance away (strays through a
    doorway, mislabelled points). None with fewer than ``min_surface_points`` points. A room's floor
    runs up to its walls, so its outline lies along them, whatever frame SfM started from."""
    from scipy.spatial import ConvexHull, QhullError, cKDTree

    if len(floor_xy) < options.min_surface_points:
        return None
    pts = floor_xy[:: -(-len(floor_xy) // 20000)] - np.median(floor_xy, axis=0)
    far = cKDTree(pts).query(pts, k=min(9, len(pts)))[0][:, -1]
    pts = pts[far <= 3.0 * np.median(far)]
    try:
        hull = pts[ConvexHull(pts).vertices]
    except (QhullError, ValueError):
        return None
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.arctan2(edges[:, 1], edges[:, 0]) % (0.5 * math.pi)

    def area(a: float) -> float:
        return float(np.prod(np.ptp(hull @ rotation_2d(a), axis=0)))

    return fold_quarter(float(min(angles, key=area)))


def fold_quarter(angle: float) -> float:
    """A plan direction (radians) modulo 90 degrees, in -pi/4..pi/4."""
    folded = angle % (0.5 * math.pi)
    return folded - 0.5 * math.pi if folded > 0.25 * math.pi else folded


def plan_yaw(normals_up: np.ndarray, heading: np.ndarray | None, options: OrientOptions,
             floor_xy: np.ndarray | None = None, lines_yaw: float | None = None) -> float:
    """Angle (radians) the plan axes are turned by from the frame ``normals_up`` are in (z up): the
    dominant wall direction (``dominant_wall_angle``; too few wall normals, a blank-walled room: the
    walls' foot lines in the masks, ``lines_yaw`` (``floor_lines.floor_lines``), else the
    outline of the floor points ``floor_xy`` (n, 2), ``floor_outline_angle``; none: 0), plus the
    quarter turn that makes plan +y the wall direction ``heading`` (unit (2,), the first photo's;
    ``first_view_heading``) faces, split at ``options.plan_up_corner_split_deg``. Without a heading,
    the smallest turn (-45..45 degrees)."""
    yaw = dominant_wall_angle(normals_up, options)
    if yaw is None:
        yaw = lines_yaw
    if yaw is None and floor_xy is not None:
        yaw = floor_outline_angle(floor_xy, options)
    yaw = 0.0 if yaw is None else yaw
    if heading is None or not options.plan_up_from_first_view:
        return yaw
    # After turning by -yaw - k 90 degrees the heading's angle is a - k 90; plan +y at 90 degrees
    # takes headings from split to the right of it to 90 - split to its left.
    a = math.degrees(math.atan2(heading[1], heading[0]) - yaw)
    low = 90.0 - options.plan_up_corner_split_deg
    k = math.floor((a - low) / 90.0)
    if (a - low) - 90.0 * k <= 0.0:  # the window is open at its low end
        k -= 1
    return yaw + math.radians(90.0 * k)


def origin_of(pts_r: np.ndarray, labels: np.ndarray, options: OrientOptions,
              feet_r: np.ndarray | None = None) -> np.ndarray:
    """(3,) origin in the rotated sfm frame: plan middle of the walls' feet read off the masks,
    ``feet_r`` (given for a blank-walled room, ``floor_lines``), else of the wall points, else of the
    floor (too few wall points), else of every point; z at the floor."""
    floor = pts_r[labels == FLOOR]
    walls = pts_r[labels == WALL]
    # The 1st and 99th percentiles of a plain room's 47-60 wall points moved 3.7-8 cm between two
    # seeds' runs, its floor points' too (only where the photos saw the floor); the feet run along
    # every wall.
    feet = feet_r if feet_r is not None else np.zeros((0, 3))
    plan = next((p for p in (feet, walls, floor) if len(p) >= options.min_surface_points), pts_r)
    lo, hi = np.percentile(plan[:, :2], [1.0, 99.0], axis=0)
    if len(floor) >= options.min_surface_points:
        z0 = float(np.median(floor[:, 2]))
    else:
        z0 = float(np.percentile(plan[:, 2], options.floor_percentile))
    return np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), z0])
