"""The ceiling-height cue: the known floor-to-ceiling height over the distance between the two planes.

In the rotated sfm frame (z up) the floor and the ceiling are horizontal, so each is a level z: the
robust centre of its labelled points' heights (a Tukey-weighted mean started at the median, so chairs
labelled floor or a lamp labelled ceiling do not pull it). Many points make each level precise; what
limits the cue is how flat a real floor and ceiling are (skirting, fixtures, a rug, a sagging slab),
so each level's error is at least ``OrientOptions.ceiling_flatness_m`` (metres at the cue's own scale).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.robust import MAD_TO_SIGMA
from ..labels import CEILING, FLOOR
from ..options import OrientOptions
from .cues import ScaleCue
from .doors import MEDIAN_SE_FACTOR


def level(z: np.ndarray, iterations: int = 20) -> tuple[float, float, int]:
    """Robust level of (n,) heights: the Tukey-weighted mean (width 4.685 scaled MADs, from the
    median), its standard error (that of a median, so clumps of points do not shrink it too far)
    and the points within the final width."""
    centre = float(np.median(z))
    spread = MAD_TO_SIGMA * float(np.median(np.abs(z - centre)))
    if spread <= 0:
        return centre, 0.0, len(z)
    width = 4.685 * spread
    for _ in range(iterations):
        r = (z - centre) / width
        w = np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        new = float(np.sum(w * z) / np.sum(w))
        if abs(new - centre) < 1e-9 * width:
            centre = new
            break
        centre = new
    near = np.abs(z - centre) < width
    sigma = float(np.std(z[near], ddof=1)) if near.sum() >= 2 else spread
    return centre, MEDIAN_SE_FACTOR * sigma / math.sqrt(max(int(near.sum()), 1)), int(near.sum())


def ceiling_cue(pts_r: np.ndarray, labels: np.ndarray, ceiling_height_m: float,
                options: OrientOptions) -> tuple[ScaleCue | None, str]:
    """The cue from ``ceiling_height_m`` (metres), or None and one line saying why it cannot be.

    ``pts_r``: (n, 3) points in the rotated sfm frame (z up), ``labels`` their classes.
    """
    floor, ceiling = pts_r[labels == FLOOR, 2], pts_r[labels == CEILING, 2]
    need = options.ceiling_min_points
    if len(floor) < need or len(ceiling) < need:
        return None, (f"ceiling height: {len(floor)} floor and {len(ceiling)} ceiling points, need {need} of each "
                      "(are the floor and the ceiling labelled in the masks?)")
    z_floor, se_floor, n_floor = level(floor)
    z_ceiling, se_ceiling, n_ceiling = level(ceiling)
    height = z_ceiling - z_floor
    if height <= 0:
        return None, "ceiling height: the ceiling points lie below the floor points"
    factor = ceiling_height_m / height
    flat = options.ceiling_flatness_m / factor  # metres to sfm units at this cue's scale
    var = max(se_floor, flat) ** 2 + max(se_ceiling, flat) ** 2
    detail = {"floor_sfm": round(z_floor, 9), "ceiling_sfm": round(z_ceiling, 9), "height_sfm": round(height, 9),
              "floor_points": n_floor, "ceiling_points": n_ceiling,
              "floor_se_m": round(se_floor * factor, 5), "ceiling_se_m": round(se_ceiling * factor, 5)}
    return ScaleCue("ceiling_height", factor, math.sqrt(var) / height, detail), ""
