"""The rectangles that views lifted onto one wall, grouped into openings."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # lift imports this module
    from .lift import Rect


def by_wall_and_kind(rects: list[Rect]) -> dict:
    out: dict = {}
    for r in rects:
        out.setdefault((r.wall, r.kind), []).append(r)
    return out


def _intersections(box: np.ndarray, boxes: np.ndarray, margin: float) -> tuple[np.ndarray, float, np.ndarray]:
    """The areas of ``box``'s intersections with each of ``boxes`` ((k, 4) u0, u1, z0, z1), its own
    area and theirs, all grown by ``margin`` first: a sliver seen at a grazing angle may lie just
    outside the other."""
    grow = np.array([-margin, margin, -margin, margin])
    a, f = box + grow, boxes + grow
    iu = np.minimum(a[1], f[:, 1]) - np.maximum(a[0], f[:, 0])
    iz = np.minimum(a[3], f[:, 3]) - np.maximum(a[2], f[:, 2])
    inter = np.where((iu > 0) & (iz > 0), iu * iz, 0.0)
    return inter, (a[1] - a[0]) * (a[3] - a[2]), (f[:, 1] - f[:, 0]) * (f[:, 3] - f[:, 2])


def founder_of(box: np.ndarray, founders: np.ndarray, min_overlap: float, margin: float) -> int | None:
    """Which of the ``founders``' boxes ((k, 4) u0, u1, z0, z1) a rectangle ``box`` joins: among
    those it overlaps by ``min_overlap`` (of the smaller one's area: a partial view lies inside the
    whole one), the one it matches best (intersection over union); None when it overlaps none, or
    when it covers two of them (a mask that bled over the wall between two openings measures
    neither). A rectangle inside a large founder (such a bled mask, when it founded a group first)
    and matching a small one is that small one's: refusing it both, as this did, let one blob seen
    in two views take 5 views from each of the two windows it spans, in one seed's run only."""
    if not len(founders):
        return None
    inter, area_a, area_f = _intersections(box, founders, margin)
    joins = (inter > 0) & (inter >= min_overlap * np.minimum(area_a, area_f))
    if not joins.any() or np.count_nonzero(joins & (inter >= min_overlap * area_f)) >= 2:
        return None
    iou = np.where(joins, inter / (area_a + area_f - inter), -1.0)
    return int(np.argmax(iou))


def group_rects(rects: list[Rect], min_overlap: float, margin: float, min_views: int = 0) -> list[list[Rect]]:
    """The rectangles of one wall and kind grouped into openings (``greedy_groups``); with
    ``min_views``, every rectangle then joins again, now against the founders of the groups seen in
    at least that many views only (``regroup``).

    The greedy pass founds a group for every blob of an imperfect mask as it comes, so whether a
    view's rectangle joined its window hinged on the order: on a facade with noisy masks, a
    shrunken view of one window came after a blob's group was founded in one seed's run (it then
    overlapped two founders and joined neither) and before it in the other, which moved the
    window's edges by 1.2 cm. The groups that pass ``min_views`` are the openings, and they are
    the same in both runs; joining against them alone does not depend on the order.
    """
    groups = greedy_groups(rects, min_overlap, margin)
    return regroup(groups, min_overlap, margin, min_views) if min_views > 0 else groups


def regroup(groups: list[list[Rect]], min_overlap: float, margin: float, min_views: int) -> list[list[Rect]]:
    """Each rectangle of ``groups`` joins again (``founder_of``), now among the founders of the
    groups seen in at least ``min_views`` views that cover no such founder seen in more views;
    the rest are grouped again among themselves (``greedy_groups``; dropped later unless seen enough).

    A founder that covers a better-seen one is a mask that bled over that opening and the wall
    around it, and several views' masks do that alike on a noisy facade; as a founder it took
    views of the window inside it that matched it better, and whether it existed in a seed's run
    hinged on one view (1.1 cm of a window's edges between two seeds)."""
    views = np.array([len({r.view for r in g}) for g in groups])
    seen = [i for i in range(len(groups)) if views[i] >= min_views]
    seen_boxes = np.array([groups[i][0].box for i in seen]).reshape(-1, 4)

    def bled(i):  # it holds min_overlap of a founder's area that more views saw
        inter, _, areas = _intersections(groups[i][0].box, seen_boxes, margin)
        return bool(np.any((views[seen] > views[i]) & (inter > 0) & (inter >= min_overlap * areas)))

    kept = [groups[i][0] for i in seen if not bled(i)]
    founders = {id(f) for f in kept}
    joined: list[list[Rect]] = [[f] for f in kept]
    left: list[Rect] = []
    boxes = np.array([f.box for f in kept]).reshape(-1, 4)
    for r in (r for g in groups for r in g if id(r) not in founders):
        i = founder_of(r.box, boxes, min_overlap, margin)
        if i is None:
            left.append(r)
        else:
            joined[i].append(r)
    return joined + greedy_groups(left, min_overlap, margin)


def greedy_groups(rects: list[Rect], min_overlap: float, margin: float) -> list[list[Rect]]:
    """Greedy grouping: the most complete, most agreed-on view of an opening founds its group; others
    join by overlap.

    Agreement is the number of other rectangles that match this one (intersection over union at
    least ``min_overlap``): a component where an imperfect mask joined two openings, or a false
    blob grew one, is the largest but matches few, so it must not found a group and swallow both;
    the others join by ``founder_of`` (one that covers two founders joins neither: a group of its
    own, dropped unless enough views see the same).
    """
    boxes = np.array([r.box for r in rects]) if rects else np.zeros((0, 4))
    agree = agreement(boxes, min_overlap)
    rank = {id(r): a for r, a in zip(rects, agree)}
    order = sorted(rects, key=lambda r: (-int(r.valid.sum()), -rank[id(r)], -r.area_px))
    groups: list[list[Rect]] = []
    founders = np.empty((len(rects), 4))
    for r in order:
        i = founder_of(r.box, founders[:len(groups)], min_overlap, margin)
        if i is None:
            # Covering two openings' founders, it is both of them merged by the mask (a blob over two
            # windows): it measures neither. Joining the first, as it did, made the edges of whichever
            # opening came first in the order change with another seed (3 cm on a noisy facade).
            founders[len(groups)] = r.box
            groups.append([r])
        else:
            groups[i].append(r)
    return groups


def agreement(boxes: np.ndarray, min_iou: float, chunk: int = 128) -> np.ndarray:
    """Per box (u0, u1, z0, z1): how many other boxes overlap it with IoU >= ``min_iou``.

    Boxes go in chunks of ``chunk`` in the order of their u0, each against only the boxes whose u
    span reaches the chunk's: the rest do not overlap them, and with ``min_iou`` above 0 cannot
    count (a facade wall's 2,000 rectangles were 4 M pairs, most of them windows apart)."""
    n = len(boxes)
    out = np.zeros(n, int)
    area = np.clip(boxes[:, 1] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 2], 0, None)
    if n == 0:
        return out
    order = np.argsort(boxes[:, 0], kind="stable")
    for a in range(0, n, chunk):
        rows = order[a:a + chunk]
        b = boxes[rows]
        if min_iou > 0 and np.isfinite(b[:, :2]).any():
            lo, hi = np.nanmin(b[:, 0]), np.nanmax(b[:, 1])
            cols = np.flatnonzero((boxes[:, 0] < hi) & (boxes[:, 1] > lo))
        else:
            cols = np.arange(n)
        c = boxes[cols]
        iu = np.clip(np.minimum(b[:, None, 1], c[None, :, 1]) - np.maximum(b[:, None, 0], c[None, :, 0]), 0, None)
        iz = np.clip(np.minimum(b[:, None, 3], c[None, :, 3]) - np.maximum(b[:, None, 2], c[None, :, 2]), 0, None)
        inter = iu * iz
        union = area[rows, None] + area[None, cols] - inter
        with np.errstate(invalid="ignore", divide="ignore"):
            iou = np.where(union > 0, inter / union, 0.0)
        out[rows] = np.sum(iou >= min_iou, axis=1) - 1
    return out
