"""Plan (2D, metres, z up dropped) geometry: footprints enclosed by wall face lines and rigid 2D fits.

Frames: every point here is ``[x, y]`` in metres in one plan frame (the caller's world frame seen
from above). Nothing here scales: the rigid fits are a rotation about z and a shift only.

Footprint from face lines (``footprint``): the face lines of possibly imperfect walls (gaps at
corners, small overshoots) are each extended by a tolerance and drawn on a fine grid; a flood fill
from outside the grid leaves the enclosed cells. The outline of the enclosed cells is traced,
simplified, and each of its edges is snapped onto the wall face line it runs along, so a well formed
room comes out with its exact area and perimeter, not a staircase's. Edges that follow no wall (a
gap bridged by the extension) keep the traced line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np


# --- rigid 2D fits ---------------------------------------------------------------------------


def rotation_2d(angle_rad: float) -> np.ndarray:
    """(2, 2) rotation about z by ``angle_rad`` (counter-clockwise seen from above)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def rotation_about_z(angle_rad: float) -> np.ndarray:
    """(3, 3) rotation about z by ``angle_rad``: ``rotation_2d`` in plan, z kept."""
    out = np.eye(3)
    out[:2, :2] = rotation_2d(angle_rad)
    return out


def kabsch_2d(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None):
    """Least-squares rigid motion ``dst ~ R @ src + t`` with no scale.

    src, dst : (n, 2) float, metres, paired row by row. Returns ``(R (2, 2), t (2,))``.
    """
    src = np.asarray(src, float)
    dst = np.asarray(dst, float)
    w = np.ones(len(src)) if weights is None else np.asarray(weights, float)
    w = w / w.sum()
    cs = w @ src
    cd = w @ dst
    h = (src - cs).T @ ((dst - cd) * w[:, None])
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, d]) @ u.T
    return r, cd - r @ cs


def icp_2d(src, dst, r0, t0, iterations=40, max_distance_m=0.5, keep_fraction=0.9,
           src_features=None, dst_features=None, dst_normals=None, point_weight=0.05):
    """Rigid ICP of ``src`` onto ``dst`` (rotation about z and shift; never a scale).

    src, dst : (n, 2) / (m, 2) float, metres. ``src_features`` / ``dst_features`` : optional (n, 2)
    extra coordinates used only to pick correspondences (e.g. wall normals times a weight in
    metres); the source's are rotated with it. ``dst_normals`` : optional (m, 2) unit normals of the
    lines ``dst`` was sampled on; with them each step minimises the point-to-line distance (which
    lets points slide along a wall, so it converges in a few steps) plus ``point_weight`` times the
    point-to-point one (which keeps a single straight wall from sliding freely); without them it is
    plain point-to-point with 2D Kabsch.
    The first half of the iterations keeps the closest ``keep_fraction`` of pairs, or all within 3
    times the median distance, at any distance (a coarse start may be far off); the second half
    also drops pairs beyond ``max_distance_m``.
    Returns ``(R, t, mean_distance_m)`` where the distance is in the joint (point + feature) space.
    """
    from scipy.spatial import cKDTree

    src = np.asarray(src, float)
    dst = np.asarray(dst, float)
    use_f = src_features is not None and dst_features is not None
    tree = cKDTree(np.hstack([dst, dst_features]) if use_f else dst)
    r, t = np.asarray(r0, float), np.asarray(t0, float)

    def pairs():
        moved = src @ r.T + t
        query = np.hstack([moved, np.asarray(src_features) @ r.T]) if use_f else moved
        dist, idx = tree.query(query)
        return moved, dist, idx

    for it in range(iterations):
        moved, dist, idx = pairs()
        # Trim only real outliers: dropping the far tail of an evenly spread residual (a scale
        # error) would tip the fit toward one side.
        keep = dist <= max(np.quantile(dist, keep_fraction), 3.0 * np.median(dist))
        if it >= iterations // 2:
            keep &= dist <= max_distance_m
        if keep.sum() < 3:
            break
        if dst_normals is None:
            r_new, t_new = kabsch_2d(src[keep], dst[idx[keep]])
        else:
            p, q, n = moved[keep], dst[idx[keep]], np.asarray(dst_normals)[idx[keep]]
            c = p.mean(axis=0)
            jp = np.stack([-(p - c)[:, 1], (p - c)[:, 0]], axis=1)
            w = math.sqrt(point_weight)
            a = np.vstack([np.column_stack([np.sum(jp * n, axis=1), n]),
                           w * np.column_stack([jp[:, 0], np.ones(len(p)), np.zeros(len(p))]),
                           w * np.column_stack([jp[:, 1], np.zeros(len(p)), np.ones(len(p))])])
            b = -np.concatenate([np.sum((p - q) * n, axis=1), w * (p - q)[:, 0], w * (p - q)[:, 1]])
            step = np.linalg.lstsq(a, b, rcond=None)[0]
            dr = rotation_2d(step[0])
            r_new, t_new = dr @ r, dr @ (t - c) + c + step[1:]
        done = np.allclose(r_new, r, atol=1e-12) and np.allclose(t_new, t, atol=1e-10)
        r, t = r_new, t_new
        if done and it >= iterations // 2:
            break
    _, dist, _ = pairs()
    return r, t, float(dist.mean()) if len(dist) else 0.0


def dominant_angle(directions: np.ndarray, lengths: np.ndarray) -> float:
    """Length-weighted dominant direction of plan segments, modulo 90 degrees, radians in [0, pi/2).

    directions : (n, 2) unit vectors; lengths : (n,) metres. Walls at right angles vote together
    (angles are multiplied by 4 before averaging on the circle).
    """
    ang = np.arctan2(directions[:, 1], directions[:, 0])
    z = np.sum(np.asarray(lengths) * np.exp(4j * ang))
    return float(np.angle(z) / 4.0) % (math.pi / 2)


def principal_angle(points: np.ndarray) -> float:
    """Direction of the major principal axis of (n, 2) points, radians in [0, pi)."""
    p = np.asarray(points, float)
    c = np.cov((p - p.mean(axis=0)).T)
    w, v = np.linalg.eigh(c)
    major = v[:, int(np.argmax(w))]
    return float(math.atan2(major[1], major[0])) % math.pi


def sample_segments(starts: np.ndarray, ends: np.ndarray, spacing_m: float):
    """Points every ``spacing_m`` (or closer) along each segment, both ends included.

    starts, ends : (n, 2) metres. Returns ``(points (m, 2), segment_index (m,))``.
    """
    pts, idx = [], []
    for i, (a, b) in enumerate(zip(np.asarray(starts, float), np.asarray(ends, float))):
        # The tolerance keeps a moved copy of a segment (length 5.000000001) sampled the same way.
        k = max(2, int(math.ceil(np.linalg.norm(b - a) / spacing_m - 1e-6)) + 1)
        s = np.linspace(0.0, 1.0, k)[:, None]
        pts.append(a + s * (b - a))
        idx.append(np.full(k, i))
    if not pts:
        return np.zeros((0, 2)), np.zeros(0, int)
    return np.vstack(pts), np.concatenate(idx)


# --- polygons --------------------------------------------------------------------------------


def polygon_area(poly: np.ndarray) -> float:
    """Unsigned area of a simple polygon, (n, 2) vertices in metres, m^2."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def polygon_perimeter(poly: np.ndarray) -> float:
    """Length of a closed polygon's outline, metres."""
    return float(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1).sum())


@dataclass(frozen=True)
class Grid:
    """A plan raster: cell (row i, col j) has its centre at ``origin + ((j + 0.5), (i + 0.5)) * cell_m``."""

    origin: tuple[float, float]
    cell_m: float
    rows: int
    cols: int

    @staticmethod
    def covering(lo, hi, cell_m: float, max_cells: int, margin_cells: int = 3) -> "Grid":
        """A grid over the box ``lo``..``hi`` (metres) plus a margin; cells grow past ``max_cells``."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        span = np.maximum(hi - lo, cell_m)
        cell = float(cell_m)
        while (span[0] / cell + 2 * margin_cells + 1) * (span[1] / cell + 2 * margin_cells + 1) > max_cells:
            cell *= 1.25
        cols = int(math.ceil(span[0] / cell)) + 2 * margin_cells + 1
        rows = int(math.ceil(span[1] / cell)) + 2 * margin_cells + 1
        origin = (float(lo[0] - margin_cells * cell), float(lo[1] - margin_cells * cell))
        return Grid(origin, cell, rows, cols)

    def to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """Metres to fractional pixel coordinates ``(col, row)`` of cell centres."""
        return (np.asarray(xy, float) - np.asarray(self.origin)) / self.cell_m - 0.5

    def to_metres(self, colrow: np.ndarray) -> np.ndarray:
        return (np.asarray(colrow, float) + 0.5) * self.cell_m + np.asarray(self.origin)


def rasterize_polygons(polygons: list[np.ndarray], grid: Grid) -> np.ndarray:
    """Cells whose centre lies inside the polygons (even-odd rule), (rows, cols) bool.

    Centre sampling has no bias: the counted area differs from the true one only by the cells
    the outline cuts, with errors of either sign.
    """
    mask = np.zeros((grid.rows, grid.cols + 1), np.int16)  # span starts +1, ends -1
    edges = [(p, np.roll(p, -1, axis=0)) for p in polygons if len(p) >= 3]
    if not edges:
        return np.zeros((grid.rows, grid.cols), bool)
    a = np.vstack([e[0] for e in edges])
    b = np.vstack([e[1] for e in edges])
    ys = grid.origin[1] + (np.arange(grid.rows) + 0.5) * grid.cell_m
    ya, yb = a[:, 1][None, :], b[:, 1][None, :]
    crosses = (ya <= ys[:, None]) != (yb <= ys[:, None])
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a[:, 0][None, :] + (ys[:, None] - ya) * (b[:, 0] - a[:, 0])[None, :] / (yb - ya)
    x = np.where(crosses, x, np.inf)
    x.sort(axis=1)
    n = crosses.sum(axis=1)
    for k in range(0, int(n.max()) if len(n) else 0, 2):
        rows = np.nonzero(n > k + 1)[0]
        if not len(rows):
            break
        c0 = np.ceil((x[rows, k] - grid.origin[0]) / grid.cell_m - 0.5).astype(int)
        c1 = np.ceil((x[rows, k + 1] - grid.origin[0]) / grid.cell_m - 0.5).astype(int)
        c0 = np.clip(c0, 0, grid.cols)
        c1 = np.clip(c1, 0, grid.cols)
        np.add.at(mask, (rows, c0), 1)
        np.add.at(mask, (rows, c1), -1)
    return np.cumsum(mask, axis=1, dtype=np.int16)[:, :grid.cols] > 0


def overlap_cells(polys_a: list[np.ndarray], polys_b: list[np.ndarray], cell_m: float,
                  max_cells: int) -> tuple[int, int, int, float]:
    """Cells inside A, inside B and inside both on one shared grid: ``(n_a, n_b, n_ab, cell_m)``."""
    pts = [p for p in list(polys_a) + list(polys_b) if len(p)]
    if not pts:
        return 0, 0, 0, cell_m
    allp = np.vstack(pts)
    grid = Grid.covering(allp.min(axis=0), allp.max(axis=0), cell_m, max_cells)
    ma = rasterize_polygons(list(polys_a), grid)
    mb = rasterize_polygons(list(polys_b), grid)
    return int(ma.sum()), int(mb.sum()), int((ma & mb).sum()), grid.cell_m


# --- footprint from face lines --------------------------------------------------------------


@dataclass(frozen=True)
class Footprint:
    """The area enclosed by wall face lines: outline polygons in metres (plan frame)."""

    polygons: list = field(default_factory=list)
    """Outline of each enclosed region, (n, 2) metres, counter-clockwise."""
    cell_m: float = 0.01
    """Grid cell actually used for tracing, metres (grows past the memory bound)."""

    @property
    def closed(self) -> bool:
        """True when the face lines enclose some area."""
        return bool(self.polygons)

    @property
    def area_m2(self) -> float:
        return float(sum(polygon_area(p) for p in self.polygons))

    @property
    def perimeter_m(self) -> float:
        return float(sum(polygon_perimeter(p) for p in self.polygons))


def segment_crossing(p0, p1, q0, q1, margin_p: float = 0.0, margin_q: float = 0.0) -> tuple[float, float] | None:
    """Where segments p0-p1 and q0-q1 cross farther than ``margin_p`` / ``margin_q`` (lengths, the
    segments' units) from their own ends: the fractions (t along p, u along q), or None (parallel,
    or meeting at or near an end: a join, not a crossing)."""
    p, r = np.asarray(p0, float), np.asarray(p1, float) - np.asarray(p0, float)
    q, s = np.asarray(q0, float), np.asarray(q1, float) - np.asarray(q0, float)
    den = r[0] * s[1] - r[1] * s[0]
    if abs(den) < 1e-12:
        return None
    t = ((q - p)[0] * s[1] - (q - p)[1] * s[0]) / den
    u = ((q - p)[0] * r[1] - (q - p)[1] * r[0]) / den
    ea, eb = margin_p / max(float(np.hypot(*r)), 1e-12), margin_q / max(float(np.hypot(*s)), 1e-12)
    return (float(t), float(u)) if ea < t < 1.0 - ea and eb < u < 1.0 - eb else None


def line_intersection(p, d, q, e, min_sin: float = 1e-12):
    """Where the plan lines p + s d and q + u e meet (unit directions d, e); None when the sine of
    the angle between them is below ``min_sin`` (parallel, or nearly)."""
    den = d[0] * e[1] - d[1] * e[0]
    if abs(den) < min_sin:
        return None
    s = ((q[0] - p[0]) * e[1] - (q[1] - p[1]) * e[0]) / den
    return p + s * d


_SNAP_MIN_SIN = math.sin(math.radians(15.0))
"""Outline edges meeting at less than 15 degrees are not cut at their lines' intersection."""


def snap_outline(poly, starts, ends, extension_m, snap_m, max_angle_deg):
    """An outline (n, 2) with each edge replaced by the face line (``starts``, ``ends``) it runs along
    (within ``snap_m`` and ``max_angle_deg``; lines grown by ``extension_m``); corners become the
    lines' intersections."""
    n = len(poly)
    if n < 3 or not len(starts):
        return poly
    wd = ends - starts
    wl = np.linalg.norm(wd, axis=1)
    wu = wd / wl[:, None]
    cos_tol = math.cos(math.radians(max_angle_deg))
    lines = []  # (point, unit direction, wall index or -1)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-12:
            continue
        u = d / length
        m = 0.5 * (a + b)
        best, best_dist = -1, snap_m
        for w in range(len(starts)):
            if abs(float(u @ wu[w])) < cos_tol:
                continue
            rel = m - starts[w]
            along = float(rel @ wu[w])
            perp = abs(float(rel[0] * wu[w][1] - rel[1] * wu[w][0]))
            if -extension_m - snap_m <= along <= wl[w] + extension_m + snap_m and perp <= best_dist:
                best, best_dist = w, perp
        if best >= 0:
            uw = wu[best] if float(u @ wu[best]) > 0 else -wu[best]
            lines.append((starts[best].copy(), uw, best, a))
        else:
            lines.append((a.copy(), u, -1, a))
    # Consecutive edges on the same wall are one edge.
    merged = []
    for ln in lines:
        if merged and ln[2] >= 0 and merged[-1][2] == ln[2]:
            continue
        merged.append(ln)
    if len(merged) > 1 and merged[0][2] >= 0 and merged[0][2] == merged[-1][2]:
        merged[0] = merged.pop()  # the last group wraps around into the first
    if len(merged) < 3:
        return poly
    out = []
    for k in range(len(merged)):
        p0, d0, _, _ = merged[k - 1]
        p1, d1, _, raw = merged[k]
        x = line_intersection(p0, d0, p1, d1, min_sin=_SNAP_MIN_SIN)
        # A corner that moves far from the traced one is a bad snap; trust the trace there.
        out.append(raw if x is None or np.linalg.norm(x - raw) > 4 * snap_m + extension_m else x)
    return np.array(out)


def footprint(starts, ends, cell_m: float = 0.01, extension_m: float = 0.1,
              max_cells: int = 20_000_000, min_area_m2: float = 0.25,
              snap_angle_deg: float = 10.0) -> Footprint:
    """The area enclosed by wall face lines (see the module docstring).

    starts, ends : (n, 2) float, metres, plan frame; each face line is extended by ``extension_m``
    at both ends so gaps at corners up to that size close. ``cell_m``: tracing grid cell (grows
    when the grid would pass ``max_cells``, bounding memory). Enclosed regions under
    ``min_area_m2`` (slivers where extended lines cross) are dropped.
    """
    import cv2

    starts = np.asarray(starts, float).reshape(-1, 2)
    ends = np.asarray(ends, float).reshape(-1, 2)
    if not len(starts):
        return Footprint([], cell_m)
    d = ends - starts
    u = d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
    a = starts - extension_m * u
    b = ends + extension_m * u
    allp = np.vstack([a, b])
    grid = Grid.covering(allp.min(axis=0), allp.max(axis=0), cell_m, max_cells)
    img = np.zeros((grid.rows, grid.cols), np.uint8)
    shift = 4
    pa = np.round(grid.to_pixel(a) * (1 << shift)).astype(np.int64)
    pb = np.round(grid.to_pixel(b) * (1 << shift)).astype(np.int64)
    for p, q in zip(pa, pb):
        # 8-connected lines cannot be crossed by the 4-connected flood fill below.
        cv2.line(img, (int(p[0]), int(p[1])), (int(q[0]), int(q[1])), 1, 1, cv2.LINE_8, shift)
    flood = np.zeros((grid.rows + 2, grid.cols + 2), np.uint8)
    cv2.floodFill(img, flood, (0, 0), 2, flags=4)
    enclosed = img == 0
    # The line cells next to the enclosed ones belong to it (the face line is the outline);
    # dangling overshoots touch no enclosed cell and stay out.
    grown = cv2.dilate(enclosed.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    region = (enclosed | (grown & (img == 1))).astype(np.uint8)
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    snap_m = max(0.03, 3.0 * grid.cell_m)
    polys = []
    for c in contours:
        if len(c) < 4:
            continue
        simple = cv2.approxPolyDP(c, 1.5, True).reshape(-1, 2)
        poly = grid.to_metres(simple.astype(float))
        if polygon_area(poly) < min_area_m2:
            continue
        poly = snap_outline(poly, starts, ends, extension_m, snap_m, snap_angle_deg)
        x, y = poly[:, 0], poly[:, 1]
        if float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 0:
            poly = poly[::-1]
        polys.append(poly)
    return Footprint(polys, grid.cell_m)
