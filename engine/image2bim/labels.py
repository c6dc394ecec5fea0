"""Semantic classes and the colour palettes that encode them in label images.

Canonical masks in the workspace are single-channel PNGs of class ids (``ids`` below). Users may
also hand in the paper's colour-coded images (section 3.1.2); those are matched to the nearest
palette colour within a tolerance, because JPEG and resampling shift colours.
"""

from __future__ import annotations

import json
from pathlib import Path

from .errors import InputError

BACKGROUND, WALL, WINDOW, DOOR, FLOOR, CEILING = 0, 1, 2, 3, 4, 5
CLASS_NAMES = {BACKGROUND: "background", WALL: "wall", WINDOW: "window", DOOR: "door",
               FLOOR: "floor", CEILING: "ceiling"}
CLASS_IDS = {name: cid for cid, name in CLASS_NAMES.items()}

#: The paper's palettes (section 3.1.2), RGB 0..255. Pixels of no listed colour are background.
PALETTES = {
    "paper-exterior": {WALL: (220, 250, 50), WINDOW: (0, 255, 0), DOOR: (0, 0, 255)},
    "paper-interior": {WALL: (150, 50, 50), WINDOW: (0, 100, 0), DOOR: (0, 0, 255)},
}


def palette_for(label_format: str) -> dict[int, tuple[int, int, int]] | None:
    """Class id -> RGB for a label format (``--labels``): None for ``ids``, one of ``PALETTES``, or a
    ``PALETTE.json`` path ``{"wall": [r, g, b], ...}`` of class names in ``CLASS_IDS``.

    Raises ``InputError`` naming the file (or the format) when it is not one of these.
    """
    if label_format == "ids":
        return None
    if label_format in PALETTES:
        return dict(PALETTES[label_format])
    path = Path(label_format).expanduser()
    if path.suffix.lower() != ".json":
        raise InputError(f"--labels: {label_format!r} is not ids, {', '.join(PALETTES)} or a PALETTE.json path")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot read palette ({exc})") from exc
    if not isinstance(doc, dict) or not doc:
        raise InputError(f"{path}: a palette is a JSON object of class name -> [r, g, b]")
    palette = {}
    for name, rgb in doc.items():
        if name not in CLASS_IDS:
            raise InputError(f"{path}: unknown class {name!r} (classes: {', '.join(CLASS_IDS)})")
        if (not isinstance(rgb, list) or len(rgb) != 3
                or not all(isinstance(c, int) and 0 <= c <= 255 for c in rgb)):
            raise InputError(f"{path}: colour of {name!r} must be [r, g, b] with integers 0..255, got {rgb!r}")
        palette[CLASS_IDS[name]] = tuple(rgb)
    return palette


def foot_label(label_format: str | None) -> int:
    """The class the masks of ``label_format`` give the floor under a wall's foot: ``FLOOR``, or
    ``BACKGROUND`` for a palette without a floor class (the paper's: there everything but wall,
    window and door is background, the floor too). ``ids``, no format (masks the segment stage made)
    and a palette file that cannot be read any more: ``FLOOR``."""
    if label_format is None or label_format == "ids":
        return FLOOR
    try:
        palette = palette_for(label_format)
    except InputError:
        return FLOOR
    return FLOOR if palette is None or FLOOR in palette else BACKGROUND
