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


def overlap(a: np.ndarray, b: np.ndarray, margin: float) -> float:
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


def group_rects(rects: list[Rect], min_overlap: float, margin: float) -> list[list[Rect]]:
    """Greedy grouping: the most complete, most agreed-on view of an opening founds its group; others
    join by overlap.

    Agreement is the number of other rectangles that match this one (intersection over union at
    least ``min_overlap``): a component where an imperfect mask joined two openings, or a false
    blob grew one, is the largest but matches few, so it must not found a group and swallow both;
    and one that overlaps two founders joins neither (a group of its own, dropped unless enough views
    see the same).
    """
    boxes = np.array([r.box for r in rects]) if rects else np.zeros((0, 4))
    agree = agreement(boxes, min_overlap)
    rank = {id(r): a for r, a in zip(rects, agree)}
    order = sorted(rects, key=lambda r: (-int(r.valid.sum()), -rank[id(r)], -r.area_px))
    groups: list[list[Rect]] = []
    for r in order:
        joins = [i for i, g in enumerate(groups) if overlap(r.box, g[0].box, margin) >= min_overlap]
        if len(joins) == 1:
            groups[joins[0]].append(r)
        else:
            # Overlapping two openings' founders, it is both of them merged by the mask (a blob over two
            # windows): it measures neither. Joining the first, as it did, made the edges of whichever
            # opening came first in the order change with another seed (3 cm on a noisy facade).
            groups.append([r])
    return groups


def agreement(boxes: np.ndarray, min_iou: float, chunk: int = 1024) -> np.ndarray:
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
