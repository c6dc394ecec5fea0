"""Door edges read off the label masks: where the run of door pixels ends along lines on the door.

``MaskViews`` holds the masks with the poses in the rotated sfm frame; ``doors_edges`` projects
vertical lines across a door's middle into every view and reads its top (on the wall face) and its
bottom (on the leaf's plane) where the door label ends; ``robust_edge`` makes one height per view
and sets aside the views that disagree (imperfect masks err by whole views).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..artifacts.masks import read_mask, read_masks
from ..geometry.camera import Pose, View, project
from ..geometry.robust import MAD_TO_SIGMA, weighted_median
from ..labels import DOOR
from ..options import OrientOptions
from ..workspace import Workspace
from .doors import MEDIAN_SE_FACTOR, DoorFrame, door_frame


class Edges(NamedTuple):
    """A door's edges read off the masks, rotated sfm frame (z up), sfm units."""

    top: float | None
    """None when too few views show the top edge (``top_at_least`` may still be known)."""
    top_se: float | None
    """Standard error of ``top`` from the spread between views."""
    bottom: float | None
    bottom_se: float | None
    top_pixel: float | None
    """Size of a pixel where the views read the top, sfm units (a mask's bias is counted in pixels)."""
    bottom_pixel: float | None
    face_from: str = "wall points"
    """What the face the top was read on came from (``_DoorLines.face_from``)."""
    top_at_least: float | None = None
    """Where the door pixels of the views that see them run on out of the image leave it (each view's
    median over its lines, then the views' ``door_edge_rank``-th highest; None from fewer views): the
    door's top is at least this. A walk that looks down sees few doors' tops, and their points may not
    reach the top either."""


MASK_CACHE_BYTES = 256 * 2 ** 20
"""Masks kept in memory after their first read, in bytes (first come, kept; the rest are read again
when asked for). Every mask of a 640x480 capture fits; 100 masks of 12 MP took 1.2 GB, the orient
stage's peak and the run's."""


class _MaskCache:
    """Label masks by view name, kept up to ``MASK_CACHE_BYTES`` (shared by ``MaskViews.rotated``)."""

    def __init__(self, ws: Workspace):
        self.ws, self.masks, self.nbytes = ws, {}, 0

    def get(self, name: str) -> np.ndarray | None:
        if name in self.masks:
            return self.masks[name]
        return self._keep(name, read_mask(self.ws, name))

    def each(self, names: list[str]):
        """The masks of ``names`` in order; those not kept decode one ahead (``read_masks``)."""
        # Which are kept is decided before the first read: a mask kept during the loop (a name listed
        # twice) must not shift the decoded stream against the names.
        kept = [name in self.masks for name in names]
        fresh = read_masks(self.ws, ((name, None) for name, k in zip(names, kept) if not k))
        for name, k in zip(names, kept):
            yield self.masks[name] if k else self._keep(name, next(fresh))

    def _keep(self, name: str, mask: np.ndarray | None) -> np.ndarray | None:
        size = 0 if mask is None else int(mask.nbytes)
        if name not in self.masks and self.nbytes + size <= MASK_CACHE_BYTES:
            self.masks[name] = mask
            self.nbytes += size
        return mask


class MaskViews:
    """The label masks with the poses re-expressed in the rotated sfm frame (z up, sfm units)."""

    def __init__(self, ws: Workspace, views: list[View], rot: np.ndarray, _cache: _MaskCache | None = None):
        self.ws = ws
        self.views = [View(v.name, v.intrinsics, Pose(v.pose.R @ rot.T, v.pose.t)) for v in views]
        self._cache = _MaskCache(ws) if _cache is None else _cache

    def rotated(self, views: list[View], rot: np.ndarray) -> "MaskViews":
        """The same masks (those kept read once) with ``views`` (sfm frame) in another rotation."""
        return MaskViews(self.ws, views, rot, self._cache)

    def each(self, views: list[View]):
        """The masks of ``views`` in order, the next decoding while the caller reads this one."""
        return self._cache.each([v.name for v in views])

    def doors_edges(self, doors: list[np.ndarray], walls: np.ndarray, options: OrientOptions,
                    floor_z: float | None = None) -> list["Edges | None"]:
        """Each door's top and bottom edges read off the masks (``Edges``, sfm units), or None.

        Vertical lines across the middle of the door are projected into every view; along each,
        the run of door pixels through the door's middle ends at the door's top and bottom edges.
        The top is read on the wall face (the masks outline the opening there), the bottom on
        the leaf's plane (its points), where leaf meets floor. A run that reaches the image
        border or the end of the line is not an edge; on the face, it says how high the door goes
        at least (``Edges.top_at_least``). ``top`` is None when fewer than ``door_mask_min_edges``
        lines show the top edge; None when, besides, fewer than two views show a lower bound. The
        bottom is None when too few lines show the bottom edge.

        The views are outermost: each mask is read once for every door and line (a 12 MP mask is
        12 MB, too many to keep them all), and once more before that for the doors whose face comes
        from the floor line.

        ``floor_z``: the floor's height (rotated sfm frame). A door with too few wall points beside it
        (a blank wall) has its face from where the masks show that wall meeting the floor beside it
        (``faces_from_floor_line``), read in a first pass over the views that see it."""
        setups = [_DoorLines.of(door, walls, options) if self.views else None for door in doors]
        if floor_z is not None and any(s is not None and s.face_from == "leaf" for s in setups):
            faces = self.faces_from_floor_line(setups, floor_z, options)
            setups = [s if f is None else _DoorLines.of(door, walls, options, face=f)
                      for door, s, f in zip(doors, setups, faces)]
        found: list[dict] = [{} for _ in doors]  # per door: (line, view) -> (top, bottom, at_least) reads
        seen_by = {}  # per view index: (door, line, its pixels, which are inside) whose middle it sees
        for vi, v in enumerate(self.views):
            k = v.intrinsics
            for d, lines in enumerate(setups):
                for li, (line, _) in enumerate(lines.lines if lines is not None else []):
                    uv, depth = project(line, k, v.pose)
                    inside = (depth > 0) & (uv[:, 0] >= 1) & (uv[:, 1] >= 1) & (uv[:, 0] < k.width - 1) & \
                        (uv[:, 1] < k.height - 1)
                    if inside[lines.mid]:
                        seen_by.setdefault(vi, []).append((d, li, uv, inside))
        looking = list(seen_by)
        for vi, mask in zip(looking, self.each([self.views[vi] for vi in looking])):
            seen, k = seen_by[vi], self.views[vi].intrinsics
            if mask is None or mask.shape != (k.height, k.width):
                continue
            for d, li, uv, inside in seen:
                read = _line_edges(mask, uv, inside, setups[d], setups[d].lines[li][1])
                if read is not None:
                    found[d][(li, vi)] = read
        return [None if lines is None else _edges(found[d], self.views, options, lines.face_from)
                for d, lines in enumerate(setups)]


    def faces_from_floor_line(self, setups: list["_DoorLines | None"], floor_z: float,
                              options: OrientOptions) -> list[float | None]:
        """For each door whose face fell back to its leaf (``face_from`` "leaf"), the across-offset of
        its wall's face from the masks, or None: every wall-over-floor contact (``contact_pixels``,
        the ground's clearance and tilt) in the views that see the door's middle, lifted onto the
        floor plane z = ``floor_z``, beside the door along its wall (as the wall points are sought)
        and within ``door_face_search_fraction`` of its rough height of the leaf; their median, when
        there are at least ``door_face_min_points``. The masks outline the opening on the face, so
        reading the top on the leaf, set back behind it, makes a door seen from below too tall (a
        blank-walled room's door by 0.4-0.8 %)."""
        from ..geometry.camera import level_hits
        from ..geometry.contacts import contact_pixels
        from ..labels import FLOOR, WALL

        wanted = [s if s is not None and s.face_from == "leaf" else None for s in setups]
        seen_by: dict[int, list[int]] = {}
        for vi, v in enumerate(self.views):
            k = v.intrinsics
            for d, s in enumerate(wanted):
                if s is None:
                    continue
                uv, depth = project(s.lines[0][0][s.mid][None], k, v.pose)
                if depth[0] > 0 and 0 <= uv[0, 0] < k.width and 0 <= uv[0, 1] < k.height:
                    seen_by.setdefault(vi, []).append(d)
        offsets: list[list[np.ndarray]] = [[] for _ in setups]
        looking = list(seen_by)
        for vi, mask in zip(looking, self.each([self.views[vi] for vi in looking])):
            view = self.views[vi]
            if mask is None or mask.shape != (view.intrinsics.height, view.intrinsics.width):
                continue
            px, _ = contact_pixels(mask, view, WALL, FLOOR, options.ground_clear_px, options.ground_max_tilt_deg,
                                   looking=-1)
            if not len(px):
                continue
            xy, t = level_hits(view.intrinsics, view.pose, px, floor_z)  # rays that go down (looking=-1)
            for d in seen_by[vi]:
                s = wanted[d]
                u, n = s.frame.along_of(xy), s.frame.across_of(xy)
                beside = (np.abs(u) <= 0.5 * (s.frame.u1 - s.frame.u0) + 0.5 * s.rough) & \
                    (np.abs(n - s.leaf) <= options.door_face_search_fraction * s.rough)
                offsets[d].append(n[beside & (t > 0)])
        out: list[float | None] = []
        for found in offsets:
            n = np.concatenate(found) if found else np.zeros(0)
            out.append(float(np.median(n)) if len(n) >= options.door_face_min_points else None)
        return out


def _line_edges(mask: np.ndarray, uv: np.ndarray, inside: np.ndarray, lines: "_DoorLines", plane: float):
    """One view's reads along one line: (top, bottom, at_least), top and bottom each (height, 1 / pixel
    size) or None, at_least the height where a face line's run of door pixels leaves the image (or
    None); None when the line's middle is not on the door or none of the three is read."""
    zs, mid, step = lines.zs, lines.mid, lines.step
    label = np.zeros(len(zs), np.int16) - 1  # -1: outside the image
    label[inside] = mask[uv[inside, 1].astype(int), uv[inside, 0].astype(int)]
    if label[mid] != DOOR:
        return None
    # The run of door labels through the middle; its end is an edge only where the line goes on in
    # the image with another label.
    up = np.nonzero(label[mid:] != DOOR)[0]
    # sfm units per pixel along the line here: a far view's edge is coarser.
    px = float(np.linalg.norm(uv[min(mid + 1, len(zs) - 1)] - uv[mid - 1])) / (2.0 * step)
    top = bottom = at_least = None
    if plane == lines.face:
        if len(up) and label[mid + up[0]] >= 0:
            top = (zs[mid + up[0]] - 0.5 * step, 1.0 / max(px, 1e-12))
        else:  # the run leaves the image (or the line): the door reaches at least its last pixel
            at_least = float(zs[mid + (up[0] if len(up) else len(zs) - mid) - 1])
    down = np.nonzero(label[:mid][::-1] != DOOR)[0]
    if plane == lines.leaf and len(down) and label[mid - 1 - down[0]] >= 0:
        bottom = (zs[mid - 1 - down[0]] + 0.5 * step, 1.0 / max(px, 1e-12))
    return None if top is None and bottom is None and at_least is None else (top, bottom, at_least)


class _DoorLines(NamedTuple):
    """The vertical lines across one door that the views are read along (rotated sfm frame)."""

    lines: list[tuple[np.ndarray, float]]
    """(points along the line (len(zs), 3), the across-offset of its plane: ``face`` or ``leaf``)."""
    zs: np.ndarray
    mid: int
    step: float
    face: float
    leaf: float
    face_from: str
    """"wall points" (beside the door), "floor line" (given: ``faces_from_floor_line``) or "leaf"."""
    frame: DoorFrame
    rough: float

    @staticmethod
    def of(door: np.ndarray, walls: np.ndarray, options: OrientOptions,
           face: float | None = None) -> "_DoorLines | None":
        """``face``: the wall face's across-offset when known otherwise; else from the wall points
        beside the door, or the leaf's plane when they are too few."""
        z = door[:, 2]
        lo, hi = np.percentile(z, [options.door_rough_trim_pct, 100.0 - options.door_rough_trim_pct])
        rough = hi - lo
        if rough <= 0:
            return None
        frame = door_frame(door, walls, rough, options)
        centre, along, across, u0, u1 = frame.centre, frame.along, frame.across, frame.u0, frame.u1
        wu, wn = frame.along_of(walls), frame.across_of(walls)
        beside = (np.abs(wu) <= 0.5 * (u1 - u0) + 0.5 * rough) & \
            (np.abs(wn) <= options.door_face_search_fraction * rough)
        leaf = float(np.median(frame.across_of(door)))
        if face is not None:
            face_from = "floor line"
        elif beside.sum() >= options.door_face_min_points:
            face, face_from = float(np.median(wn[beside])), "wall points"
        else:
            face, face_from = leaf, "leaf"
        step = rough / options.door_mask_line_steps
        zs = np.arange(lo - 0.5 * rough, hi + 0.5 * rough, step)
        mid = int(np.argmin(np.abs(zs - 0.5 * (lo + hi))))
        # The top is read on the wall face, the bottom on the leaf's own plane (its points): a leaf
        # set back into the wall leaves floor between the face and the leaf, which a view from
        # above sees through the face-plane line's foot, so there the run of door pixels ends high.
        inset = options.door_mask_line_inset * (u1 - u0)
        lines = []
        for uc in np.linspace(u0 + inset, u1 - inset, options.door_mask_lines):
            for plane in dict.fromkeys((face, leaf)):
                xy = centre + along * uc + across * plane
                lines.append((np.column_stack([np.full(len(zs), xy[0]), np.full(len(zs), xy[1]), zs]), plane))
        return _DoorLines(lines, zs, mid, step, face, leaf, face_from, frame, float(rough))


def _edges(found: dict, views: list[View], options: OrientOptions, face_from: str = "wall points") -> "Edges | None":
    """``Edges`` from the reads of one door, in the order line by line, then view by view."""
    tops, bottoms, least = {}, {}, {}  # view name -> that view's edge heights along the lines
    for li, vi in sorted(found):
        top, bottom, at_least = found[(li, vi)]
        if top is not None:
            tops.setdefault(views[vi].name, []).append(top)
        if bottom is not None:
            bottoms.setdefault(views[vi].name, []).append(bottom)
        if at_least is not None:
            least.setdefault(views[vi].name, []).append(at_least)
    # Each view's median over its lines; the views' ``door_edge_rank``-th highest, so that one view's
    # false blob touching the border cannot raise it.
    per_view = sorted(float(np.median(v)) for v in least.values())
    rank = max(options.door_edge_rank, 2)
    reach = per_view[-rank] if len(per_view) >= rank else None
    top = robust_edge(tops, options)
    if top is None:
        return None if reach is None else Edges(None, None, None, None, None, None, face_from, reach)
    bottom = robust_edge(bottoms, options)
    if bottom is None:
        return Edges(top[0], top[1], None, None, _pixel(tops), None, face_from, reach)
    return Edges(top[0], top[1], bottom[0], bottom[1], _pixel(tops), _pixel(bottoms), face_from, reach)


def _pixel(per_view: dict) -> float:
    """The median size of a pixel (sfm units) where the views read an edge."""
    return float(np.median([s for v in per_view.values() for _, s in v]))


def robust_edge(per_view: dict, options: OrientOptions) -> tuple[float, float] | None:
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
    mad = max(MAD_TO_SIGMA * float(np.median(np.abs(r))), options.door_mask_min_spread_px)
    keep = np.abs(r) <= options.door_mask_outlier_mads * mad
    h, size = h[keep], size[keep]
    w = 1.0 / size ** 2
    edge = weighted_median(h, w)
    r = (h - edge) / size
    sigma_px = float(np.std(r, ddof=1)) if len(h) >= 2 else 0.0
    return edge, MEDIAN_SE_FACTOR * sigma_px / math.sqrt(float(np.sum(w)))
