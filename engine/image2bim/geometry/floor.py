"""The floor among points that masks without a floor class call background.

The paper's palettes label wall, window and door only: the floor, the furniture on it and whatever
else is background. ``background_floor`` finds which of those points lie on the floor: the level that
most of them share below the cameras. The orient stage levels and places z = 0 on them, and the walls
stage reads its floor height from them, as from floor-labelled points.
"""

from __future__ import annotations

import numpy as np

#: The floor's band, as a share of the drop from the cameras to the lowest points (1.5 m: 3 cm).
BAND_FRACTION = 0.02


def background_floor(heights: np.ndarray, camera_heights: np.ndarray, min_points: int,
                     band_fraction: float = BAND_FRACTION) -> np.ndarray | None:
    """Which of the background points at ``heights`` (n,) lie on the floor, a bool mask (n,); None when
    fewer than ``min_points`` do or the cameras do not stand above the points.

    ``heights`` and ``camera_heights`` along one up direction, any unit. The points more than a
    quarter of the way down from the cameras' median height to the lowest points (their 0.5th
    percentile) are binned in bands of ``band_fraction`` of that drop; the fullest band and its two
    neighbours give the floor's level (their points' median), and every point within one band of it
    is on the floor. A table or a box is a smaller level; a rug barely one.
    """
    if len(heights) < min_points or not len(camera_heights):
        return None
    top, low = float(np.median(camera_heights)), float(np.percentile(heights, 0.5))
    drop = top - low
    if drop <= 0:
        return None
    band = band_fraction * drop
    below = heights < top - 0.25 * drop
    if below.sum() < min_points:
        return None
    counts, edges = np.histogram(heights[below], np.arange(low, top + band, band))
    k = int(np.argmax(counts))
    level = float(np.median(heights[below & (heights >= edges[k] - band) & (heights <= edges[k + 1] + band)]))
    on = below & (np.abs(heights - level) <= band)
    return on if on.sum() >= min_points else None
