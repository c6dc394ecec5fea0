"""Vertical planes (wall faces) in a point cloud, found the same way on every run.

Points here are ``(n, 3) float, metres, world frame, z up`` (reconstruction units before a scale is
known); a vertical plane is its plan line ``n . xy = rho`` with ``n`` a unit (2,) vector.

Why not one RANSAC: which plane RANSAC reports hinges on which random sample came first. open3d
0.20's ``segment_plane`` is not even repeatable: its iterations share one generator across threads,
so two calls on the same points with the same seed returned different planes, and on a real facade
cloud the walls stage found 5, 7, 9 or 10 walls on one input. So:

1. **sample** (``sequential_planes``): the paper's repeated RANSAC (a coarse band, a fixed number
   of iterations; each hypothesis the local plane of a drawn point, see ``ransac_plane``; planes more than ``max_normal_z`` off vertical are set aside with
   their inliers, so floor points labelled wall do not seed walls), then a fine RANSAC on the
   coarse inliers picks the one face, refitted on the face band of the points left; those points
   leave the pool. numpy's seeded generator, scored on a fixed-size random subset of the pool:
   the same seed gives the same planes on any machine and thread count;
2. **refine** (``refine_line``): a plane's line is refitted by robust (Tukey-weighted) total least
   squares to every point near it until it stops moving. That fixed point depends on the data,
   not on the sample that started it: different seeds that found one face end on the same line;
3. **consensus** (``consensus_planes``): the planes of several runs (seeds) that agree in angle
   and offset are one; a plane is kept only when most runs found it. A plane fitted to leftovers
   (clutter, a roof, stray points) is a different plane in each run and is dropped; a face is
   found by every run;
4. **claim**: each point belongs to the nearest kept plane within the face band, so no plane's
   points depend on the order the planes were found in; planes left with too few points are
   dropped, weakest first, and their points claimed again.

Everything is decided by counts and distances of the refined planes, with ties broken by the
plane's own angle and offset, never by the order of a sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: RANSAC hypotheses are scored on a random subset of at most this many pool points (then the
#: best one's inliers are counted on all of them): the count only ranks hypotheses.
SCORE_POINTS = 1024
#: Refinement stops after this many reweighted refits even if the line still moves.
REFINE_ITERATIONS = 50


@dataclass(frozen=True)
class PlaneSearch:
    """How vertical planes are searched for; lengths in metres (reconstruction units if unscaled)."""

    ransac_distance: float
    """Coarse RANSAC band (paper: 0.3 m)."""
    face_distance: float
    """Band of points that belong to a face; the fine RANSAC and every refit use it."""
    iterations: int
    """RANSAC hypotheses per plane (paper: 1000)."""
    max_planes: int
    """Most RANSAC attempts per run (paper: a predefined maximum)."""
    min_points: int
    """A plane needs this many points; a run stops when fewer are left (paper: 100)."""
    max_normal_z: float
    """|normal z| above this: not a wall plane."""
    neighbours: int
    """Points in each local plane that RANSAC draws as a hypothesis."""
    seed: int
    """Seed of the runs: run k draws from ``numpy.random.default_rng([seed, k])``."""
    runs: int
    """Independent RANSAC runs whose planes are merged by consensus."""
    consensus: float
    """A plane is kept when found by at least this share of the runs (0..1)."""
    same_angle_deg: float
    """Planes of two runs within this angle ..."""
    same_offset: float
    """... and this offset of each other (at their points' middle) are the same plane."""


@dataclass(frozen=True)
class Plane:
    """A vertical plane: plan line ``n . xy = rho`` and the indices of the points it holds."""

    n: np.ndarray
    """(2,) unit plan normal (sign: as refitted, not yet toward the cameras)."""
    rho: float
    indices: np.ndarray
    """Indices into the searched points, ascending."""
    votes: int
    """How many of the runs found this plane."""


def local_planes(points: np.ndarray, neighbours: int) -> tuple[np.ndarray, np.ndarray]:
    """Each point's local plane: the unit normal (n, 3) and the centroid (n, 3) of its
    ``neighbours`` nearest points (itself included). Fewer points than that: all of them."""
    local = LocalPlanes(points, neighbours)
    return local.at(np.arange(len(points)))


class LocalPlanes:
    """The points' ``local_planes``, each computed when RANSAC first draws its point and then kept.

    RANSAC draws a few thousand points of a cloud that may hold millions (a 10 M point scan keeps 2.5 M
    wall voxels), so the planes of the others are never needed: on the facade scan, computing them all
    took 34 s of the walls stage's 70 s. A point's plane is the same whenever it is computed (its
    neighbours come back in the same order), so the results do not depend on which points were drawn
    first.
    """

    def __init__(self, points: np.ndarray, neighbours: int):
        self.points = points
        self.k = min(neighbours, len(points))
        self._tree = None
        self.normals = np.zeros((len(points), 3))
        self.centres = np.zeros((len(points), 3))
        self.residual_ms = np.zeros(len(points))  # mean square distance of the neighbours to the local plane
        self._known = np.zeros(len(points), bool)

    def at(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normals (m, 3) and centroids (m, 3) of the points ``idx`` (m,)."""
        idx = np.asarray(idx, dtype=np.int64)
        todo = np.unique(idx[~self._known[idx]])
        for s in range(0, len(todo), 65536):  # bounds the (m, k, 3) neighbour table
            self._compute(todo[s:s + 65536])
        return self.normals[idx], self.centres[idx]

    def _compute(self, todo: np.ndarray) -> None:
        from scipy.spatial import cKDTree

        if not len(todo):
            return
        if self._tree is None:
            self._tree = cKDTree(self.points)
        _, nbi = self._tree.query(self.points[todo], k=self.k)
        nb = self.points[nbi.reshape(len(todo), self.k)]
        centres = nb.mean(axis=1)
        d = nb - centres[:, None, :]
        vals, vecs = np.linalg.eigh(np.einsum("mki,mkj->mij", d, d))
        self.normals[todo], self.centres[todo] = vecs[:, :, 0], centres
        self.residual_ms[todo] = np.maximum(vals[:, 0], 0.0) / self.k
        self._known[todo] = True


#: ``face_thickness`` measures at most this many points, evenly spaced through the cloud (a median:
#: its sampling error at this size is about 2 %, and the stride does not depend on any seed).
THICKNESS_POINTS = 4096


def face_thickness(points: np.ndarray, neighbours: int, max_normal_z: float,
                   local: LocalPlanes | None = None) -> float:
    """How thick the cloud's vertical faces are: the median over points whose local plane is within
    ``max_normal_z`` of vertical of the RMS distance of their ``neighbours`` nearest points to that
    plane, in the points' units (0.0 with fewer than ``neighbours`` points or no vertical patch).

    It measures the points' depth noise plus any relief smaller than a patch, i.e. the band a face's
    points spread over: about 1-2 cm on a rendered scene's sparse SfM cloud, 10 cm on real photos.
    """
    n = len(points)
    if n < max(3, neighbours):
        return 0.0
    idx = np.unique(np.linspace(0, n - 1, min(n, THICKNESS_POINTS)).astype(np.int64))
    local = local if local is not None else LocalPlanes(points, neighbours)
    normals, _ = local.at(idx)
    vertical = np.abs(normals[:, 2]) <= max_normal_z
    if not vertical.any():
        return 0.0
    return float(np.median(np.sqrt(local.residual_ms[idx][vertical])))


def ransac_plane(points: np.ndarray, distance: float, iterations: int, rng: np.random.Generator,
                 normals, centres=None) -> tuple[np.ndarray, np.ndarray]:
    """The best plane of ``points`` (n, 3): ``(a, b, c, d)`` with unit (a, b, c), and the (n,) bool
    inliers within ``distance``; refitted by least squares on those inliers as open3d does.

    Each hypothesis is the local plane (``normals``, ``centres``: (n, 3), from ``local_planes``; or
    ``normals`` a function of the drawn indices giving both, as ``LocalPlanes.at``) of
    a randomly drawn point rather than a plane through three drawn points: a face holding a share f
    of the points is hit with probability f per draw, not f cubed, so a small wall (a wing's side
    seen at a grazing angle) is found by every run instead of by some. Hypotheses are ranked by
    their inliers among a random subset of ``SCORE_POINTS`` points; the first best one wins.
    """
    n = len(points)
    picks = rng.integers(0, n, size=iterations)
    hyp_n, hyp_c = normals(picks) if centres is None else (normals[picks], centres[picks])
    hyp_d = -np.einsum("ij,ij->i", hyp_n, hyp_c)
    subset = points if n <= SCORE_POINTS else points[np.sort(rng.choice(n, SCORE_POINTS, replace=False))]
    # float32 halves the memory traffic of this (points x hypotheses) table; it only ranks them.
    dist = subset.astype(np.float32) @ hyp_n.T.astype(np.float32)
    dist += hyp_d.astype(np.float32)
    np.abs(dist, out=dist)
    counts = np.count_nonzero(dist <= np.float32(distance), axis=0)
    best = int(np.argmax(counts))
    plane = np.append(hyp_n[best], hyp_d[best])
    inliers = np.abs(points @ plane[:3] + plane[3]) <= distance
    if inliers.sum() >= 3:
        plane = _plane_through(points[inliers], plane[:3])
        inliers = np.abs(points @ plane[:3] + plane[3]) <= distance
    return plane, inliers


def _plane_through(points: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """Least-squares plane (a, b, c, d) through (m, 3) points, normal on the side of ``hint``."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    normal = vt[2] if vt[2] @ hint >= 0 else -vt[2]
    return np.append(normal, -normal @ c)


def fit_line(xy: np.ndarray, n: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """(Weighted) total least squares line ``n . xy = rho`` through (m, 2) points, normal on the side of ``n``."""
    w = np.ones(len(xy)) if weights is None else weights
    c = (w @ xy) / w.sum()
    d = (xy - c) * np.sqrt(w)[:, None]
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    new = vt[1] if vt[1] @ n >= 0 else -vt[1]
    return new, float(new @ c)


def refine_line(xy: np.ndarray, n: np.ndarray, rho: float, band: float,
                iterations: int = REFINE_ITERATIONS) -> tuple[np.ndarray, float, np.ndarray]:
    """Refit ``n . xy = rho`` to the points of (m, 2) ``xy`` near it until it stops moving.

    Iteratively reweighted total least squares with Tukey's biweight of width ``band`` (a point at
    distance d weighs (1 - (d/band)^2)^2, none beyond ``band``): a smooth version of "refit on the
    points within the band", whose fixed point is the densest face near the start and does not
    jump when one point crosses the band's edge. Returns the line and the (m,) bool points within
    ``band`` of it. Fewer than 3 points in the band leave the line as it is.
    """
    for _ in range(iterations):
        r = (xy @ n - rho) / band
        w = np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        if np.count_nonzero(w) < 3:
            break
        new, new_rho = fit_line(xy[w > 0], n, w[w > 0])
        moved = abs(new_rho - rho) + float(np.abs(new - n).max()) * band
        n, rho = new, new_rho
        if moved < 1e-6 * band:
            break
    return n, rho, np.abs(xy @ n - rho) <= band


def sequential_planes(points: np.ndarray, search: PlaneSearch, run: int = 0, progress=None,
                      local: LocalPlanes | None = None) -> tuple[list[tuple[np.ndarray, float]], np.ndarray]:
    """Run ``run`` of the paper's repeated RANSAC on (n, 3) ``points``.

    Returns the vertical faces found, each ``(n (2,), rho)`` refitted on the face band of the pool
    it was found in, and the (n,) bool points set aside as the inliers of non-vertical planes.
    ``progress(fraction, text)`` is called once per attempt when given; ``local``: the points'
    ``LocalPlanes``, shared between runs.
    """
    rng = np.random.default_rng([search.seed, run])
    local = local if local is not None else LocalPlanes(points, search.neighbours)
    remaining = np.arange(len(points))
    faces: list[tuple[np.ndarray, float]] = []
    flat = np.zeros(len(points), bool)
    for attempt in range(search.max_planes):
        if len(remaining) < search.min_points:
            break
        if progress is not None:
            progress(1.0 - len(remaining) / len(points), f"plane {attempt + 1}, {len(remaining)} points left")
        pool = points[remaining]
        plane, inliers = ransac_plane(pool, search.ransac_distance, search.iterations, rng,
                                      lambda picks: local.at(remaining[picks]))
        if inliers.sum() < search.min_points:
            break
        horiz = math.hypot(plane[0], plane[1])
        if abs(plane[2]) > search.max_normal_z or horiz == 0:
            flat[remaining[inliers]] = True
            remaining = remaining[~inliers]
            continue
        # Within the coarse band a plane may straddle two walls meeting at a corner; a fine RANSAC
        # on its inliers picks the one face that holds the most points.
        chosen = remaining[inliers]
        fine, _ = ransac_plane(pool[inliers], search.face_distance, search.iterations, rng,
                               lambda picks: local.at(chosen[picks]))
        if math.hypot(fine[0], fine[1]) > 0 and abs(fine[2]) <= search.max_normal_z:
            plane, horiz = fine, math.hypot(fine[0], fine[1])
        z_mid = float(pool[inliers, 2].mean())
        n0 = plane[:2] / horiz
        rho0 = -(plane[3] + plane[2] * z_mid) / horiz
        n, rho, near = refine_line(pool[:, :2], n0, rho0, search.face_distance, iterations=4)
        if near.sum() < search.min_points:
            remaining = remaining[~inliers]
            continue
        faces.append((n, rho))
        remaining = remaining[~near]
    return faces, flat


def consensus_planes(points: np.ndarray, search: PlaneSearch, progress=None,
                     local: LocalPlanes | None = None) -> tuple[list[Plane], dict]:
    """The vertical planes of (n, 3) ``points`` that most RANSAC runs agree on, each with the points
    it claims (see the module docstring), ordered by their support, most first; and the counts
    ``{"runs", "found", "distinct", "agreed"}`` (faces found over all runs, distinct among them,
    found by enough runs). ``local``: the points' ``LocalPlanes`` when already built.
    """
    runs = search.runs

    def run_progress(k):
        if progress is None:
            return None
        return lambda f, text: progress((k + f) / runs, f"run {k + 1}/{runs}: {text}")

    found, flat_votes = [], np.zeros(len(points), int)
    local = local if local is not None else LocalPlanes(points, search.neighbours)
    for k in range(runs):
        faces, flat = sequential_planes(points, search, k, run_progress(k), local)
        found += [(n, rho, k) for n, rho in faces]
        flat_votes += flat
    # Points most runs set aside as floors or roofs are no wall's points.
    usable = np.nonzero(flat_votes * 2 <= runs)[0]
    xy = points[usable, :2]

    candidates: list[dict] = []
    cos_same = math.cos(math.radians(search.same_angle_deg))
    for n, rho, run in found:
        n, rho, near = refine_line(xy, n, rho, search.face_distance)
        if near.sum() < 3:
            continue
        mid = xy[near].mean(axis=0)
        for c in candidates:
            if abs(c["n"] @ n) >= cos_same and abs(mid @ c["n"] - c["rho"]) <= search.same_offset \
                    and abs(c["mid"] @ n - rho) <= search.same_offset:
                c["runs"].add(run)
                break
        else:
            candidates.append({"n": n if _canonical(n) else -n, "rho": rho if _canonical(n) else -rho,
                               "mid": mid, "runs": {run}, "support": int(near.sum())})
    need = math.ceil(search.consensus * runs - 1e-9)
    kept = [c for c in candidates if len(c["runs"]) >= max(1, need)]
    kept.sort(key=_order_key)
    counts = {"runs": runs, "found": len(found), "distinct": len(candidates), "agreed": len(kept)}
    return _claim(xy, usable, kept, search), counts


def _canonical(n: np.ndarray) -> bool:
    """One of the two signs of a plan normal, so the same line compares equal from either side."""
    return bool(n[0] > 0 or (n[0] == 0 and n[1] > 0))


def _order_key(c: dict):
    """Most support first; equal support by the line's own angle and offset (never by run order)."""
    return (-c["support"], round(math.atan2(c["n"][1], c["n"][0]), 9), round(c["rho"], 9))


def _claim(xy: np.ndarray, usable: np.ndarray, kept: list[dict], search: PlaneSearch) -> list[Plane]:
    """Each point to the nearest plane within the face band; refit; drop planes below min_points."""
    planes = list(kept)
    while planes:
        dist = np.stack([np.abs(xy @ c["n"] - c["rho"]) for c in planes])  # (planes, points)
        owner = np.argmin(dist, axis=0)  # ties: the plane earlier in the order
        owner[dist[owner, np.arange(len(xy))] > search.face_distance] = -1
        counts = np.bincount(owner[owner >= 0], minlength=len(planes))
        weak = [i for i in range(len(planes)) if counts[i] < search.min_points]
        if not weak:
            break
        del planes[max(weak, key=lambda i: (-counts[i], i))]  # the weakest, then claim again
    out = []
    for i, c in enumerate(planes):
        mine = np.nonzero(owner == i)[0]
        n, rho = fit_line(xy[mine], c["n"])
        out.append(Plane(n, rho, usable[mine], len(c["runs"])))
    return out
