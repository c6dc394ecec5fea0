"""Where one label meets another in a mask: the contact pixels and their straight runs.

A *contact* is a pair of neighbouring pixels, one of label ``upper`` directly above one of label
``lower``, "above" meaning along the image's up direction at that pixel (world z projected, so a
rolled camera works). The walls stage reads the walls' foot and head this way
(``walls.boundaries``), the orient stage the ground under them (``orient.ground``).
"""

from __future__ import annotations

import numpy as np

from .camera import View, pixel_rays


def image_up(view: View, pixels: np.ndarray) -> np.ndarray:
    """(n, 2) unit image direction of world +z at each pixel (n, 2) (camera pixels, centres at +0.5)."""
    k = view.intrinsics
    c = view.pose.R @ np.array([0.0, 0.0, 1.0])  # world up in the camera frame
    xn, yn = (pixels[:, 0] - k.cx) / k.fx, (pixels[:, 1] - k.cy) / k.fy
    d = np.stack([k.fx * (c[0] - xn * c[2]), k.fy * (c[1] - yn * c[2])], axis=1)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)


class LabelEdges:
    """Every pair of neighbouring pixels of a mask whose labels differ, found once per mask.

    A mask of 12 MP has a few tens of thousands of such pairs; the contacts of each pair of labels
    (``contact_pixels``) are picked from them, instead of comparing the whole image again for each
    pair of labels and each direction (which took 0.4 s per kind and view at 12 MP).
    ``pairs[axis]``: (rows, cols, label_a, label_b) of the pairs (v, u)-(v + 1, u) for axis 0 and
    (v, u)-(v, u + 1) for axis 1, in row-major order.
    """

    def __init__(self, mask: np.ndarray):
        self.mask = mask
        self.pairs = []
        for axis in (0, 1):
            a = mask[:-1, :] if axis == 0 else mask[:, :-1]
            b = mask[1:, :] if axis == 0 else mask[:, 1:]
            rows, cols = _differ(a, b)
            rb, cb = (rows + 1, cols) if axis == 0 else (rows, cols + 1)
            self.pairs.append((rows, cols, mask[rows, cols], mask[rb, cb]))

    def clear(self, rows: np.ndarray, cols: np.ndarray, upper: int, lower: int, r: int) -> np.ndarray:
        """Whether each pixel (rows, cols) has no pixel of a third label (neither ``upper`` nor
        ``lower``) within the (2r + 1)-pixel box around it, and lies at least ``r`` pixels inside the
        image (the border may hide what lies beyond it)."""
        h, w = self.mask.shape
        if r <= 0:
            m = self.mask[rows, cols]
            return (m == upper) | (m == lower)
        ok = (rows >= r) & (rows < h - r) & (cols >= r) & (cols < w - r)
        rr, cc = rows[ok], cols[ok]
        inner = np.ones(len(rr), bool)
        for dv in range(-r, r + 1):
            for du in range(-r, r + 1):
                m = self.mask[rr + dv, cc + du]
                inner &= (m == upper) | (m == lower)
        ok[ok] = inner
        return ok


def _differ(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices where two same-shape label images differ, in row-major order (as
    ``np.nonzero``; OpenCV's compare and findNonZero are 15 times faster on a 12 MP mask)."""
    import cv2

    if a.dtype in (np.uint8, np.uint16, np.int16, np.int32) and a.size:
        found = cv2.findNonZero(cv2.compare(a, b, cv2.CMP_NE))
        if found is None:
            return np.zeros(0, np.intp), np.zeros(0, np.intp)
        found = found.reshape(-1, 2).astype(np.intp)
        return found[:, 1], found[:, 0]
    return np.nonzero(a != b)


def close_seams(mask: np.ndarray, width_px: float, gap: int, pairs) -> tuple[np.ndarray, np.ndarray]:
    """``mask`` (h, w) with its thin seams closed, and each closed pixel's seam width, pixels (h, w;
    0 elsewhere). The input is left as it is.

    A seam is a band of label ``gap`` no wider than ``width_px`` between a region of one label of a
    pair in ``pairs`` and one of the other: a pixel of it whose distances to the two add up to at
    most ``width_px + 1``. Each such pixel takes the label of the nearer (the pair's first at a tie),
    so the contact lies in the seam's middle, whatever way its edge runs in the image.

    Masks from separate detectors rarely tile the image: a few pixels that neither the wall's mask nor
    the ceiling's claims lie between them, and then no pixel of the one touches the other. A plain
    room's few views of its ceiling lost every wall-ceiling contact this way under mask noise 0.2, and
    its walls' tops fell back to the highest wall pixels seen (up to 0.30 m short)."""
    import cv2

    out, width = mask.copy(), np.zeros(mask.shape, np.uint8)
    is_gap = mask == gap
    if width_px <= 0 or not is_gap.any():
        return out, width
    for a, b in pairs:
        in_a, in_b = mask == a, mask == b
        if not (in_a.any() and in_b.any()):
            continue
        # Distance of every pixel to the nearest pixel of a (of b), pixels.
        da = cv2.distanceTransform((~in_a).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        db = cv2.distanceTransform((~in_b).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        span = da + db - 1.0
        seam = is_gap & (width == 0) & (span <= width_px + 1e-3)
        out[seam] = np.where(da[seam] <= db[seam], a, b)
        width[seam] = np.clip(np.rint(span[seam]), 1, 255)
    return out, width


def contact_pixels(mask: np.ndarray, view: View, upper: int | None, lower: int, clear_px: int,
                   max_tilt_deg: float, looking: int = 0,
                   edges: LabelEdges | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The contacts of label ``upper`` above label ``lower``: pixel points (n, 2) on the edge between
    the two pixels, and a (h, w) bool image marking the lower pixel of each (for the runs).
    ``clear_px``: no pixel of a third label within this (``boundary_clear_px``); ``max_tilt_deg``: the
    upper pixel lies within this of the image's up direction (``boundary_max_tilt_deg``).
    ``looking`` -1 (or 1): only contacts whose ray from the camera goes down (up) in the world.
    ``edges``: the mask's ``LabelEdges``, when several pairs of labels are read from one mask.

    ``upper`` None: ``lower`` pixels on the image's top row whose up direction leaves the image (the
    highest wall seen there; no clearance rule)."""
    h, w = mask.shape
    marks = np.zeros((h, w), bool)
    if upper is None:
        cols = np.nonzero(mask[0] == lower)[0]
        pts = np.stack([cols + 0.5, np.zeros(len(cols))], axis=1)
        keep = image_up(view, pts)[:, 1] < -np.cos(np.radians(max_tilt_deg))
        marks[0, cols[keep]] = True
        return pts[keep], marks
    edges = edges if edges is not None else LabelEdges(mask)
    r = int(clear_px)
    cos_tilt = np.cos(np.radians(max_tilt_deg))
    out, lows = [], []
    # Vertical neighbours (v, v + 1) and horizontal ones (u, u + 1); ``towards`` is the image step from
    # the lower-label pixel to the upper-label one.
    for axis in (0, 1):
        all_rows, all_cols, la, lb = edges.pairs[axis]
        for first_upper in (True, False):
            hit = ((la == upper) & (lb == lower)) if first_upper else ((la == lower) & (lb == upper))
            rows, cols = all_rows[hit], all_cols[hit]
            rb, cb = (rows + 1, cols) if axis == 0 else (rows, cols + 1)
            keep = edges.clear(rows, cols, upper, lower, r) & edges.clear(rb, cb, upper, lower, r)
            rows, cols = rows[keep], cols[keep]
            if not len(rows):
                continue
            if axis == 0:
                pts = np.stack([cols + 0.5, rows + 1.0], axis=1)
                towards = np.array([0.0, -1.0 if first_upper else 1.0])
                low = (rows + (1 if first_upper else 0), cols)
            else:
                pts = np.stack([cols + 1.0, rows + 0.5], axis=1)
                towards = np.array([-1.0 if first_upper else 1.0, 0.0])
                low = (rows, cols + (1 if first_upper else 0))
            ok = image_up(view, pts) @ towards >= cos_tilt
            if looking:
                ok &= pixel_rays(view.intrinsics, view.pose, pts)[1][:, 2] * looking > 0
            out.append(pts[ok])
            lows.append((low[0][ok], low[1][ok]))
    if not out:
        return np.zeros((0, 2)), marks
    for rr, cc in lows:
        marks[rr, cc] = True
    return np.concatenate(out), marks


def runs(pixels: np.ndarray, marks: np.ndarray, view: View, split_px: float) -> list[np.ndarray]:
    """Index arrays into ``pixels``, one per straight piece: connected runs of marked pixels, ordered
    across the image's up direction, split at their kinks (Douglas-Peucker, ``split_px``)."""
    import cv2

    if not len(pixels):
        return []
    # The whole image is labelled, not the box around the marks: cv2 numbers the runs in an order that
    # a box with another origin changes (its 2 x 2 blocks and stripes move), and the runs' order
    # reaches the walls (a 640 x 480 room's walls moved when it did).
    _, comp = cv2.connectedComponents(marks.astype(np.uint8), connectivity=8)
    # Each contact's lower pixel lies within half a pixel of it, below; its label names its run.
    up = image_up(view, pixels)
    low = np.floor(pixels - 0.5 * up).astype(int)
    low[:, 0] = np.clip(low[:, 0], 0, marks.shape[1] - 1)
    low[:, 1] = np.clip(low[:, 1], 0, marks.shape[0] - 1)
    labels = comp[low[:, 1], low[:, 0]]
    pieces = []
    for lab in np.unique(labels):
        idx = np.nonzero(labels == lab)[0]
        across = np.array([-up[idx, 1].mean(), up[idx, 0].mean()])  # perpendicular to up, in the image
        idx = idx[np.argsort(pixels[idx] @ across, kind="stable")]
        pieces += _split(pixels, idx, split_px)
    return pieces


def _split(pixels: np.ndarray, idx: np.ndarray, tol: float) -> list[np.ndarray]:
    """Douglas-Peucker on the ordered points ``pixels[idx]``: pieces whose points lie within ``tol`` of
    their chord (iterative, so a long run cannot exhaust the stack)."""
    out, todo = [], [idx]
    while todo:
        cur = todo.pop()
        if len(cur) < 3:
            out.append(cur)
            continue
        p, q = pixels[cur[0]], pixels[cur[-1]]
        d = q - p
        length = float(np.hypot(*d))
        pts = pixels[cur] - p
        dist = np.abs(pts[:, 0] * d[1] - pts[:, 1] * d[0]) / length if length > 0 else np.hypot(pts[:, 0], pts[:, 1])
        k = int(np.argmax(dist))
        if dist[k] <= tol or k in (0, len(cur) - 1):
            out.append(cur)
        else:
            todo += [cur[k:], cur[:k + 1]]
    return sorted(out, key=lambda a: int(a[0]))
