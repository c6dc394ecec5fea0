"""The label map of one image from its per-box masks, and the paper's colour-coded view of it.

Precedence (the paper's hierarchical rule, section 3.1.2): walls are painted first, windows and
doors on top, so an opening embedded in a wall keeps its label where the wall's mask covers it too.
Within one rank (walls among walls; windows and doors among each other) the more confident
detection is painted last and wins.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..labels import BACKGROUND, DOOR, PALETTES, WALL, WINDOW

#: Painting rank per class: higher ranks are painted later and win overlaps.
RANK = {WALL: 0, WINDOW: 1, DOOR: 1}


def paint_labels(shape, instances) -> np.ndarray:
    """``instances``: iterable of (class_id, (h, w) bool mask, confidence) -> (h, w) uint8 class ids.

    Pixels of no mask are ``BACKGROUND`` (0).
    """
    h, w = shape[:2]
    label_map = np.full((h, w), BACKGROUND, dtype=np.uint8)
    ordered = sorted(instances, key=lambda inst: (RANK.get(inst[0], 0), inst[2]))
    for class_id, mask, _ in ordered:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (h, w):
            raise ValueError(f"mask of shape {mask.shape} for a label map of shape {(h, w)}")
        label_map[mask] = class_id
    return label_map


def colour_labels(label_map: np.ndarray, palette="paper-exterior") -> np.ndarray:
    """(h, w) class ids -> (h, w, 3) uint8 RGB in one of ``labels.PALETTES`` (others black)."""
    if isinstance(palette, str):
        if palette not in PALETTES:
            raise InputError(f"unknown palette {palette!r} (one of {', '.join(PALETTES)})")
        palette = PALETTES[palette]
    rgb = np.zeros((*label_map.shape, 3), dtype=np.uint8)
    for class_id, colour in palette.items():
        rgb[label_map == class_id] = colour
    return rgb


__all__ = ["RANK", "paint_labels", "colour_labels", "WALL", "WINDOW", "DOOR"]
