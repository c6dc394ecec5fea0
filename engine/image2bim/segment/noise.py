"""Imperfect label masks on purpose, for ``image2bim bench --mask-noise LEVEL``.

Real masks from YOLO-World and SAM are not the truth: boundaries sit a few pixels off, some
openings are not detected in some views, and now and then a patch of wall is taken for a window.
``degrade_masks(mask, level, rng)`` does all three to a true label mask; ``level`` in 0..1 sets how
hard, and 0 returns the mask unchanged:

* missed openings: each window or door instance (8-connected component) is relabelled wall with
  probability ``level`` (0.2: one opening in five is missed in each view, independently per view);
* boundaries: the wall region and every remaining opening instance is eroded or dilated (even
  odds) by a radius drawn uniformly from 0 .. ``round(level * 0.04 * min(h, w))`` pixels (0.2 on a
  640 x 480 image: up to 4 px); an opening grows only into wall and gives back wall where it shrinks;
* false blobs: Poisson(``level * 4``) ellipses per view, each a window or a door at random with
  semi-axes 1.5 % .. 5 % of ``min(h, w)``, painted over wall pixels only.

Classes other than wall, window and door (floor, ceiling) are left as they are. Pure functions:
the input is never modified and the same ``rng`` state gives the same result.
``degrade_mask_folder(src, dst, level, seed)`` does it to a folder of masks (what the bench needs).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..labels import BACKGROUND, DOOR, WALL, WINDOW

#: Largest boundary shift per unit of level, as a share of the image's smaller side.
BOUNDARY_SHARE_PER_LEVEL = 0.04
#: Mean number of false blobs per view per unit of level.
BLOBS_PER_LEVEL = 4.0
#: False blob semi-axes, as shares of the image's smaller side.
BLOB_SIZE_SHARE = (0.015, 0.05)


def _disc(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def opening_instances(mask: np.ndarray):
    """Yield (class_id, (h, w) bool) for each 8-connected window or door component."""
    for class_id in (WINDOW, DOOR):
        n, comp = cv2.connectedComponents((mask == class_id).astype(np.uint8), connectivity=8)
        for k in range(1, n):
            yield class_id, comp == k


def miss_openings(mask: np.ndarray, share: float, rng: np.random.Generator) -> np.ndarray:
    """Each window/door instance becomes wall with probability ``share``."""
    out = mask.copy()
    for _, inst in opening_instances(mask):
        if rng.random() < share:
            out[inst] = WALL
    return out


def jitter_boundaries(mask: np.ndarray, max_radius_px: int, rng: np.random.Generator) -> np.ndarray:
    """Erode or dilate the wall region and each opening instance by 0..max_radius_px pixels."""
    out = mask.copy()
    if max_radius_px <= 0:
        return out
    r = int(rng.integers(0, max_radius_px + 1))
    if r:
        # The wall's outline is that of wall and openings together: shrinking it must not open a
        # background ring around every window.
        solid = np.isin(out, (WALL, WINDOW, DOOR)).astype(np.uint8)
        if rng.random() < 0.5:
            out[(cv2.dilate(solid, _disc(r)) > 0) & (out == BACKGROUND)] = WALL
        else:
            out[(cv2.erode(solid, _disc(r)) == 0) & (out == WALL)] = BACKGROUND
    for class_id, inst in list(opening_instances(out)):
        r = int(rng.integers(0, max_radius_px + 1))
        grow = rng.random() < 0.5
        if r == 0:
            continue
        u8 = inst.astype(np.uint8)
        if grow:
            out[(cv2.dilate(u8, _disc(r)) > 0) & (out == WALL)] = class_id
        else:
            out[inst & (cv2.erode(u8, _disc(r)) == 0)] = WALL
    return out


def add_false_blobs(mask: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Paint ``count`` window or door ellipses onto wall pixels (nothing else is overwritten)."""
    out = mask.copy()
    h, w = mask.shape
    wall_y, wall_x = np.nonzero(mask == WALL)
    if len(wall_y) == 0:
        return out
    side = min(h, w)
    for _ in range(count):
        k = int(rng.integers(len(wall_y)))
        axes = tuple(max(1, int(round(side * rng.uniform(*BLOB_SIZE_SHARE)))) for _ in range(2))
        blob = np.zeros((h, w), np.uint8)
        cv2.ellipse(blob, (int(wall_x[k]), int(wall_y[k])), axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
        out[(blob > 0) & (mask == WALL)] = WINDOW if rng.random() < 0.5 else DOOR
    return out


def degrade_masks(mask: np.ndarray, level: float, rng: np.random.Generator) -> np.ndarray:
    """A true (h, w) uint8 label mask made as imperfect as ``level`` (0..1) says; see the module text."""
    mask = np.asarray(mask)
    if not 0.0 <= level <= 1.0:
        raise ValueError(f"mask noise level must be in 0..1, got {level}")
    if level == 0.0:
        return mask.copy()
    out = miss_openings(mask, level, rng)
    out = jitter_boundaries(out, int(round(level * BOUNDARY_SHARE_PER_LEVEL * min(mask.shape))), rng)
    return add_false_blobs(out, int(rng.poisson(level * BLOBS_PER_LEVEL)), rng)


def degrade_mask_folder(src, dst, level: float, seed: int = 0) -> int:
    """Write a degraded copy of every label PNG of ``src`` into ``dst`` (same names); returns the count.

    Frame ``i`` (sorted by name) uses ``np.random.default_rng([seed, i])``, so one frame's noise
    does not depend on how many frames came before it and a rerun gives the same bytes.
    """
    from pathlib import Path

    from ..atomic import atomic_path
    from ..errors import InputError

    src, dst = Path(src), Path(dst)
    files = sorted(src.glob("*.png"))
    if not files:
        raise InputError(f"{src}: no label masks (*.png) to degrade")
    dst.mkdir(parents=True, exist_ok=True)
    for i, path in enumerate(files):
        mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if mask is None or mask.ndim != 2:
            raise InputError(f"{path}: not a single-channel label-id mask")
        with atomic_path(dst / path.name) as tmp:
            cv2.imwrite(str(tmp), degrade_masks(mask, level, np.random.default_rng([seed, i])))
    return len(files)
