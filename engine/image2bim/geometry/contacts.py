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


def contact_pixels(mask: np.ndarray, view: View, upper: int | None, lower: int, clear_px: int,
                   max_tilt_deg: float, looking: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The contacts of label ``upper`` above label ``lower``: pixel points (n, 2) on the edge between
    the two pixels, and a (h, w) bool image marking the lower pixel of each (for the runs).
    ``clear_px``: no pixel of a third label within this (``boundary_clear_px``); ``max_tilt_deg``: the
    upper pixel lies within this of the image's up direction (``boundary_max_tilt_deg``).
    ``looking`` -1 (or 1): only contacts whose ray from the camera goes down (up) in the world.

    ``upper`` None: ``lower`` pixels on the image's top row whose up direction leaves the image (the
    highest wall seen there; no clearance rule)."""
    import cv2

    h, w = mask.shape
    marks = np.zeros((h, w), bool)
    if upper is None:
        cols = np.nonzero(mask[0] == lower)[0]
        pts = np.stack([cols + 0.5, np.zeros(len(cols))], axis=1)
        keep = image_up(view, pts)[:, 1] < -np.cos(np.radians(max_tilt_deg))
        marks[0, cols[keep]] = True
        return pts[keep], marks
    other = ((mask != upper) & (mask != lower)).astype(np.uint8)
    r = int(clear_px)
    clear = cv2.dilate(other, np.ones((2 * r + 1, 2 * r + 1), np.uint8)) == 0 if r > 0 else other == 0
    if r > 0:  # the image border may hide what lies beyond it
        clear[:r], clear[-r:], clear[:, :r], clear[:, -r:] = False, False, False, False
    cos_tilt = np.cos(np.radians(max_tilt_deg))
    out, lows = [], []
    # Vertical neighbours (v, v + 1) and horizontal ones (u, u + 1); ``towards`` is the image step from
    # the lower-label pixel to the upper-label one.
    for axis in (0, 1):
        a = mask[:-1, :] if axis == 0 else mask[:, :-1]
        b = mask[1:, :] if axis == 0 else mask[:, 1:]
        ca = clear[:-1, :] if axis == 0 else clear[:, :-1]
        cb = clear[1:, :] if axis == 0 else clear[:, 1:]
        for first_upper in (True, False):
            hit = ((a == upper) & (b == lower)) if first_upper else ((a == lower) & (b == upper))
            rows, cols = np.nonzero(hit & ca & cb)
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
