"""Stage "orient": from the reconstruction's arbitrary frame to the world frame (metres, z up).

``orient_and_scale(ws, options)`` reads ``ws.cloud`` (labelled points, "sfm" frame: arbitrary
scale, orientation and origin) and ``ws.poses_json``, and writes ``ws.alignment_json``::

    {"world_from_sfm": 4x4 similarity (x_world = s R x_sfm + t, scale included),
     "up_sfm": unit vector, the world's z axis expressed in the sfm frame,
     "scale": {"method": "given" | "door_height" | "unscaled", "factor": metres per sfm unit,
               "relative_uncertainty": one standard deviation as a fraction of the factor},
     "door_heights_sfm": measured height of each door used, sfm units}

How the frame is found:

* **Up.** Walls are vertical, so their normals are horizontal; floors and ceilings are level, so
  theirs are vertical. Each labelled point gets a local plane normal from its nearest neighbours
  (counted in points, so no metric scale is needed); up is the direction that is most nearly
  perpendicular to the wall normals and parallel to the floor/ceiling normals (smallest eigenvector
  of ``mean(n n^T)_wall - mean(n n^T)_floor``), refined by dropping normals that disagree with it.
  When the walls alone leave up undetermined (one facade, no floor), and for the sign, the cameras
  decide: photos are mostly upright, so the cameras' image-up axes (-y in OpenCV's camera frame)
  point roughly up. Without usable walls or floor, the cameras alone give up.
* **Plan axes** follow the dominant wall direction: horizontal wall-normal angles folded modulo
  90 degrees, the histogram's peak refined by a circular mean. Walls then run along x and y.
* **Origin:** z = 0 at the floor (median floor height; without floor points the lowest wall
  points), x = y = 0 at the middle of the walls' plan extent.
* **Scale:** ``options.scale`` ("given", exact); else ``options.door_height_m`` ("door_height":
  the door points are grouped in plan; each door reaches from the floor in front of it to its
  top edge, read off the label masks (vertical lines on the door's wall face projected into
  every view: where the run of door pixels ends; one height per view, outlying views set aside,
  the median weighted by pixel size, so imperfect masks that err by whole views do not move it),
  averaged with the point-based top where the two agree, else midway between its highest points and the
  lowest wall points above it (falling back to the spread of its own points where neighbours
  are missing); without floor points the bottom too is read off the masks, on the leaf's plane
  (on the wall face the floor seen in the recess before a set-back leaf would lift it); the
  factor is the known height over the median door height; the uncertainty comes from the
  spread between doors, between views and the number of points); else "unscaled" (factor 1, uncertainty 1.0, and
  every metre threshold of later stages is applied to reconstruction units).

Helpers for the later stages: ``load_alignment(ws)``, ``world_cloud(ws)`` (the labelled cloud in
world metres) and ``world_views(ws)`` (the registered views with poses in the world frame).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass

import numpy as np

from .atomic import write_json
from .cloud_io import LabelledCloud, read_cloud
from .errors import InputError, StageError
from .geometry.camera import Pose, View, project, views_from_json
from .labels import CEILING, DOOR, FLOOR, WALL
from .options import OrientOptions
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, record_stage
from .workspace import Workspace

STAGE = "orient"


@dataclass(frozen=True)
class Alignment:
    """The content of ``alignment.json``.

    ``world_from_sfm`` (4, 4): x_world = s R x_sfm + t, world metres (or sfm units when unscaled),
    z up. ``up_sfm`` (3,): world z in the sfm frame. ``door_heights_sfm``: sfm units.
    """

    world_from_sfm: np.ndarray
    up_sfm: np.ndarray
    scale_method: str
    scale_factor: float
    relative_uncertainty: float
    door_heights_sfm: tuple[float, ...] = ()

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) rotation part R of world_from_sfm (scale removed)."""
        return self.world_from_sfm[:3, :3] / self.scale_factor

    @property
    def translation(self) -> np.ndarray:
        """(3,) t of x_world = s R x_sfm + t, world units."""
        return self.world_from_sfm[:3, 3].copy()

    def to_dict(self) -> dict:
        return {"world_from_sfm": np.asarray(self.world_from_sfm).tolist(),
                "up_sfm": np.asarray(self.up_sfm).tolist(),
                "scale": {"method": self.scale_method, "factor": float(self.scale_factor),
                          "relative_uncertainty": float(self.relative_uncertainty)},
                "door_heights_sfm": [float(h) for h in self.door_heights_sfm]}

    @staticmethod
    def from_dict(d: dict) -> "Alignment":
        m = np.asarray(d["world_from_sfm"], dtype=float)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise ValueError("world_from_sfm is not a finite 4x4 matrix")
        s = d["scale"]
        return Alignment(m, np.asarray(d["up_sfm"], dtype=float), str(s["method"]), float(s["factor"]),
                         float(s["relative_uncertainty"]),
                         tuple(float(h) for h in d.get("door_heights_sfm", [])))


@dataclass
class OrientResult:
    alignment: Alignment
    skipped: bool = False
    counts: dict | None = None


def orient_and_scale(ws: Workspace, options: OrientOptions = OrientOptions(),
                     progress: Progress | None = None) -> OrientResult:
    """Find z up, the plan axes, the origin and the metric scale; write ``ws.alignment_json``."""
    progress = progress or Progress()
    if options.scale is not None and options.door_height_m is not None:
        raise InputError("orient: give either a scale (--scale) or a door height (--door-height), not both")
    for name in ("scale", "door_height_m"):
        value = getattr(options, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"orient: {name} must be a positive number, got {value}")
    if not ws.cloud.exists():
        raise StageError(STAGE, f"no labelled point cloud at {ws.cloud}; the cloud stage must run first")
    inputs = [p for p in (ws.cloud, ws.poses_json, ws.frames_json) if p.exists()]  # frames: the masks
    fingerprint = {"options": options_dict(options), "inputs": [file_signature(p) for p in inputs],
                   "versions": _versions()}
    if is_fresh(ws, STAGE, fingerprint, [ws.alignment_json]):
        return OrientResult(load_alignment(ws), skipped=True)

    t0 = time.perf_counter()
    cloud = read_cloud(ws.cloud)
    if len(cloud) == 0:
        raise StageError(STAGE, f"{ws.cloud} holds no points")
    views = _read_views(ws.poses_json) if ws.poses_json.exists() else []
    rng = np.random.default_rng(options.seed)
    pts = cloud.points.astype(float)
    wall_pts = pts[cloud.labels == WALL]
    floor_pts = pts[cloud.labels == FLOOR]
    ceiling_pts = pts[cloud.labels == CEILING]

    progress.update(0.1, message="normals")
    wall_n = _local_normals(wall_pts, options, rng)
    flat_n = np.concatenate([_local_normals(floor_pts, options, rng),
                             _local_normals(ceiling_pts, options, rng)])
    camera_up = _camera_up(views)
    progress.update(0.4, message="up")
    up = _estimate_up(wall_n, flat_n, camera_up, options)
    up = _orient_up_sign(up, camera_up, floor_pts, ceiling_pts, wall_pts)

    tilt = _rotation_to_z(up)
    yaw = _dominant_wall_angle(wall_n @ tilt.T, options)
    c, s = math.cos(-yaw), math.sin(-yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ tilt

    progress.update(0.6, message="origin")
    origin = _origin(pts @ rot.T, cloud.labels, options)

    progress.update(0.7, message="scale")
    door_heights: list[float] = []
    if options.scale is not None:
        method, factor, rel = "given", float(options.scale), 0.0
    elif options.door_height_m is not None:
        floor_z = origin[2] if len(floor_pts) >= options.min_surface_points else None
        masks = _MaskViews(ws, views, rot) if options.door_from_masks else None
        door_heights, factor_sfm, rel = _door_scale(pts @ rot.T, cloud.labels, floor_z, options, masks)
        if not door_heights:
            n_door = int(np.sum(cloud.labels == DOOR))
            raise StageError(STAGE, f"no door found in {ws.cloud} to measure the scale from "
                             f"({n_door} door-labelled points, need a group of at least "
                             f"{options.door_min_points}); give --scale instead")
        method, factor = "door_height", float(options.door_height_m) / factor_sfm
    else:
        method, factor, rel = "unscaled", 1.0, 1.0

    world_from_sfm = np.eye(4)
    world_from_sfm[:3, :3] = factor * rot
    world_from_sfm[:3, 3] = -factor * origin
    alignment = Alignment(world_from_sfm, up, method, factor, float(rel), tuple(door_heights))
    write_json(ws.alignment_json, alignment.to_dict())
    counts = {"wall_normals": int(len(wall_n)), "floor_ceiling_normals": int(len(flat_n)),
              "views": len(views), "doors": len(door_heights), "scale_method": method}
    record_stage(ws, STAGE, fingerprint, [ws.alignment_json], time.perf_counter() - t0, counts)
    progress.update(1.0, message=f"scale {method}")
    return OrientResult(alignment, skipped=False, counts=counts)


def load_alignment(ws: Workspace) -> Alignment:
    """The alignment the orient stage wrote; InputError naming the file when it is missing or bad."""
    path = ws.alignment_json
    if not path.exists():
        raise InputError(f"{path}: no alignment; the orient stage must run first")
    try:
        return Alignment.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a valid alignment ({exc})") from exc


def world_cloud(ws: Workspace) -> LabelledCloud:
    """The labelled cloud with points in the world frame (metres, z up)."""
    return read_cloud(ws.cloud).transformed(load_alignment(ws).world_from_sfm)


def world_views(ws: Workspace) -> list[View]:
    """The registered views with ``cam_from_world`` in the world frame, metric camera frame.

    For x_world = s R x_sfm + t and a camera x_cam_sfm = R_c x_sfm + t_c, the metric camera point
    s x_cam_sfm = R_c R^T (x_world - t) + s t_c, so R' = R_c R^T and t' = s t_c - R' t. Pixels do
    not change (projection is scale-free).
    """
    a = load_alignment(ws)
    rot, t, s = a.rotation, a.translation, a.scale_factor
    out = []
    for v in _read_views(ws.poses_json):
        r_new = v.pose.R @ rot.T
        out.append(View(v.name, v.intrinsics, Pose(r_new, s * v.pose.t - r_new @ t)))
    return out


def _read_views(path) -> list[View]:
    try:
        return views_from_json(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a valid poses file ({exc})") from exc


def _versions() -> dict:
    import open3d
    import scipy

    return {"numpy": np.__version__, "scipy": scipy.__version__, "open3d": open3d.__version__}


def _local_normals(points: np.ndarray, options: OrientOptions, rng) -> np.ndarray:
    """(m, 3) unit normals of the flat neighbourhoods among (n, 3) points (sign arbitrary)."""
    from scipy.spatial import cKDTree

    k = options.normal_neighbors
    if len(points) <= k:
        return np.zeros((0, 3))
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
    return evecs[variation <= options.max_surface_variation, :, 0]


def _camera_up(views: list[View]) -> np.ndarray | None:
    """Mean image-up direction (-y of the OpenCV camera) in the sfm frame, unit; None without views."""
    if not views:
        return None
    ups = np.array([-np.asarray(v.pose.R)[1] for v in views])
    mean = ups.mean(axis=0)
    norm = np.linalg.norm(mean)
    return mean / norm if norm > 1e-9 else None


def _estimate_up(wall_n, flat_n, camera_up, options: OrientOptions) -> np.ndarray:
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
    up = None
    for _ in range(options.up_iterations):
        a = np.zeros((3, 3))
        if use_walls:
            sel = wall_n if up is None else wall_n[np.abs(wall_n @ up) <= sin_tol]
            if len(sel):
                a += sel.T @ sel / len(sel)
        if use_flat:
            sel = flat_n if up is None else flat_n[np.abs(flat_n @ up) >= cos_tol]
            if len(sel):
                a -= sel.T @ sel / len(sel)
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


def _orient_up_sign(up, camera_up, floor_pts, ceiling_pts, wall_pts) -> np.ndarray:
    """Flip ``up`` so it points up: by the cameras, else the floor lies below ceiling or walls."""
    if camera_up is not None and abs(up @ camera_up) > 0.1:
        return up if up @ camera_up > 0 else -up
    if len(floor_pts):
        above = ceiling_pts if len(ceiling_pts) else wall_pts
        if len(above):
            return up if np.median(above @ up) > np.median(floor_pts @ up) else -up
    return up


def _rotation_to_z(up: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit ``up`` to +z by the shortest arc."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(up, z)
    c = float(up @ z)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _dominant_wall_angle(normals_up: np.ndarray, options: OrientOptions) -> float:
    """Angle (radians, -pi/4..pi/4) of the dominant wall normal direction modulo 90 degrees."""
    h = normals_up[:, :2]
    mag = np.linalg.norm(h, axis=1)
    keep = mag >= math.cos(math.radians(options.upright_tolerance_deg))
    if keep.sum() < options.min_surface_points:
        return 0.0
    folded = 4.0 * np.arctan2(h[keep, 1], h[keep, 0])  # period 90 degrees becomes 360
    bins = 180
    hist, edges = np.histogram(np.angle(np.exp(1j * folded)), bins=bins, range=(-math.pi, math.pi))
    kernel = np.array([1.0, 2.0, 3.0, 2.0, 1.0])
    smooth = sum(w * np.roll(hist, s) for w, s in zip(kernel, range(-2, 3)))
    peak = 0.5 * (edges[np.argmax(smooth)] + edges[np.argmax(smooth) + 1])
    near = np.abs(np.angle(np.exp(1j * (folded - peak)))) <= math.radians(4.0 * options.plan_axis_window_deg)
    mean = np.angle(np.exp(1j * folded[near]).mean()) if near.any() else peak
    return float(mean / 4.0)


def _origin(pts_r: np.ndarray, labels: np.ndarray, options: OrientOptions) -> np.ndarray:
    """(3,) origin in the rotated sfm frame: plan middle of the walls, z at the floor."""
    floor = pts_r[labels == FLOOR]
    walls = pts_r[labels == WALL]
    plan = walls if len(walls) else pts_r
    lo, hi = np.percentile(plan[:, :2], [1.0, 99.0], axis=0)
    if len(floor) >= options.min_surface_points:
        z0 = float(np.median(floor[:, 2]))
    else:
        z0 = float(np.percentile(plan[:, 2], options.floor_percentile))
    return np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), z0])


def _door_scale(pts_r: np.ndarray, labels: np.ndarray, floor_z: float | None,
                options: OrientOptions, masks: "_MaskViews | None" = None) -> tuple[list[float], float, float]:
    """Door heights (sfm units), their robust median and the median's relative uncertainty.

    ``pts_r``: (n, 3) points in the rotated sfm frame (z up, sfm units), ``labels`` their classes,
    ``floor_z`` the floor level there (None: no floor points).
    A door's top is where its points give way to the wall above it (the middle of the gap between
    the highest door points and the lowest wall points over it), its bottom the floor in front of
    it (the floor level where few floor points are near); each falls back to the door points' own
    spread where that neighbour is missing.
    Sparse points never reach an edge, so a boundary between two labels is placed far better than
    either side's extreme, and it is what the masks drew. Better still, where the label masks
    show the door (``masks``), its top and bottom edges are read off them (``_MaskViews``).
    """
    import open3d as o3d

    door_r = pts_r[labels == DOOR]
    if len(door_r) < options.door_min_points:
        return [], 0.0, 0.0
    z = door_r[:, 2]
    extent = float(np.percentile(z, 98) - np.percentile(z, 2))
    if extent <= 0:
        return [], 0.0, 0.0
    # Doors are full height, so group them in plan: a textureless band across a door cannot split it.
    plan = np.column_stack([door_r[:, :2], np.zeros(len(door_r))])
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(plan))
    groups = np.asarray(pcd.cluster_dbscan(eps=options.door_cluster_eps_fraction * extent,
                                           min_points=options.door_core_points))
    walls, floor = pts_r[labels == WALL], pts_r[labels == FLOOR]
    heights, meas = [], []
    for g in range(groups.max() + 1 if len(groups) else 0):
        member = door_r[groups == g]
        if len(member) < options.door_min_points:
            continue
        edges = masks.door_edges(member, walls, options) if masks is not None else None
        h, m = _one_door(member, walls, floor, floor_z, options, edges)
        if h > 0:
            heights.append(h)
            meas.append(m)
    if not heights:
        return [], 0.0, 0.0
    h = np.array(heights)
    med = float(np.median(h))
    keep = np.abs(h - med) <= options.door_outlier_ratio * med
    h, m = h[keep], np.array(meas)[keep]
    med = float(np.median(h))
    rel2 = float(np.mean(m ** 2)) / len(h)
    if len(h) >= 2:
        rel2 += (1.2533 * float(np.std(h, ddof=1)) / med) ** 2 / len(h)
    return [float(x) for x in h], med, math.sqrt(rel2)


def _one_door(door: np.ndarray, walls: np.ndarray, floor: np.ndarray, floor_z: float | None,
              options: OrientOptions, edges=None) -> tuple[float, float]:
    """Height of one door (rotated sfm frame, sfm units) and its relative uncertainty.

    ``edges``: (top, its standard error, bottom, its standard error) read off the masks, or None.
    The top comes from the masks when given, averaged (inverse variance) with the points' top where
    the two agree within ``door_top_agreement_sigmas``; the bottom from the floor first, else from
    the masks' bottom edge (read on the leaf's plane, see ``_MaskViews.door_edges``).
    """
    p = options.door_extent_percentile / 100.0
    z = door[:, 2]
    lo, hi = np.percentile(z, [100.0 * p, 100.0 * (1.0 - p)])
    rough = (hi - lo) / (1.0 - 2.0 * p)  # exact for points spread evenly over the door
    if rough <= 0:
        return 0.0, 0.0
    centre = door[:, :2].mean(axis=0)
    _, _, vt = np.linalg.svd(door[:, :2] - centre, full_matrices=False)
    along, across = vt[0], vt[1]
    u = (door[:, :2] - centre) @ along
    u0, u1 = np.percentile(u, [10.0, 90.0])
    reach = options.door_neighbour_fraction * rough
    var = 0.0  # squared uncertainty of top and bottom, sfm units^2

    wu = (walls[:, :2] - centre) @ along
    wn = (walls[:, :2] - centre) @ across
    # Sparse clouds leave gaps, so look higher above the door than across it.
    above = walls[(wu >= u0) & (wu <= u1) & (np.abs(wn) <= reach) & (walls[:, 2] > hi)
                  & (walls[:, 2] < hi + 2.0 * reach)]
    if len(above) >= options.door_min_neighbours:
        # Neither label's points reach the edge (features on the edge itself are split between
        # the labels), so the edge is the middle of the gap between them; the k-th most extreme
        # point on each side, so one stray label does not move it.
        k = min(options.door_edge_rank, len(above), len(z))
        wall_low = float(np.sort(above[:, 2])[k - 1])
        door_top = float(np.sort(z)[-k])
        top = 0.5 * (door_top + wall_low)
        top_var = (wall_low - door_top) ** 2 / 12.0
    else:
        top = hi + p * rough
        top_var = p * (1.0 - p) * rough ** 2 / len(z)
    if edges is not None:
        # Two independent reads of one edge: where they agree, each sharpens the other (imperfect
        # masks err by whole views); where they do not, the masks' edge is kept, but its error is
        # at least the disagreement, since one of the two is wrong.
        gap = edges[0] - top
        if gap ** 2 <= options.door_top_agreement_sigmas ** 2 * (edges[1] ** 2 + top_var):
            w_mask = top_var / max(top_var + edges[1] ** 2, 1e-300)
            top, top_var = top + w_mask * gap, edges[1] ** 2 * top_var / max(top_var + edges[1] ** 2, 1e-300)
        else:
            top, top_var = edges[0], edges[1] ** 2 + gap ** 2
    var += top_var

    fd = np.linalg.norm(floor[:, :2] - centre, axis=1) if len(floor) else np.zeros(0)
    near = max(reach + 0.5 * (u1 - u0), 0.5 * rough)
    below = floor[(fd <= near) & (floor[:, 2] < lo + reach)] if len(floor) else floor
    if len(below) >= options.door_min_neighbours:
        bottom = float(np.median(below[:, 2]))
        var += float(np.var(below[:, 2])) / len(below)
    elif floor_z is not None and -reach <= lo - floor_z <= 2.0 * reach:  # doors stand on the floor
        bottom = floor_z
    elif edges is not None and edges[2] is not None:
        bottom = edges[2]
        var += edges[3] ** 2
    else:
        bottom = lo - p * rough
        var += p * (1.0 - p) * rough ** 2 / len(z)
    height = top - bottom
    return (float(height), math.sqrt(var) / height) if height > 0 else (0.0, 0.0)


class _MaskViews:
    """The label masks with the poses re-expressed in the rotated sfm frame (z up, sfm units)."""

    def __init__(self, ws: Workspace, views: list[View], rot: np.ndarray):
        self.ws = ws
        self.views = [View(v.name, v.intrinsics, Pose(v.pose.R @ rot.T, v.pose.t)) for v in views]
        self._cache: dict = {}

    def mask(self, name: str) -> np.ndarray | None:
        if name not in self._cache:
            import cv2

            path = self.ws.mask_path(name)
            m = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.exists() else None
            self._cache[name] = m if m is not None and m.ndim == 2 else None
        return self._cache[name]

    def door_edges(self, door: np.ndarray, walls: np.ndarray, options: OrientOptions):
        """A door's (top, standard error, bottom, standard error) from the masks, sfm units, or None.

        The bottom pair is None when too few lines show the bottom edge.

        Vertical lines across the middle of the door are projected into every view; along each,
        the run of door pixels through the door's middle ends at the door's top and bottom edges.
        The top is read on the wall face (the masks outline the opening there), the bottom on
        the leaf's plane (its points), where leaf meets floor. A run that reaches the image
        border or the end of the line is not an edge. None when fewer than
        ``door_mask_min_edges`` lines show the top edge.
        """
        from .labels import DOOR as door_label

        z = door[:, 2]
        lo, hi = np.percentile(z, [2.0, 98.0])
        rough = hi - lo
        if rough <= 0 or not self.views:
            return None
        centre = door[:, :2].mean(axis=0)
        _, _, vt = np.linalg.svd(door[:, :2] - centre, full_matrices=False)
        along, across = vt[0], vt[1]
        u = (door[:, :2] - centre) @ along
        u0, u1 = np.percentile(u, [10.0, 90.0])
        wu, wn = (walls[:, :2] - centre) @ along, (walls[:, :2] - centre) @ across
        beside = (np.abs(wu) <= 0.5 * (u1 - u0) + 0.5 * rough) & (np.abs(wn) <= 0.3 * rough)
        leaf = float(np.median((door[:, :2] - centre) @ across))
        face = float(np.median(wn[beside])) if beside.sum() >= 10 else leaf
        step = rough / 400.0
        zs = np.arange(lo - 0.5 * rough, hi + 0.5 * rough, step)
        mid = int(np.argmin(np.abs(zs - 0.5 * (lo + hi))))
        tops, bottoms = {}, {}  # view name -> that view's edge heights along the lines
        # The top is read on the wall face, the bottom on the leaf's own plane (its points): a leaf
        # set back into the wall leaves floor between the face and the leaf, which a view from
        # above sees through the face-plane line's foot, so there the run of door pixels ends high.
        lines = [(uc, plane) for uc in np.linspace(u0 + 0.2 * (u1 - u0), u1 - 0.2 * (u1 - u0), 5)
                 for plane in dict.fromkeys((face, leaf))]
        for uc, plane in lines:
            xy = centre + along * uc + across * plane
            line = np.column_stack([np.full(len(zs), xy[0]), np.full(len(zs), xy[1]), zs])
            for v in self.views:
                uv, depth = project(line, v.intrinsics, v.pose)
                k = v.intrinsics
                inside = (depth > 0) & (uv[:, 0] >= 1) & (uv[:, 1] >= 1) & (uv[:, 0] < k.width - 1) & \
                    (uv[:, 1] < k.height - 1)
                if not inside[mid]:
                    continue
                mask = self.mask(v.name)
                if mask is None or mask.shape != (k.height, k.width):
                    continue
                label = np.zeros(len(zs), np.int16) - 1  # -1: outside the image
                label[inside] = mask[uv[inside, 1].astype(int), uv[inside, 0].astype(int)]
                if label[mid] != door_label:
                    continue
                # The run of door labels through the middle; its end is an edge only where the
                # line goes on in the image with another label.
                up = np.nonzero(label[mid:] != door_label)[0]
                # sfm units per pixel along the line here: a far view's edge is coarser.
                px = float(np.linalg.norm(uv[min(mid + 1, len(zs) - 1)] - uv[mid - 1])) / (2.0 * step)
                if plane == face and len(up) and label[mid + up[0]] >= 0:
                    tops.setdefault(v.name, []).append((zs[mid + up[0]] - 0.5 * step, 1.0 / max(px, 1e-12)))
                down = np.nonzero(label[:mid][::-1] != door_label)[0]
                if plane == leaf and len(down) and label[mid - 1 - down[0]] >= 0:
                    bottoms.setdefault(v.name, []).append((zs[mid - 1 - down[0]] + 0.5 * step,
                                                           1.0 / max(px, 1e-12)))
        top = _robust_edge(tops, options)
        if top is None:
            return None
        bottom = _robust_edge(bottoms, options)
        return (*top, None, None) if bottom is None else (*top, *bottom)


def _robust_edge(per_view: dict, options: OrientOptions) -> tuple[float, float] | None:
    """One edge's height and its standard error (sfm units) from what each view measured.

    ``per_view``: view name -> [(edge height, sfm units per pixel there), ...] along the lines.
    A view's mask errs as a whole, in pixels (its outline of the door is grown or shrunk by a few,
    or a false blob joins it), so the lines of one view are not independent: each view gives one
    height (the median of its lines) with the pixel size as its scale. Views farther than
    ``door_mask_outlier_mads`` scaled MADs (in pixels, at least ``door_mask_min_spread_px``) from
    the median are set aside; the edge is
    the median of the rest weighted by 1 / pixel size squared, so near views (fine pixels) count
    more, and the standard error is that of such a median of independent views.
    None when fewer than ``door_mask_min_edges`` lines, or fewer than 2 views, show the edge.
    """
    if sum(len(v) for v in per_view.values()) < options.door_mask_min_edges or len(per_view) < 2:
        return None
    h = np.array([float(np.median([e for e, _ in v])) for v in per_view.values()])
    size = np.array([float(np.median([s for _, s in v])) for v in per_view.values()])
    med = float(np.median(h))
    r = (h - med) / size  # pixels
    # Clean masks put most edges on the same pixel (MAD 0), and one occluded view must still go.
    mad = max(1.4826 * float(np.median(np.abs(r))), options.door_mask_min_spread_px)
    keep = np.abs(r) <= options.door_mask_outlier_mads * mad
    h, size = h[keep], size[keep]
    w = 1.0 / size ** 2
    order = np.argsort(h)
    cum = np.cumsum(w[order])
    edge = float(h[order][np.searchsorted(cum, 0.5 * cum[-1])])
    r = (h - edge) / size
    sigma_px = float(np.std(r, ddof=1)) if len(h) >= 2 else 0.0
    return edge, 1.2533 * sigma_px / math.sqrt(float(np.sum(w)))



__all__ = ["Alignment", "OrientResult", "orient_and_scale", "load_alignment", "world_cloud", "world_views"]
