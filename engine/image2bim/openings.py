"""Stage "openings": windows and doors in the world frame (metres, z up), each on its host wall.

``extract_openings(ws, options)`` reads ``ws.walls_json`` and ``ws.alignment_json`` and, by
``OpeningOptions.method``, either

* ``dbscan`` (the paper, section 3.2.4): the window (label 2) and door (label 3) points of
  ``ws.cloud``, moved to the world frame, are clustered with DBSCAN (open3d); each cluster becomes a
  box in its host wall's coordinates: width along the wall, height in z, depth across (from the face
  back to the deepest points). A sparse SfM cloud holds tens of points per window where the paper's
  NeRF cloud held thousands, so the core sizes default far below the paper's 60 and 25 points, and
  the extent of the points is widened by the unbiased range factor (n + 1) / (n - 1) because
  scattered points never reach the true edges; or
* ``lift`` (default): every view's window and door mask components (``ws.mask_path``,
  ``cv2.connectedComponentsWithStats``) are lifted onto a wall's face plane by intersecting the
  pixel rays with it. The wall is the first face the component's centre ray meets in front of the
  camera, from the face's front side, within the wall's extent (else within ``wall_extent_margin_m``
  of it), so an opening seen past a nearer wall is not put on it. Each
  component becomes a rectangle in wall coordinates (u along the wall from ``start``, z). Rectangles
  of one class on one wall that overlap are one opening; it needs ``min_views`` views, and each of
  its four edges is the median over the views that saw that edge. A component cut by the image
  border is a partial view: its edges along the cut are not measured and are left out of the
  medians (the view still counts as support). Confidence is the share of the views that should
  have seen the opening (its centre projects into the image, unoccluded) that did. Masks say
  nothing about the recess, so when ``ws.cloud`` exists the depth is measured from the labelled
  points of the opening's class inside its rectangle (``lift_depth_from_cloud``).

Then every ``dbscan`` cluster gets a host wall by perpendicular distance to the face planes, among
the walls whose extent (plus ``wall_extent_margin_m``) holds its centroid; one farther than
``max_host_distance_m`` from every wall is dropped and listed with the reason (a ``lift`` opening
lies on its wall's face by construction; mask components whose ray meets no wall are counted in
``dropped``, and so are openings seen in fewer than ``min_views`` views or in less than
``min_view_fraction`` of the views that show their place: false blobs of imperfect masks). ``center`` is the centre of the opening's box,
which spans from the wall face back by ``depth`` (``center = face point - normal * depth / 2``);
without a measured depth (flush, or too few points) ``depth`` is left out and ``center`` lies on
the face. Writes ``ws.openings_json``::

    {"method": "lift", "windows": [{"id": "win0", "host_wall_id": "w0", "center": [x, y, z],
      "width": m, "height": m, "depth": m (optional), "confidence": 0..1, "u_range": [u0, u1],
      "z_range": [z0, z1], "views": n | "points": n}, ...], "doors": [... "door0" ...],
     "dropped": [{"kind": "window", "reason": "...", "center": [x, y, z] | null, ...}]}
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .atomic import write_json
from .errors import InputError, StageError
from .geometry.camera import Intrinsics, View, pixel_rays, project
from .labels import DOOR, WINDOW
from .options import OpeningOptions
from .orient import world_cloud, world_views
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, record_stage
from .workspace import Workspace

STAGE = "openings"
#: A rectangle side is split in this many pieces; an edge is measured when non-border boundary
#: pixels lie on at least half of them.
_EDGE_BINS = 8
KINDS = {WINDOW: "window", DOOR: "door"}
ID_PREFIX = {"window": "win", "door": "door"}


@dataclass
class OpeningsResult:
    windows: list[dict]
    doors: list[dict]
    dropped: list[dict]
    method: str
    skipped: bool = False
    seconds: float = 0.0
    counts: dict = field(default_factory=dict)


@dataclass(frozen=True)
class WallFace:
    """A wall's measured face as a vertical plane, world frame, metres, z up.

    ``origin`` is ``start`` at z = 0, ``direction`` the unit plan vector start -> end, ``normal`` the
    unit plan normal toward the cameras; wall coordinates are u (metres along ``direction`` from
    ``start``), z (world) and n (signed distance from the face, positive toward the cameras).
    """

    id: str
    start: np.ndarray
    direction: np.ndarray
    normal: np.ndarray
    length: float
    base_z: float
    top_z: float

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
        return WallFace(str(d["id"]), start, direction, normal, length, base, base + float(d["height"]))

    def to_wall(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) world points -> (n, 3) wall coordinates u, z, n."""
        rel = points[:, :2] - self.start
        return np.stack([rel @ self.direction, points[:, 2], rel @ self.normal], axis=1)

    def to_world(self, u: float, z: float, n: float = 0.0) -> np.ndarray:
        xy = self.start + self.direction * u + self.normal * n
        return np.array([xy[0], xy[1], z])

    def within_extent(self, u: np.ndarray, z: np.ndarray, margin: float) -> np.ndarray:
        return ((u >= -margin) & (u <= self.length + margin)
                & (z >= self.base_z - margin) & (z <= self.top_z + margin))

    def ray_hits(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """Ray parameter t (metres along unit ``dirs``) where each ray meets the face plane; inf if never."""
        n3 = np.array([self.normal[0], self.normal[1], 0.0])
        denom = dirs @ n3
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((np.array([self.start[0], self.start[1], 0.0]) - origins) @ n3) / denom
        t[~np.isfinite(t) | (np.abs(denom) < 1e-9)] = np.inf
        return t


def extract_openings(ws: Workspace, options: OpeningOptions = OpeningOptions(),
                     progress: Progress | None = None) -> OpeningsResult:
    """Find the windows and doors, host them on walls and write ``ws.openings_json``."""
    t0 = time.perf_counter()
    progress = progress or Progress()
    if options.method not in ("dbscan", "lift"):
        raise InputError(f"openings: unknown method {options.method!r} (dbscan or lift)")
    for path in (ws.walls_json, ws.alignment_json):
        if not path.exists():
            raise StageError(STAGE, f"{path} does not exist; run the earlier stages first")
    inputs = [ws.walls_json, ws.alignment_json]
    if options.method == "dbscan":
        if not ws.cloud.exists():
            raise StageError(STAGE, f"{ws.cloud} does not exist; run the cloud stage first")
        inputs.append(ws.cloud)
    else:
        if not ws.poses_json.exists():
            raise StageError(STAGE, f"{ws.poses_json} does not exist; run the poses stage first")
        inputs.append(ws.poses_json)
        if options.lift_depth_from_cloud and ws.cloud.exists():
            inputs.append(ws.cloud)
        inputs += sorted(ws.masks.glob("*.png")) if ws.masks.is_dir() else []
    fingerprint = {"options": options_dict(options), "inputs": [file_signature(p) for p in inputs],
                   "versions": _versions(options.method)}
    if is_fresh(ws, STAGE, fingerprint, [ws.openings_json]):
        doc = json.loads(ws.openings_json.read_text(encoding="utf-8"))
        return OpeningsResult(doc["windows"], doc["doors"], doc["dropped"], doc["method"], True,
                              time.perf_counter() - t0)

    walls = _load_walls(ws)
    if options.method == "dbscan":
        found, dropped = _dbscan_openings(ws, walls, options, progress)
    else:
        found, dropped = _lift_openings(ws, walls, options, progress)

    by_kind = {"window": [], "door": []}
    order = {w.id: i for i, w in enumerate(walls)}
    for op in sorted(found, key=lambda o: (order[o["host_wall_id"]], o["u_range"][0], o["z_range"][0])):
        kind = op.pop("kind")
        op = {"id": f"{ID_PREFIX[kind]}{len(by_kind[kind])}", **op}
        by_kind[kind].append(op)
    doc = {"method": options.method, "windows": by_kind["window"], "doors": by_kind["door"],
           "dropped": dropped}
    write_json(ws.openings_json, doc)
    counts = {"windows": len(doc["windows"]), "doors": len(doc["doors"]), "dropped": len(dropped)}
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, fingerprint, [ws.openings_json], seconds, counts)
    return OpeningsResult(doc["windows"], doc["doors"], dropped, options.method, False, seconds, counts)


# --- inputs ---------------------------------------------------------------------------------------

def _versions(method: str) -> dict:
    import cv2

    out = {"numpy": np.__version__, "opencv": cv2.__version__}
    if method == "dbscan":
        import open3d

        out["open3d"] = open3d.__version__
    return out


def _load_walls(ws: Workspace) -> list[WallFace]:
    try:
        doc = json.loads(ws.walls_json.read_text(encoding="utf-8"))
        walls = [WallFace.from_dict(d) for d in doc["walls"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise StageError(STAGE, f"{ws.walls_json} is not a valid wall list ({exc})") from exc
    if not walls:
        raise StageError(STAGE, f"{ws.walls_json} lists no walls; openings need host walls")
    return walls


# --- hosting --------------------------------------------------------------------------------------

def _host(walls: list[WallFace], point: np.ndarray, options: OpeningOptions) -> tuple[int | None, float]:
    """Index of the wall whose face plane is nearest to ``point`` among those whose extent holds it."""
    best, best_d = None, np.inf
    for i, w in enumerate(walls):
        u, z, n = w.to_wall(point[None])[0]
        if w.within_extent(np.array([u]), np.array([z]), options.wall_extent_margin_m)[0] and abs(n) < best_d:
            best, best_d = i, abs(n)
    return best, best_d


def _box_entry(kind: str, wall: WallFace, u0: float, u1: float, z0: float, z1: float,
               depth: float | None, confidence: float, **extra) -> dict:
    centre = wall.to_world(0.5 * (u0 + u1), 0.5 * (z0 + z1), -0.5 * depth if depth else 0.0)
    entry = {"kind": kind, "host_wall_id": wall.id, "center": _r(centre), "width": _r(u1 - u0),
             "height": _r(z1 - z0)}
    if depth:
        entry["depth"] = _r(depth)
    entry.update({"confidence": _r(min(max(confidence, 0.0), 1.0)), "u_range": _r([u0, u1]),
                  "z_range": _r([z0, z1]), **extra})
    return entry


def _r(x, nd: int = 4):
    if isinstance(x, (list, tuple, np.ndarray)):
        return [round(float(v), nd) for v in x]
    return round(float(x), nd)


# --- method "dbscan" ------------------------------------------------------------------------------

def _dbscan_openings(ws, walls, options, progress):
    import open3d as o3d

    cloud = world_cloud(ws)
    found, dropped = [], []
    params = {WINDOW: (options.window_eps_m, options.window_min_points),
              DOOR: (options.door_eps_m, options.door_min_points)}
    for step, (cls, (eps, min_points)) in enumerate(params.items()):
        kind = KINDS[cls]
        sel = cloud.labels == cls
        pts, conf = cloud.points[sel], cloud.confidence[sel]
        progress.update(step, len(params), f"{kind} points: {len(pts)}")
        if len(pts) == 0:
            continue
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        labels = np.asarray(pcd.cluster_dbscan(eps=eps, min_points=min_points, print_progress=False))
        for k in range(labels.max() + 1 if len(labels) else 0):
            members = labels == k
            p, c = pts[members], conf[members]
            centroid = p.mean(axis=0)
            hi, dist = _host(walls, centroid, options)
            if hi is None or dist > options.max_host_distance_m:
                dropped.append({"kind": kind, "reason": _far_reason(dist, options), "center": _r(centroid),
                                "points": int(len(p))})
                continue
            wall = walls[hi]
            uzn = wall.to_wall(p)
            n = len(p)
            widen = (n + 1) / (n - 1) if options.dbscan_range_correction and n > 2 else 1.0
            spans = []
            for axis in (0, 1):
                lo, hi_ = uzn[:, axis].min(), uzn[:, axis].max()
                mid, half = 0.5 * (lo + hi_), 0.5 * (hi_ - lo) * widen
                spans.append((mid - half, mid + half))
            depth = _depth(uzn[:, 2], options)
            found.append(_box_entry(kind, wall, spans[0][0], spans[0][1], spans[1][0], spans[1][1], depth,
                                    float(np.mean(c)), points=int(n)))
    progress.update(1.0)
    return found, dropped


def _depth(n: np.ndarray, options: OpeningOptions) -> float | None:
    """Recess behind the face from the points' signed distances n (metres, + toward the cameras)."""
    deepest = -float(np.percentile(n, options.depth_percentile))
    return deepest if deepest >= options.min_depth_m else None


def _far_reason(dist: float, options: OpeningOptions) -> str:
    if not np.isfinite(dist):
        return "within no wall's extent"
    return f"{dist:.2f} m from the nearest wall face (max_host_distance_m {options.max_host_distance_m})"


# --- method "lift" --------------------------------------------------------------------------------

@dataclass
class _Rect:
    view: int
    kind: str
    wall: int
    box: np.ndarray
    """u0, u1, z0, z1 in the wall's coordinates, metres."""
    valid: np.ndarray
    """Which of the four edges this view measured (False: cut by the image border)."""
    area_px: int

    @property
    def area(self) -> float:
        return max(self.box[1] - self.box[0], 0.0) * max(self.box[3] - self.box[2], 0.0)


def _lift_openings(ws, walls, options, progress):
    import cv2

    views = world_views(ws)
    cloud = world_cloud(ws) if options.lift_depth_from_cloud and ws.cloud.exists() else None
    cls_of = {kind: cls for cls, kind in KINDS.items()}
    rects: list[_Rect] = []
    seen_views = []
    unhosted = {"window": 0, "door": 0}
    for vi, view in enumerate(views):
        progress.update(vi, len(views), view.name)
        path = ws.mask_path(view.name)
        if not path.exists():
            continue
        mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if mask is None or mask.ndim != 2:
            raise InputError(f"{path}: not a single-channel label-id mask")
        k = view.intrinsics
        if mask.shape != (k.height, k.width):
            raise InputError(f"{path}: mask is {mask.shape[1]}x{mask.shape[0]} but the camera of "
                             f"{view.name} in {ws.poses_json.name} is {k.width}x{k.height}")
        seen_views.append(vi)
        for cls, kind in KINDS.items():
            binary = (mask == cls).astype(np.uint8)
            if not binary.any():
                continue
            count, comp, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
            big = [ci for ci in range(1, count) if stats[ci, cv2.CC_STAT_AREA] >= options.min_component_px]
            if not big:
                continue
            # The centroid pixel's ray picks the wall; pixel indices are at +0.5 in camera coordinates.
            o, d = pixel_rays(k, view.pose, centroids[big] + 0.5)
            hosts, _ = _first_wall_hit(walls, o, d, options.wall_extent_margin_m)
            for ci, wi in zip(big, hosts):
                rect = None if wi < 0 else _lift_component(walls[wi], int(wi), view, vi, kind, comp, ci,
                                                           stats[ci], options)
                if rect is None:
                    unhosted[kind] += 1
                else:
                    rects.append(rect)
    if not seen_views:
        raise StageError(STAGE, f"none of the {len(views)} registered views has a mask in {ws.masks}")
    progress.update(1.0, None, "combining views")

    found, dropped = [], []
    for (wi, kind), group_rects in _by_wall_and_kind(rects).items():
        for group in _group(group_rects, options.group_overlap, options.group_margin_m):
            wall = walls[wi]
            support = sorted({r.view for r in group})
            box = np.empty(4)
            measured = 0
            for e in range(4):
                vals = [r.box[e] for r in group if r.valid[e]]
                if vals:
                    box[e] = float(np.median(vals))
                    measured += 1
                else:  # no view saw this edge: the partial views' envelope is a lower bound
                    box[e] = min(r.box[e] for r in group) if e in (0, 2) else max(r.box[e] for r in group)
            centre = wall.to_world(0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3]))
            if len(support) < options.min_views:
                dropped.append({"kind": kind, "reason": f"seen in {len(support)} view(s), min_views is "
                                f"{options.min_views}", "center": _r(centre), "views": len(support)})
                continue
            # Lifted onto wall wi's face, the opening is at distance 0 from it; only its extent can fail.
            if not wall.within_extent(np.array([0.5 * (box[0] + box[1])]), np.array([0.5 * (box[2] + box[3])]),
                                      options.wall_extent_margin_m)[0]:
                dropped.append({"kind": kind, "reason": f"centre outside wall {wall.id}'s extent",
                                "center": _r(centre), "views": len(support)})
                continue
            expected = _views_expecting(walls, wi, centre, [views[i] for i in seen_views],
                                        options.wall_extent_margin_m)
            confidence = len(support) / max(expected, len(support))
            if confidence < options.min_view_fraction:
                dropped.append({"kind": kind, "reason": f"seen in {len(support)} of the {expected} views that "
                                f"show its place, min_view_fraction is {options.min_view_fraction}",
                                "center": _r(centre), "views": len(support)})
                continue
            depth = None
            if cloud is not None:
                uzn = wall.to_wall(cloud.points[cloud.labels == cls_of[kind]])
                inside = ((uzn[:, 0] >= box[0]) & (uzn[:, 0] <= box[1]) & (uzn[:, 1] >= box[2])
                          & (uzn[:, 1] <= box[3]) & (uzn[:, 2] >= -options.max_host_distance_m)
                          & (uzn[:, 2] <= options.max_host_distance_m))
                if inside.sum() >= options.min_depth_points:
                    depth = _depth(uzn[inside, 2], options)
            found.append(_box_entry(kind, wall, *box, depth, confidence, views=len(support),
                                    full_views=len({r.view for r in group if r.valid.all()}),
                                    edges_measured=measured))
    for kind, n in unhosted.items():
        if n:
            dropped.append({"kind": kind, "reason": f"{n} mask component(s) whose ray meets no wall within "
                            "its extent", "center": None, "views": 0})
    return found, dropped


def _first_wall_hit(walls, origins, dirs, margin) -> tuple[np.ndarray, np.ndarray]:
    """Per ray: index of the first wall face it meets in front of the camera (-1: none), and t.

    Only faces seen from their front (the side their normal points to) count. A hit within a wall's
    measured extent wins over one that only falls within ``margin`` of it: past a corner, a wall's
    margin lies in front of its neighbour's face and must not capture the neighbour's openings.
    """
    n_rays = len(origins)
    best = {tier: (np.full(n_rays, -1), np.full(n_rays, np.inf)) for tier in ("strict", "margin")}
    for i, w in enumerate(walls):
        t = w.ray_hits(origins, dirs)
        front = dirs @ np.array([w.normal[0], w.normal[1], 0.0]) < 0
        hit = origins + dirs * np.where(np.isfinite(t), t, 0.0)[:, None]
        uzn = w.to_wall(hit)
        ahead = (t > 1e-6) & np.isfinite(t) & front
        for tier, m in (("strict", 0.0), ("margin", margin)):
            idx, best_t = best[tier]
            ok = ahead & w.within_extent(uzn[:, 0], uzn[:, 1], m) & (t < best_t)
            best_t[ok], idx[ok] = t[ok], i
    idx, t = best["strict"]
    fallback = idx < 0
    idx[fallback], t[fallback] = best["margin"][0][fallback], best["margin"][1][fallback]
    return idx, t


def _lift_component(wall: WallFace, wi: int, view, vi, kind, comp, ci, stat, options) -> _Rect | None:
    """Component ``ci`` of ``comp`` lifted onto ``wall``'s face: a rectangle in wall coordinates."""
    import cv2

    k: Intrinsics = view.intrinsics
    x0, y0, w, h = (int(stat[j]) for j in range(4))
    roi = (comp[y0:y0 + h, x0:x0 + w] == ci).astype(np.uint8)
    contours, _ = cv2.findContours(roi, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    px = np.concatenate([c.reshape(-1, 2) for c in contours]) + [x0, y0]
    b = options.border_px
    on_border = (px[:, 0] < b) | (px[:, 1] < b) | (px[:, 0] >= k.width - b) | (px[:, 1] >= k.height - b)
    # Lift the corners of each boundary pixel: the region's edge lies on the pixel squares' outline,
    # half a pixel outside the boundary pixels' centres.
    corners = (px[:, None, :] + np.array([[0, 0], [1, 0], [0, 1], [1, 1]])[None]).reshape(-1, 2).astype(float)
    corner_border = np.repeat(on_border, 4)
    o, d = pixel_rays(k, view.pose, corners)
    t = wall.ray_hits(o, d)
    good = np.isfinite(t) & (t > 1e-6)
    if good.sum() < 4:
        return None
    uz_all = np.full((len(corners), 2), np.nan)
    uz_all[good] = wall.to_wall(o[good] + d[good] * t[good, None])[:, :2]
    uz, border = uz_all[good], corner_border[good]
    box = np.array([uz[:, 0].min(), uz[:, 0].max(), uz[:, 1].min(), uz[:, 1].max()])
    valid = np.ones(4, bool)
    if border.any():
        # A pixel's footprint on the wall along u and z (long along u at a grazing view), metres.
        per_px = uz_all.reshape(-1, 4, 2)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            footprint = np.nanmedian(np.nanmax(per_px, axis=1) - np.nanmin(per_px, axis=1), axis=0)
        for e in range(4):
            axis, other = (0, 1) if e < 2 else (1, 0)
            tol = 2.0 * float(footprint[axis])
            extreme = (uz[:, axis] <= box[e] + tol) if e % 2 == 0 else (uz[:, axis] >= box[e] - tol)
            inner = extreme & ~border
            # A measured edge is a run of non-border pixels along most of the rectangle's side; a cut
            # by the border leaves only the two corners of it at the extreme.
            lo, hi = box[2 * other], box[2 * other + 1]
            bins = np.floor((uz[inner, other] - lo) / max(hi - lo, 1e-9) * _EDGE_BINS).astype(int)
            covered = len(np.unique(np.clip(bins, 0, _EDGE_BINS - 1)))
            valid[e] = covered >= 0.5 * _EDGE_BINS
    return _Rect(vi, kind, wi, box, valid, int(stat[4]))


def _by_wall_and_kind(rects: list[_Rect]) -> dict:
    out: dict = {}
    for r in rects:
        out.setdefault((r.wall, r.kind), []).append(r)
    return out


def _overlap(a: np.ndarray, b: np.ndarray, margin: float) -> float:
    """Intersection over the smaller rectangle's area (a partial view lies inside the whole one).

    Both grow by ``margin`` first: a sliver seen at a grazing angle may lie just outside the other.
    """
    a, b = a + [-margin, margin, -margin, margin], b + [-margin, margin, -margin, margin]
    iu = min(a[1], b[1]) - max(a[0], b[0])
    iz = min(a[3], b[3]) - max(a[2], b[2])
    if iu <= 0 or iz <= 0:
        return 0.0
    small = min((a[1] - a[0]) * (a[3] - a[2]), (b[1] - b[0]) * (b[3] - b[2]))
    return iu * iz / small if small > 0 else 0.0


def _group(rects: list[_Rect], min_overlap: float, margin: float) -> list[list[_Rect]]:
    """Greedy grouping: the most complete, most agreed-on view of an opening founds its group; others
    join by overlap.

    Agreement is the number of other rectangles that match this one (intersection over union at
    least ``min_overlap``): a component where an imperfect mask joined two openings, or a false
    blob grew one, is the largest but matches few, so it must not found a group and swallow both.
    """
    boxes = np.array([r.box for r in rects]) if rects else np.zeros((0, 4))
    agree = _agreement(boxes, min_overlap)
    rank = {id(r): a for r, a in zip(rects, agree)}
    order = sorted(rects, key=lambda r: (-int(r.valid.sum()), -rank[id(r)], -r.area_px))
    groups: list[list[_Rect]] = []
    for r in order:
        scores = [_overlap(r.box, g[0].box, margin) for g in groups]
        if scores and max(scores) >= min_overlap:
            groups[int(np.argmax(scores))].append(r)
        else:
            groups.append([r])
    return groups


def _agreement(boxes: np.ndarray, min_iou: float, chunk: int = 1024) -> np.ndarray:
    """Per box (u0, u1, z0, z1): how many other boxes overlap it with IoU >= ``min_iou``."""
    n = len(boxes)
    out = np.zeros(n, int)
    area = np.clip(boxes[:, 1] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 2], 0, None)
    for a in range(0, n, chunk):
        b = boxes[a:a + chunk]
        iu = np.clip(np.minimum(b[:, None, 1], boxes[None, :, 1]) - np.maximum(b[:, None, 0], boxes[None, :, 0]), 0, None)
        iz = np.clip(np.minimum(b[:, None, 3], boxes[None, :, 3]) - np.maximum(b[:, None, 2], boxes[None, :, 2]), 0, None)
        inter = iu * iz
        union = area[a:a + chunk, None] + area[None, :] - inter
        with np.errstate(invalid="ignore", divide="ignore"):
            iou = np.where(union > 0, inter / union, 0.0)
        out[a:a + chunk] = np.sum(iou >= min_iou, axis=1) - 1
    return out


def _views_expecting(walls, wall_index, centre, views: list[View], margin: float) -> int:
    """How many views have ``centre`` (on wall ``wall_index``'s face) in their image, unoccluded."""
    if not views:
        return 0
    inside = np.zeros(len(views), bool)
    for i, v in enumerate(views):
        k = v.intrinsics
        uv, z = project(centre[None], k, v.pose)
        inside[i] = z[0] > 0 and 0 <= uv[0, 0] < k.width and 0 <= uv[0, 1] < k.height
    origins = np.array([v.pose.center for v in views])
    dirs = centre - origins
    dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
    hosts, _ = _first_wall_hit(walls, origins, dirs, margin)
    return int(np.sum(inside & (hosts == wall_index)))
