"""Up and the plan axes refined on whole planes: the floor's and the ceiling's, and each wall's
(sfm frame, no scale).

The first up (``axes.estimate_up``) averages local normals, each from ``normal_neighbors`` points:
their scatter is degrees, so thousands of them still leave up a few hundredths of a degree off, and
another seed's reconstruction of the same photos lands as far off the other way. Over a 30 m facade
0.05 degrees is 2.6 cm between the foot of one wall and the opposite one's, which is what moved
between two seeds' runs (the repeat bench's facade, seed 104). A plane fitted to all of a wall's or
the floor's points has the whole wall as its lever arm.

In the frame ``rot`` (3, 3) takes the sfm frame to (z the first up, walls along x and y), up is
(a, b, 1) normalised for two small angles a, b:

* the floor and the ceiling (a plane each: the level with the most points, ``robust_plane``) measure
  (a, b) = (n_x, n_y) / n_z, each with the variance a plane fit gives its normal's tilt along each
  of its axes, sigma^2 / (N var_axis);
* a wall's plane (its family's points, by local normal, gathered into planes at peaks of their offset
  along the family's normal) says up is at right angles to its normal m: a m_x + b m_y = -m_z, with
  variance sigma^2 / (N var_height).

They are solved by weighted least squares. The plan axes are refined on the same wall planes
(``refine_yaw``): each plane's normal, folded modulo 90 degrees, weighted by the inverse of the
variance of its direction in plan, sigma^2 / (N var_along); local normals left the axes of two seeds'
runs of that facade 0.03 degrees apart, 1.6 cm at its far end. When the floor and the walls disagree beyond their errors
(a sloping ground outside), the walls alone decide, as levelling does (``ground.levelling``). A
refinement farther than ``OrientOptions.up_planes_max_deg`` from the first up is not taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.plan import rotation_about_z
from ..geometry.robust import MAD_TO_SIGMA
from ..options import OrientOptions
from .axes import fold_quarter
from .cues import chi2_quantile


FLAT_POINTS = 200_000
"""At most about this many of a floor's or ceiling's points are fitted (evenly spaced in the file's
order); their plane's tilt is then known far better than the SfM points' own bending."""


@dataclass(frozen=True)
class Plane:
    """A plane fitted to points: unit ``normal``, ``centre``, the residuals' robust ``sigma``, the
    point ``count``, and the points' variance along the plane's two in-plane ``axes`` (rows)."""

    normal: np.ndarray
    centre: np.ndarray
    sigma: float
    count: int
    axes: np.ndarray
    spread: np.ndarray


def robust_plane(points: np.ndarray, rounds: int = 4, keep_sigmas: float = 3.0) -> Plane | None:
    """The plane through most of ``points`` (n, 3): least squares, then again on the points within
    ``keep_sigmas`` robust sigmas of it, ``rounds`` times. None for fewer than 10 points."""
    keep = np.ones(len(points), bool)
    plane = None
    for _ in range(rounds):
        if keep.sum() < 10:
            return plane
        sel = points[keep]
        centre = sel.mean(axis=0)
        _, s, vt = np.linalg.svd(sel - centre, full_matrices=False)
        r = (points - centre) @ vt[2]
        sigma = max(MAD_TO_SIGMA * float(np.median(np.abs(r[keep]))), 1e-12)
        plane = Plane(vt[2], centre, sigma, int(keep.sum()), vt[:2], s[:2] ** 2 / int(keep.sum()))
        keep = np.abs(r) <= keep_sigmas * sigma
    return plane


def wall_planes(points: np.ndarray, normals_xy: np.ndarray, options: OrientOptions) -> list[Plane]:
    """Planes of the walls among ``points`` (n, 3, frame with walls along x and y), whose local
    normals' plan parts are ``normals_xy`` (n, 2): per family (facing x, facing y), the offsets along
    the family's normal, the planes at their histogram's peaks (200 bins over the family's extent,
    each plane the points within 3 bins), the largest first, while a peak holds
    ``up_planes_min_points``."""
    planes = []
    cos_tol = math.cos(math.radians(options.plan_axis_window_deg))
    for axis in (0, 1):
        fam = points[np.abs(normals_xy[:, axis]) >= cos_tol]
        if len(fam) < options.up_planes_min_points:
            continue
        lo, hi = np.percentile(fam[:, axis], [0.5, 99.5])
        if not hi > lo:
            continue
        for _ in range(options.up_planes_max_per_family):
            if len(fam) < options.up_planes_min_points:
                break
            off = fam[:, axis]
            counts, edges = np.histogram(off, bins=200, range=(lo, hi))  # the same bins each round
            k = int(np.argmax(counts))
            if counts[max(k - 2, 0):k + 3].sum() < options.up_planes_min_points:
                break
            width = edges[1] - edges[0]
            near = np.abs(off - 0.5 * (edges[k] + edges[k + 1])) <= 3.0 * width
            plane = robust_plane(fam[near])
            if plane is None:
                break
            planes.append(plane)
            fam = fam[~near]
    return planes


def refine_up(rot: np.ndarray, wall_pts: np.ndarray, wall_normals: np.ndarray, flat_sets: list[np.ndarray],
              options: OrientOptions) -> tuple[np.ndarray, dict]:
    """Up in the sfm frame refined on whole planes (module docstring), and what it used.

    ``wall_pts`` (n, 3) and their local ``wall_normals`` (n, 3) in the sfm frame (``axes.local_planes``);
    ``flat_sets``: the floor's and the ceiling's points (sfm frame), each one level plane."""
    first = rot.T @ np.array([0.0, 0.0, 1.0])
    rows, rhs, weights, kinds = [], [], [], []
    for pts in flat_sets:
        if len(pts) < options.up_planes_min_points:
            continue
        step = -(-len(pts) // FLAT_POINTS)  # a scan's millions of floor points: every step-th does
        plane = robust_plane(_main_level(pts[::step] @ rot.T))
        if plane is None or abs(plane.normal[2]) < 0.9:
            continue
        n = plane.normal if plane.normal[2] > 0 else -plane.normal
        # The normal's tilt along each in-plane axis has variance sigma^2 / (N var_axis); x and y
        # are near those axes up to the plane's own turn, so the larger of the two bounds both.
        var = plane.sigma ** 2 / (plane.count * float(min(plane.spread)))
        for axis in (0, 1):
            e = np.zeros(2)
            e[axis] = 1.0
            rows.append(e)
            rhs.append(float(n[axis] / n[2]))
            weights.append(1.0 / var)
            kinds.append("flat")
    if len(wall_pts):
        for plane in wall_planes(wall_pts @ rot.T, (wall_normals @ rot.T)[:, :2], options):
            m = plane.normal
            if abs(m[2]) > 0.2:
                continue
            height = float(max(plane.spread[np.argmax(np.abs(plane.axes[:, 2]))], 1e-24))
            rows.append(np.array([m[0], m[1]]))
            rhs.append(float(-m[2]))
            weights.append(1.0 / (plane.sigma ** 2 / (plane.count * height)))
            kinds.append("wall")
    used = {"flat_planes": kinds.count("flat") // 2, "wall_planes": kinds.count("wall")}
    ab = _solve(rows, rhs, weights, kinds)
    if ab is None:
        return first, {**used, "refined_deg": None}
    if any(k == "flat" for k in kinds) and kinds.count("wall") >= 2:
        walls_only = _solve(rows, rhs, weights, kinds, only="wall")
        if walls_only is not None and _disagrees(rows, rhs, weights, kinds, walls_only, options):
            ab, used = walls_only, {**used, "flat_set_aside": True}
    turn = math.degrees(math.atan(math.hypot(*ab)))
    if turn > options.up_planes_max_deg:
        return first, {**used, "refined_deg": None, "not_taken_deg": round(turn, 5)}
    up = rot.T @ np.array([ab[0], ab[1], 1.0])
    return up / np.linalg.norm(up), {**used, "refined_deg": round(turn, 5)}


def _main_level(pts: np.ndarray) -> np.ndarray:
    """The points of the level holding the most of them (heights within a few robust sigmas of the
    median's neighbourhood): a floor seen on two storeys, or a step, is not one plane."""
    z = pts[:, 2]
    med = float(np.median(z))
    mad = MAD_TO_SIGMA * float(np.median(np.abs(z - med)))
    return pts if mad == 0 else pts[np.abs(z - med) <= 3.0 * mad]


def _solve(rows, rhs, weights, kinds, only=None):
    sel = [i for i, k in enumerate(kinds) if only is None or k == only]
    if not sel:
        return None
    A = np.array([rows[i] for i in sel])
    w = np.array([weights[i] for i in sel])
    y = np.array([rhs[i] for i in sel])
    N = (A * w[:, None]).T @ A
    if np.linalg.cond(N) > 1e12:
        return None  # one direction of walls only: it fixes one angle, the floor or nothing the other
    return np.linalg.solve(N, (A * w[:, None]).T @ y)


def _disagrees(rows, rhs, weights, kinds, walls_only, options: OrientOptions) -> bool:
    """Whether the floor's and ceiling's constraints miss the walls' solution by more than their
    errors (chi-square at ``scale_outlier_alpha``) and by more than ``level_max_deg``."""
    flat = [i for i, k in enumerate(kinds) if k == "flat"]
    miss = np.array([float(rows[i] @ walls_only) - rhs[i] for i in flat])
    chi2 = float(np.sum(miss ** 2 * np.array([weights[i] for i in flat])))
    limit = chi2_quantile(1.0 - options.scale_outlier_alpha, len(flat))
    return chi2 > limit and math.degrees(float(np.max(np.abs(miss)))) > options.level_max_deg


def refine_yaw(rot: np.ndarray, wall_pts: np.ndarray, wall_normals: np.ndarray,
               options: OrientOptions) -> tuple[np.ndarray, float | None]:
    """``rot`` (3, 3; sfm frame to z up, walls along x and y) turned about z onto the wall planes'
    directions (module docstring), and the turn, degrees (None: not turned: no wall plane, or a turn
    wider than ``plan_axis_window_deg``, which would not be the same walls)."""
    planes = [p for p in wall_planes(wall_pts @ rot.T, (wall_normals @ rot.T)[:, :2], options)
              if abs(p.normal[2]) <= 0.2]
    if not planes:
        return rot, None
    turns, weights = [], []
    for p in planes:
        turns.append(fold_quarter(math.atan2(p.normal[1], p.normal[0])))
        along = float(p.spread[np.argmin(np.abs(p.axes[:, 2]))])
        weights.append(p.count * along / p.sigma ** 2)
    turn = float(np.average(turns, weights=weights))
    if abs(math.degrees(turn)) > options.plan_axis_window_deg:
        return rot, None
    return rotation_about_z(-turn) @ rot, round(math.degrees(turn), 5)

