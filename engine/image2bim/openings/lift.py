"""Method "lift": every view's window and door mask components lifted onto a wall face, combined.

``lift_openings`` reads each view's mask, lifts each component of a window or door onto the first
wall its centre ray meets (``lift_component``: a rectangle in wall coordinates, its edges cut by the
image border marked unmeasured), groups the rectangles of one opening (``grouping``), and keeps an
opening seen in enough views and in enough of the views that should show it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..artifacts.alignment import load_world_cloud, load_world_views
from ..artifacts.masks import read_view_masks
from ..errors import StageError
from ..geometry.camera import Intrinsics, pixel_rays
from ..geometry.robust import BIWEIGHT_C, MAD_TO_SIGMA, biweight_location, median
from .boxes import KINDS, box_entry, pooled_depths, raw_recess, rounded
from .grouping import by_wall_and_kind, group_rects
from .wall_face import WallFace, first_wall_hits, views_expecting

STAGE = "openings"
#: A rectangle side is split in this many pieces; an edge is measured when non-border boundary
#: pixels lie on at least half of them.
_EDGE_BINS = 8
#: ``outline_box`` cuts a side into at most this many strips (a pixel's footprint each, fewer on a huge one).
_MAX_STRIPS = 4096


@dataclass
class Rect:
    view: int
    kind: str
    wall: int
    box: np.ndarray
    """u0, u1, z0, z1 in the wall's coordinates, metres."""
    valid: np.ndarray
    """Which of the four edges this view measured (False: cut by the image border)."""
    area_px: int
    footprint: np.ndarray = field(default_factory=lambda: np.ones(2))
    """A pixel's size on the wall along u and z, metres: how finely this view measures the edges."""

    @property
    def area(self) -> float:
        return max(self.box[1] - self.box[0], 0.0) * max(self.box[3] - self.box[2], 0.0)


def lift_openings(ws, walls: list[WallFace], options, progress) -> tuple[list[dict], list[dict]]:
    """The windows and doors of every view's masks, lifted onto ``walls`` and combined across views.

    Returns the openings (``boxes.box_entry`` dicts, with their host wall) and what was dropped, with
    the reason: mask components whose ray meets no wall, openings seen in too few views or in too
    small a share of the views that show their place, or whose centre falls off the wall.
    """
    views = load_world_views(ws)
    cloud = load_world_cloud(ws) if options.lift_depth_from_cloud and ws.cloud.exists() else None
    rects, seen_views, unhosted = _rectangles(ws, walls, views, options, progress)
    progress.update(1.0, None, "combining views")
    seen = [views[i] for i in seen_views]
    found, dropped = [], []
    for (wi, kind), rects_of in by_wall_and_kind(rects).items():
        kept = []
        for group in group_rects(rects_of, options.group_overlap, options.group_margin_m,
                                  options.min_views):
            opening, reason = _opening(walls, wi, kind, group, seen, cloud, options)
            if opening is not None:
                kept.append(opening)
            else:
                dropped.append(reason)
        depths = pooled_depths([(o.depth_points, o.recess) for o in kept], options)
        found += [box_entry(o.kind, walls[o.wall], *o.box, depth, o.confidence, **o.extra)
                  for o, depth in zip(kept, depths)]
    for kind, n in unhosted.items():
        if n:
            dropped.append({"kind": kind, "reason": f"{n} mask component(s) whose ray meets no wall within "
                            "its extent", "center": None, "views": 0})
    return found, dropped


def _rectangles(ws, walls, views, options, progress) -> tuple[list[Rect], list[int], dict]:
    """Every view's window and door components lifted onto the wall their centre ray meets first.

    Returns the rectangles, the indices of the views that have a mask, and per kind the count of
    components whose ray met no wall. A mask that is not single-channel, or not the camera's size,
    is an InputError naming it (``artifacts.masks.read_mask``, through ``read_view_masks``).
    """
    import cv2

    rects: list[Rect] = []
    seen_views = []
    unhosted = {"window": 0, "door": 0}
    for vi, (view, mask) in enumerate(zip(views, read_view_masks(ws, views))):
        progress.update(vi, len(views), view.name)
        k = view.intrinsics
        if mask is None:
            continue
        seen_views.append(vi)
        for cls, kind in KINDS.items():
            binary = cv2.compare(mask, cls, cv2.CMP_EQ)  # 0.6 ms on 12 MP against numpy's 7.5 ms
            # Only the box around the class's pixels is labelled (a 12 MP mask took 57 ms a class);
            # stats and centroids are moved back to the image's pixels, ``comp`` stays the box's.
            x0, y0, w, h = cv2.boundingRect(binary)
            if not w:
                continue
            count, comp, stats, centroids = cv2.connectedComponentsWithStats(binary[y0:y0 + h, x0:x0 + w],
                                                                             connectivity=8)
            stats[:, 0] += x0
            stats[:, 1] += y0
            centroids += (x0, y0)
            big = [ci for ci in range(1, count) if stats[ci, cv2.CC_STAT_AREA] >= options.min_component_px]
            if not big:
                continue
            big = _raster_order(comp, stats, big, (x0, y0))
            # The centroid pixel's ray picks the wall; pixel indices are at +0.5 in camera coordinates.
            o, d = pixel_rays(k, view.pose, centroids[big] + 0.5)
            hosts, _, sides = first_wall_hits(walls, o, d, options.wall_extent_margin_m)
            for ci, wi, side in zip(big, hosts, sides):
                rect = None if wi < 0 else lift_component(walls[wi], int(wi), view, vi, kind, comp, ci,
                                                           stats[ci], options, int(side), (x0, y0))
                if rect is None:
                    unhosted[kind] += 1
                else:
                    rects.append(rect)
    if not seen_views:
        raise StageError(STAGE, f"none of the {len(views)} registered views has a mask in {ws.masks}")
    return rects, seen_views, unhosted


def _raster_order(comp: np.ndarray, stats: np.ndarray, which: list[int], origin: tuple[int, int]) -> list[int]:
    """Components ``which`` ordered by their first pixel in the image's raster order. OpenCV numbers
    components in an order that depends on the box it labels (its 2 x 2 blocks and parallel stripes
    move with the box's origin); the rectangles' order reaches the openings' grouping."""
    import cv2

    def first(ci):
        top, left, width = stats[ci, cv2.CC_STAT_TOP], stats[ci, cv2.CC_STAT_LEFT], stats[ci, cv2.CC_STAT_WIDTH]
        row = comp[top - origin[1], left - origin[0]:left - origin[0] + width]
        return int(top), int(left + np.argmax(row == ci))

    return sorted(which, key=first)


@dataclass
class Found:
    """An opening found on wall ``wall`` before its depth is settled with its wall's others."""
    kind: str
    wall: int
    box: np.ndarray
    confidence: float
    depth_points: int
    """Labelled points of its class inside it, near the face."""
    recess: float | None
    """Their raw recess (``boxes.raw_recess``), metres; None without points."""
    extra: dict
    """The rest of its ``openings.json`` entry (``boxes.box_entry``'s keywords)."""


def _opening(walls, wi, kind, group: list[Rect], seen_views, cloud, options) -> tuple[Found | None, dict | None]:
    """One group of rectangles on wall ``wi`` as an opening, or None and why it is dropped.

    Each edge is the biweight location (``geometry.robust``) of the views that measured it, each
    weighted by how finely it sees the wall there (``_precision``): one
    view more or fewer, or a blob of an imperfect mask that joined the group, barely moves it, where
    a median moved by the gap between two views' edges (2 cm between two seeds' runs of a facade
    with noisy masks). A partial view's cut edge is left out; an edge no view measured is the
    envelope of the partial views, a lower bound. The confidence
    is the share of the views showing its place (``seen_views``, unoccluded) that saw it; its
    depth comes from the labelled cloud's points of its class inside it and its wall's others
    (``boxes.pooled_depths``, once every opening of the wall is found).
    """
    wall = walls[wi]
    support = sorted({r.view for r in group})
    box = np.empty(4)
    edge_se: list[float | None] = [None] * 4
    edges = 0
    for e in range(4):
        measured = [r for r in group if r.valid[e]]
        if measured:
            values, weights = [r.box[e] for r in measured], _precision(measured, e // 2)
            box[e] = biweight_location(values, weights=weights)
            edge_se[e] = _edge_se(values, weights, box[e])
            edges += 1
        else:  # no view saw this edge: the partial views' envelope is a lower bound
            box[e] = min(r.box[e] for r in group) if e in (0, 2) else max(r.box[e] for r in group)
    centre = wall.to_world(0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3]))

    def drop(reason):
        return None, {"kind": kind, "reason": reason, "center": rounded(centre), "views": len(support)}

    if len(support) < options.min_views:
        return drop(f"seen in {len(support)} view(s), min_views is {options.min_views}")
    # Each edge comes from the views that measured it; views that each saw a different part (a partial
    # view and a blob of a noisy mask beside it) can put the left edge right of the right one. Seed
    # 137's apartment under mask noise 0.2 wrote a door 0.04 m wide the other way round, and its
    # bim.json failed the schema: no model at all.
    if box[1] <= box[0] or box[3] <= box[2]:
        return drop(f"its edges cross (width {box[1] - box[0]:.3f} m, height {box[3] - box[2]:.3f} m): "
                    "the views that measured them saw different parts")
    # Lifted onto wall wi's face, the opening is at distance 0 from it; only its extent can fail.
    if not wall.within_extent(np.array([0.5 * (box[0] + box[1])]), np.array([0.5 * (box[2] + box[3])]),
                              options.wall_extent_margin_m)[0]:
        return drop(f"centre outside wall {wall.id}'s extent")
    expected = views_expecting(walls, wi, centre, seen_views, options.wall_extent_margin_m)
    confidence = len(support) / max(expected, len(support))
    if confidence < options.min_view_fraction:
        return drop(f"seen in {len(support)} of the {expected} views that show its place, "
                    f"min_view_fraction is {options.min_view_fraction}")
    points, recess = 0, None
    if cloud is not None:
        cls = {k: c for c, k in KINDS.items()}[kind]
        uzn = wall.to_wall(cloud.points[cloud.labels == cls])
        inside = ((uzn[:, 0] >= box[0]) & (uzn[:, 0] <= box[1]) & (uzn[:, 1] >= box[2])
                  & (uzn[:, 1] <= box[3]) & (uzn[:, 2] >= -options.max_host_distance_m)
                  & (uzn[:, 2] <= options.max_host_distance_m))
        points = int(inside.sum())
        recess = raw_recess(uzn[inside, 2], options) if points else None
    fz = np.array([float(r.footprint[1]) for r in group])
    fz = fz[np.isfinite(fz) & (fz > 0)]
    pixel = round(float(np.median(fz)), 6) if len(fz) else None  # a pixel's height on the wall, metres
    extra = dict(views=len(support), full_views=len({r.view for r in group if r.valid.all()}),
                 edges_measured=edges, pixel_m=pixel,
                 edge_se_m=[None if s is None else rounded(s, 6) for s in edge_se])
    return Found(kind, wi, box, confidence, points, recess, extra), None


def _edge_se(values: list[float], weights: np.ndarray, edge: float) -> float | None:
    """The standard error of ``edge`` (metres on the wall), the weighted location of the views'
    ``values``: the sandwich form sqrt(sum (w r)^2) / sum w of the residuals r, over the views the
    biweight kept (within ``BIWEIGHT_C`` scaled MADs); None from fewer than two views. Noisy masks
    move each view's edge by pixels, and one door measured by a few views then errs by that, which
    the half pixel of ``orient.lifted``'s edge bias does not cover."""
    if len(values) < 2:
        return None
    x, w = np.asarray(values, dtype=float), np.asarray(weights, dtype=float)
    r = x - edge
    scale = MAD_TO_SIGMA * float(np.median(np.abs(x - np.median(x))))
    keep = np.abs(r) < BIWEIGHT_C * scale if scale > 0 else np.ones(len(x), bool)
    keep = keep if keep.any() else np.ones(len(x), bool)
    return float(np.sqrt(np.sum((w[keep] * r[keep]) ** 2)) / np.sum(w[keep]))


def _precision(rects: list[Rect], axis: int) -> np.ndarray:
    """Each view's weight for an edge across ``axis`` (0: u, 1: z): 1 / (f^2 + m^2), with f its
    pixel's size on the wall and m the views' median of it. A far or grazing view's pixel is large on
    the wall, so it reads the edge coarsely (a 31-pixel sliver seen along the facade moved the
    group's edge by 2 cm when it joined); a near view's error is not all pixels (a blob, its pose),
    so it counts at most twice a typical view, not the whole of one close-up."""
    fp = np.array([float(r.footprint[axis]) for r in rects])
    good = np.isfinite(fp) & (fp > 0)
    typical = float(np.median(fp[good])) if good.any() else 1.0
    fp[~good] = typical
    return 1.0 / (fp ** 2 + typical ** 2)


def lift_component(wall: WallFace, wi: int, view, vi, kind, comp, ci, stat, options, side: int = 1,
                   origin: tuple[int, int] = (0, 0)) -> Rect | None:
    """Component ``ci`` of ``comp`` lifted onto ``wall``'s face (``side`` -1: a thick wall's other
    face, seen from behind): a rectangle in the wall's coordinates (u, z), the same from either side.
    ``stat`` is in the image's pixels; ``comp`` labels the box of them whose top-left is ``origin``."""
    import cv2

    k: Intrinsics = view.intrinsics
    x0, y0, w, h = (int(stat[j]) for j in range(4))
    cx, cy = x0 - origin[0], y0 - origin[1]
    roi = (comp[cy:cy + h, cx:cx + w] == ci).astype(np.uint8)
    contours, _ = cv2.findContours(roi, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    px = np.concatenate([c.reshape(-1, 2) for c in contours]) + [x0, y0]
    b = options.border_px
    on_border = (px[:, 0] < b) | (px[:, 1] < b) | (px[:, 0] >= k.width - b) | (px[:, 1] >= k.height - b)
    # Lift the corners of each boundary pixel: the region's edge lies on the pixel squares' outline,
    # half a pixel outside the boundary pixels' centres.
    corners = (px[:, None, :] + np.array([[0, 0], [1, 0], [0, 1], [1, 1]])[None]).reshape(-1, 2).astype(float)
    corner_border = np.repeat(on_border, 4)
    o, d = pixel_rays(k, view.pose, corners)
    t = wall.ray_hits(o, d, side)
    good = np.isfinite(t) & (t > 1e-6)
    if good.sum() < 4:
        return None
    if good.all():
        uz_all = wall.to_wall(o + d * t[:, None])[:, :2]
    else:
        uz_all = np.full((len(corners), 2), np.nan)
        uz_all[good] = wall.to_wall(o[good] + d[good] * t[good, None])[:, :2]
    uz, border = uz_all[good], corner_border[good]
    per_px = uz_all.reshape(-1, 4, 2)
    if good.all():  # the usual case; the NaN-aware reductions below cost 1 ms a component
        lo_px, hi_px = per_px.min(axis=1), per_px.max(axis=1)
        footprint = median(hi_px - lo_px, axis=0)
    else:
        lo_px, hi_px, footprint = _squares_with_misses(per_px)
    box = outline_box(lo_px, hi_px, footprint, lowest_bottom=kind == "door")
    valid = np.ones(4, bool)
    if border.any():
        valid = np.array([edge_measured(uz, border, box, footprint, e) for e in range(4)])
    return Rect(vi, kind, wi, box, valid, int(stat[4]), np.asarray(footprint, float))


def edge_measured(uz: np.ndarray, border: np.ndarray, box: np.ndarray, footprint: np.ndarray, e: int) -> bool:
    """Whether edge ``e`` (0 u0, 1 u1, 2 z0, 3 z1) of a component's ``box`` is its opening's edge, not
    where the image's border cut it: a run of the outline's lifted points ``uz`` (n, 2), those off
    the border (``border`` (n,) False), lies along most of the box's side within two pixels
    (``footprint``) of the edge."""
    axis, other = (0, 1) if e < 2 else (1, 0)
    lo, hi = box[2 * other], box[2 * other + 1]
    if hi - lo < _EDGE_BINS * float(footprint[other]):
        # A side fewer pixels long than the bins cannot show a run along most of it: the ends
        # of a sliver the border cut, 3 pixels high, were measured in one seed's run and not
        # in the other's, as one pixel more or less fell in a bin (2 cm of a window's width).
        return False
    # Within two pixels of the edge found, but within a quarter of the box across it: the whole of
    # a sliver lies within two pixels of its cut side. On either side of it: a door seen aslant,
    # the border cutting it diagonally, had most strips' tops on the cut and its top 0.5 m low, yet
    # counted as measured by the pixels of its real top edge above (seed 151's plain room, noisy
    # masks: it took that door's height, and the scale, 18 % off).
    tol = min(2.0 * float(footprint[axis]), 0.25 * (box[2 * axis + 1] - box[2 * axis]))
    inner = (np.abs(uz[:, axis] - box[e]) <= tol) & ~border
    # A measured edge is a run of non-border pixels along most of the rectangle's side; a cut
    # by the border leaves only the two corners of it at the extreme.
    bins = np.floor((uz[inner, other] - lo) / max(hi - lo, 1e-9) * _EDGE_BINS).astype(int)
    return len(np.unique(np.clip(bins, 0, _EDGE_BINS - 1))) >= 0.5 * _EDGE_BINS


def _squares_with_misses(per_px: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each boundary pixel's least and greatest u and z on the wall ((pixels, 2) each) from its
    corners' (pixels, 4, 2), NaN where rays missed, and a pixel's median footprint along u and z
    (long along u at a grazing view), metres."""
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo_px, hi_px = np.nanmin(per_px, axis=1), np.nanmax(per_px, axis=1)
        return lo_px, hi_px, np.nanmedian(hi_px - lo_px, axis=0)


def outline_box(lo_px: np.ndarray, hi_px: np.ndarray, footprint: np.ndarray, lowest_bottom: bool = False) -> np.ndarray:
    """u0, u1, z0, z1 of a component from its boundary pixels' squares on the wall (``lo_px``,
    ``hi_px``: (pixels, 2) least and greatest u and z of each square; NaN where its rays missed).

    Each edge is the median, over strips one pixel footprint wide across it, of the outline in that
    strip (e.g. u1: in each strip of z, the farthest u of a square). The extreme of all the squares
    is wider than the opening by about a pixel: where an edge runs aslant in the image its pixels
    form a staircase, and the extreme takes the outermost step of it (windows came out 1-6 cm
    too wide and too tall, more on far walls); a bump of an imperfect mask moved it too. Each
    strip's outline straddles the true edge by half a pixel either way, so their median does not.

    ``lowest_bottom`` (a door): z0 is the lowest strip's instead. The floor runs in under a door to
    its leaf, set back behind the face, so the mask's lower edge is the leaf's foot, which lands a few
    centimetres up when lifted onto the face; only the jambs reach down to the face's edge.
    """
    ok = np.isfinite(lo_px).all(axis=1) & np.isfinite(hi_px).all(axis=1)
    lo, hi = lo_px[ok], hi_px[ok]
    if not len(lo):
        return np.full(4, np.nan)
    box = np.empty(4)
    for axis, other in ((0, 1), (1, 0)):
        centre = 0.5 * (lo[:, other] + hi[:, other])
        width = float(footprint[other]) if np.isfinite(footprint[other]) and footprint[other] > 0 else 1.0
        span = float(centre.max() - centre.min())
        strips = np.floor((centre - centre.min()) / max(width, span / _MAX_STRIPS, 1e-12)).astype(np.int64)
        order = np.argsort(strips, kind="stable")
        # Where each strip's run starts in the sorted order (np.r_ with np.diff took 55 us a call).
        ranked = strips[order]
        change = np.empty(len(ranked), bool)
        change[0] = True
        np.not_equal(ranked[1:], ranked[:-1], out=change[1:])
        starts = np.flatnonzero(change)
        lows = np.minimum.reduceat(lo[order, axis], starts)
        box[2 * axis] = float(lows.min() if (axis == 1 and lowest_bottom) else median(lows))
        box[2 * axis + 1] = float(median(np.maximum.reduceat(hi[order, axis], starts)))
    return box
