"""Semantic classes and the colour palettes that encode them in label images.

Canonical masks in the workspace are single-channel PNGs of class ids (``ids`` below). Users may
also hand in the paper's colour-coded images (section 3.1.2); those are matched to the nearest
palette colour within a tolerance, because JPEG and resampling shift colours.
"""

from __future__ import annotations

BACKGROUND, WALL, WINDOW, DOOR, FLOOR, CEILING = 0, 1, 2, 3, 4, 5
CLASS_NAMES = {BACKGROUND: "background", WALL: "wall", WINDOW: "window", DOOR: "door",
               FLOOR: "floor", CEILING: "ceiling"}
CLASS_IDS = {name: cid for cid, name in CLASS_NAMES.items()}

#: The paper's palettes (section 3.1.2), RGB 0..255. Pixels of no listed colour are background.
PALETTES = {
    "paper-exterior": {WALL: (220, 250, 50), WINDOW: (0, 255, 0), DOOR: (0, 0, 255)},
    "paper-interior": {WALL: (150, 50, 50), WINDOW: (0, 100, 0), DOOR: (0, 0, 255)},
}
