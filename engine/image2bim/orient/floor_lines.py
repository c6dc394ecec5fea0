"""The plan axes of a blank-walled room, read off the label masks: where its walls meet the floor.

A room whose walls SfM gives no points (a plain room's 25-57 wall normals, too few to fold) has no
wall direction in its cloud, and the outline of its floor points is only as straight as the floor
the photos happened to cover: two seeds' runs of one room turned 0.7 degrees apart on it, 11 cm at
the room's far side. Every view shows where each wall meets the floor, though: a straight run of
wall-over-floor contacts (``geometry/contacts.py``, as ``ground.py`` reads the feet) whose rays,
met with the floor's level plane, make a line on the floor along that wall. The runs' directions,
folded modulo 90 degrees and weighted by their plan length, give the plan axes, by the same
histogram peak and circular mean as the wall normals (``axes.folded_peak_angle``).

All in the frame the views are given in (z up, sfm units).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.camera import level_hits
from ..geometry.contacts import LabelEdges, contact_pixels, runs
from ..labels import FLOOR, WALL
from ..options import OrientOptions
from .axes import folded_peak_angle
from .door_masks import MaskViews

FEET_PER_RUN = 50
"""Points kept of each run of foot contacts for the room's extent (evenly along it)."""


def floor_lines(masks: MaskViews, floor_z: float, options: OrientOptions) -> tuple[float, np.ndarray] | None:
    """The angle (radians, -pi/4..pi/4) of the walls' foot lines on the floor at height ``floor_z``,
    and their points (m, 3; at most ``FEET_PER_RUN`` of each run); None when fewer than
    ``ground_min_views`` views show one. The points lie along the walls, so the middle of their
    extent is the room's (the floor points' extent is only where the photos saw the floor: it moved
    8 cm between two seeds' runs of one plain room)."""
    angles, weights, feet, shown = [], [], [], 0
    for view, mask in zip(masks.views, masks.each(masks.views)):
        k = view.intrinsics
        if mask is None or mask.shape != (k.height, k.width):
            continue
        pixels, marks = contact_pixels(mask, view, WALL, FLOOR, options.ground_clear_px,
                                       options.ground_max_tilt_deg, looking=-1, edges=LabelEdges(mask))
        found = False
        for idx in runs(pixels, marks, view, options.ground_split_px):
            if len(idx) < options.ground_min_pixels:
                continue
            hits, t = level_hits(k, view.pose, pixels[idx], floor_z)
            ok = np.isfinite(t) & (t > 0)
            if ok.sum() < options.ground_min_pixels:
                continue
            xy = hits[ok]
            centred = xy - xy.mean(axis=0)
            _, s, vt = np.linalg.svd(centred, full_matrices=False)
            if s[0] <= 0:
                continue
            angles.append(math.atan2(vt[0, 1], vt[0, 0]))
            weights.append(float(np.ptp(centred @ vt[0])))
            pick = np.linspace(0, len(xy) - 1, min(FEET_PER_RUN, len(xy))).astype(int)
            feet.append(np.column_stack([xy[pick], np.full(len(pick), floor_z)]))
            found = True
        shown += found
    if shown < options.ground_min_views:
        return None
    return folded_peak_angle(np.array(angles), options, np.array(weights)), np.concatenate(feet)
