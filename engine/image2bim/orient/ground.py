"""Where the walls stand, read off the label masks: z = 0 when the cloud has no floor points.

The paper's palettes have no ground or floor class, so an exterior (and a palette interior) has no
floor points, and z = 0 was a low percentile of the wall points' heights: where SfM happened to
find points near the wall's foot. That sits above the true ground (5 to 10 cm on the synthetic
house and facade) and moves with the points (1 cm between two seeds of one facade), and every
opening's height moves with it.

Every view shows the foot of the walls it sees: wall pixels directly above background (or floor)
pixels, read as the walls stage reads its floor contacts (clear of any third label, the ray going
down; ``geometry/contacts.py``). Each straight run of such contacts lies on the visible wall. That
wall's plane comes from the wall points projected just above the run (the front-most of them, so a
wall hidden behind it does not count), fitted as a vertical plane in plan; the run's rays meet it
at the foot's height.

Not every wall-over-background edge is the ground: a bush or a parked car in front of a wall, a
storey set back onto a roof, a box against a room's wall all make one higher up. The ground is the
lowest that many views agree on. Each view's lowest foot is taken, and the ``ground_low_percentile``
of those (the lowest few views may be mis-segmented) is the low; each view's feet within
``ground_band_fraction`` of the walls' height of the low give that view's foot (their median), and
the median of the views' is z = 0. Its standard error comes from the spread of the views.

All in the rotated sfm frame (z up, sfm units: the scale is not known yet).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..geometry.camera import View, pixel_rays, project
from ..geometry.contacts import LabelEdges, contact_pixels, image_up, runs
from ..geometry.robust import MAD_TO_SIGMA
from ..labels import BACKGROUND, FLOOR, WALL
from ..options import OrientOptions
from .door_masks import MaskViews
from .doors import MEDIAN_SE_FACTOR


class Ground(NamedTuple):
    """The walls' foot read off the masks, rotated sfm frame, sfm units."""

    z: float
    se: float
    """Standard error of ``z``: the spread between views, and ``ground_mask_bias_px`` of a pixel's height
    at the feet for an edge every mask draws a little off (a systematic error no number of views removes)."""
    views: int
    """Views whose feet were used."""
    runs: int
    """Straight runs of contacts measured in all the views (near the ground or not)."""
    feet: np.ndarray
    """(m, 3) the foot points of the runs used (up to ``ground_points_per_run`` each): where the
    ground meets the walls, for ``level_of``."""
    feet_views: np.ndarray
    """(m,) the view each foot point was read in (its index among the views that showed feet)."""


def ground_from_masks(masks: MaskViews, walls: np.ndarray, options: OrientOptions) -> Ground | None:
    """The height of the walls' foot (module docstring), or None when fewer than ``ground_min_views``
    views show it."""
    walls = np.asarray(walls, float)
    if len(walls) < options.ground_min_points or not masks.views:
        return None
    if len(walls) > options.max_normal_points:  # a fixed sample bounds the time, as for the normals
        walls = walls[np.random.default_rng(options.seed).choice(len(walls), options.max_normal_points,
                                                                 replace=False)]
    points, shown = [], []  # per view showing feet: its runs' foot points, and the view
    for view, mask in zip(masks.views, masks.each(masks.views)):
        k = view.intrinsics
        if mask is None or mask.shape != (k.height, k.width):
            continue
        hits = view_feet(mask, view, walls, options)
        if hits:
            points.append(hits)
            shown.append(view)
    feet = [[float(np.median(h[:, 2])) for h in hits] for hits in points]  # per view: its runs' feet
    if len(feet) < options.ground_min_views:
        return None
    lo, hi = np.percentile(walls[:, 2], [2.0, 98.0])
    band = options.ground_band_fraction * float(hi - lo)
    found = _lowest_agreed(feet, band, options)
    if found is None:
        return None
    z, near, low = found
    used = [(vi, h) for vi, (zs, hits) in enumerate(zip(feet, points)) for v, h in zip(zs, hits)
            if abs(v - low) <= band]
    spread = MAD_TO_SIGMA * float(np.median(np.abs(near - z)))
    resampled = resampled_sd(feet, band, options)
    pixel = float(np.median([np.median(_pixel_height(h, shown[vi])) for vi, h in used]))
    se = math.hypot(max(MEDIAN_SE_FACTOR * spread / math.sqrt(len(near)), resampled),
                    options.ground_mask_bias_px * pixel)
    per_run = options.ground_points_per_run
    picks = [(vi, h[np.linspace(0, len(h) - 1, min(per_run, len(h))).astype(int)]) for vi, h in used]
    return Ground(z, se, int(len(near)), int(sum(len(f) for f in feet)), np.concatenate([h for _, h in picks]),
                  np.concatenate([np.full(len(h), vi) for vi, h in picks]))


def resampled_sd(feet: list[list[float]], band: float, options: OrientOptions) -> float:
    """The standard deviation of ``_lowest_agreed``'s height over ``ground_bootstrap`` resamplings of
    the views (seeded): which views' feet fall in the lowest band can change with one view."""
    rng = np.random.default_rng(options.seed)
    again = [_lowest_agreed([feet[i] for i in rng.integers(0, len(feet), len(feet))], band, options)
             for _ in range(options.ground_bootstrap)]
    z = np.array([a[0] for a in again if a is not None])
    return float(np.std(z)) if len(z) >= 2 else 0.0


def _lowest_agreed(feet: list[list[float]], band: float, options: OrientOptions):
    """The ground from each view's feet heights: ``(z, the views' heights near it, the first guess)``,
    or None when fewer than ``ground_min_views`` views have feet near the first guess.

    Each view's lowest foot (higher edges in the same view are occluders or set-back walls); their
    ``ground_low_percentile`` is the first guess; each view's feet within ``band`` of it, their median;
    the median of those over the views."""
    lows = np.array([float(np.min(z)) for z in feet])
    low = float(np.percentile(lows, options.ground_low_percentile))
    near = np.array([float(np.median([v for v in z if abs(v - low) <= band] or [np.nan])) for z in feet])
    near = near[np.isfinite(near)]
    if len(near) < options.ground_min_views:
        return None
    return float(np.median(near)), near, low


def _pixel_height(hits: np.ndarray, view: View) -> np.ndarray:
    """(k,) how far up a vertical wall one pixel reaches at each foot point (k, 3) seen in ``view``: a
    ray at range t and elevation e moves by 1/f radians a pixel, its foot by t / (f cos e)."""
    d = hits - view.pose.center
    t = np.linalg.norm(d, axis=1)
    horizontal = np.maximum(np.linalg.norm(d[:, :2], axis=1), 1e-12)
    f = 0.5 * (view.intrinsics.fx + view.intrinsics.fy)
    return t * t / (f * horizontal)


def level_of(feet: np.ndarray, feet_views: np.ndarray, options: OrientOptions) -> np.ndarray | None:
    """The ground's slope under the walls: unit normal (3,) of the plane through the foot points,
    rotated frame; None when they span too little of the plan.

    Flat ground under a building is what a floor is inside: the plane its feet stand on. Walls alone
    set up less well (0.12-0.15 degrees off on the synthetic facade with palette masks, against
    0.01-0.04 with a floor class), and over a 30 m facade 0.1 degree tilts the roof line by 5 cm.
    Each view's mask draws its wall's edge a few pixels off as a whole (grown or shrunk), so each
    view's feet share an offset of their own, and views that see different walls would tilt a plane
    fitted through all of them. The slope is fitted within the views instead: each view's feet less
    their mean over the points kept (views with fewer than 3 feet set aside), ``z' = g . xy'`` by
    least squares with the points
    farther than ``ground_outlier_mads`` scaled MADs set aside, twice. Along a plan direction the
    feet barely span (one facade: a line) the slope stays 0, so the walls decide it.
    """
    _, own, counts = np.unique(feet_views, return_inverse=True, return_counts=True)
    mine = counts[own] >= 3
    xy, z, own = feet[mine, :2], feet[mine, 2], np.unique(own[mine], return_inverse=True)[1]
    if len(z) < options.level_min_points:
        return None
    spread = xy - _view_means(xy, own, np.ones(len(z), bool))[own]
    evals, evecs = np.linalg.eigh(spread.T @ spread / len(z))
    extent = np.sqrt(np.maximum(evals, 0.0))
    if extent[1] <= 0:
        return None
    # Only the directions the feet span: the other slope is unknown, not zero, and left to the walls.
    axes = evecs[:, extent >= options.level_min_span_ratio * extent[1]]
    a = xy @ axes
    keep = np.ones(len(z), bool)
    for _ in range(3):
        # Each view's intercept and the one slope, on the points kept: their means within the views.
        ac, zc = a - _view_means(a, own, keep)[own], z - _view_means(z[:, None], own, keep)[own, 0]
        coef, *_ = np.linalg.lstsq(ac[keep], zc[keep], rcond=None)
        r = np.abs(zc - ac @ coef)
        mad = MAD_TO_SIGMA * float(np.median(r[keep]))
        if mad <= 0:
            break
        keep = r <= options.ground_outlier_mads * mad
    g = axes @ coef
    n = np.array([-g[0], -g[1], 1.0])
    return n / np.linalg.norm(n)


def levelling(ground, options: OrientOptions) -> tuple[np.ndarray | None, float | None]:
    """The up to level the rotated frame on: the plane of ``ground``'s feet (``level_of``), or None
    when there is none or it is more than ``level_max_deg`` from the walls' up (the frame's z); and
    that plane's tilt from the walls' up, degrees (None: no plane)."""
    normal = level_of(ground.feet, ground.feet_views, options)
    if normal is None:
        return None, None
    tilt = math.degrees(math.acos(min(1.0, float(normal[2]))))
    return (normal if tilt <= options.level_max_deg else None), tilt


def _view_means(values: np.ndarray, own: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """(views, k) the mean of ``values`` (n, k) over the kept points of each view (0 where none is kept)."""
    sums = np.zeros((own.max() + 1, values.shape[1]))
    np.add.at(sums, own[keep], values[keep])
    n = np.bincount(own[keep], minlength=own.max() + 1)[:, None]
    return np.divide(sums, n, out=np.zeros_like(sums), where=n > 0)


def view_feet(mask: np.ndarray, view: View, walls: np.ndarray, options: OrientOptions) -> list[np.ndarray]:
    """One view's feet: for each straight run of wall-over-background (or floor) contacts, the points
    (k, 3) where its rays meet the vertical plane of the wall points just above it."""
    uv, depth = project(walls, view.intrinsics, view.pose)
    k = view.intrinsics
    seen = (depth > 0) & (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] < k.height)
    uv, depth, pts = uv[seen], depth[seen], walls[seen]
    band_px = options.ground_band_px_fraction * k.height
    out = []
    edges = LabelEdges(mask)
    for lower in (BACKGROUND, FLOOR):
        pixels, marks = contact_pixels(mask, view, WALL, lower, options.ground_clear_px,
                                       options.ground_max_tilt_deg, looking=-1, edges=edges)
        for idx in runs(pixels, marks, view, options.ground_split_px):
            if len(idx) < options.ground_min_pixels:
                continue
            px = pixels[idx]
            hits = _foot(view, px, uv, depth, pts, band_px, image_up(view, px.mean(axis=0, keepdims=True))[0],
                         options)
            if hits is not None:
                out.append(hits)
    return out


def _foot(view: View, px: np.ndarray, uv: np.ndarray, depth: np.ndarray, pts: np.ndarray, band_px: float,
          up: np.ndarray, options: OrientOptions) -> np.ndarray | None:
    """The points (k, 3) where the rays of one run of contacts ``px`` meet its wall's vertical plane."""
    across = np.array([-up[1], up[0]])
    s_px, s = px @ across, uv @ across
    # Above the run (along the image's up), within its extent; the run is straight but need not be
    # level in the image, so the height is measured above its fitted line, not above its middle.
    a, b = np.polyfit(s_px, px @ up, 1) if np.ptp(s_px) > 0 else (0.0, float(np.mean(px @ up)))
    h = uv @ up - (a * s + b)
    sel = (s >= s_px.min()) & (s <= s_px.max()) & (h > 0) & (h <= band_px)
    if sel.sum() < options.ground_min_points:
        return None
    s, d, p = s[sel], depth[sel], pts[sel]
    # Front-most in each strip along the run: a wall hidden behind the seen one projects there too.
    strips = np.floor((s - s.min()) / options.ground_strip_px).astype(int)
    nearest = np.full(strips.max() + 1, np.inf)
    np.minimum.at(nearest, strips, d)
    front = d <= nearest[strips] * (1.0 + options.ground_depth_tolerance)
    if front.sum() < options.ground_min_points:
        return None
    plane = _vertical_plane(p[front, :2], options)
    if plane is None:
        return None
    n, rho = plane
    o, ray = pixel_rays(view.intrinsics, view.pose, px)
    den = ray[:, :2] @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rho - o[:, :2] @ n) / den
    ok = np.isfinite(t) & (t > 0)
    if ok.sum() < options.ground_min_pixels:
        return None
    return o[ok] + t[ok, None] * ray[ok]


def _vertical_plane(xy: np.ndarray, options: OrientOptions) -> tuple[np.ndarray, float] | None:
    """Plan line (unit normal n, offset rho: n . xy = rho) through points (m, 2), total least squares
    with the points farther than ``ground_outlier_mads`` scaled MADs set aside, twice."""
    keep = np.ones(len(xy), bool)
    n, rho = None, 0.0
    for _ in range(3):
        if keep.sum() < options.ground_min_points:
            return None
        mean = xy[keep].mean(axis=0)
        c = xy[keep] - mean
        evals, evecs = np.linalg.eigh(c.T @ c)
        if evals[1] <= 0:
            return None
        n = evecs[:, 0]
        rho = float(n @ mean)
        r = np.abs(xy @ n - rho)
        mad = MAD_TO_SIGMA * float(np.median(r[keep]))
        if mad <= 0:
            break
        keep = r <= options.ground_outlier_mads * mad
    return n, rho


__all__ = ["Ground", "ground_from_masks", "level_of", "view_feet"]
