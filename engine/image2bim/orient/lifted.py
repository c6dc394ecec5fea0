"""The door-height cue measured on the walls: the doors the openings stage lifted onto their faces.

The orient stage's own door cue (``doors.py``) groups door-labelled points before any wall is
fitted. Through an open doorway a view sees the next room, and its mask calls all of that "door":
on unseen apartments (seeds 41-47) such groups spread metres along and across the walls, and the
cue was off by 1.3 to 25.7 % while it said 3-19 %. The openings stage lifts each view's door
outline onto its wall's face (``openings.lift``), where a doorway is an outline on a plane, not a
cloud: the same doors' heights came within 0.5 % there.

``lifted_door_cue`` takes the doors of ``openings.json`` (metres at the run's scale; a door that
stands on the floor has its foot on its wall's base there, ``openings.boxes.on_floor``), turns their
heights back into sfm units, and is ``door_height_m`` over their median, a door more than
``door_outlier_ratio`` off it set aside (a door seen in part; ``doors.agreeing_doors``). Its error
adds the doors' spread (a median's standard error, ``doors.MEDIAN_SE_FACTOR``), each door's own error (the views' spread at its
top and foot, ``edge_se_m``) and, since it does not average over doors, a mask edge's bias:
``door_mask_bias_px`` of a pixel's height on the wall at the top and at the foot (``pixel_m``, the
median over the views that saw the door).
"""

from __future__ import annotations

import math

import numpy as np

from ..options import OrientOptions
from .cues import ScaleCue
from .doors import MEDIAN_SE_FACTOR, agreeing_doors


def lifted_door_cue(doors: list[dict], metres_per_unit: float, door_height_m: float,
                    options: OrientOptions) -> ScaleCue | None:
    """``door_height_m`` over the median height of ``doors`` (``openings.json`` entries, metres at
    ``metres_per_unit``), or None when no door has both a height and ``pixel_m`` (the size of a pixel on
    its wall). The detail lists every such door as the orient stage's door cue does (``height_sfm``,
    ``height_m`` at this cue's scale, ``used``); a door without ``pixel_m`` is left out of both."""
    # A door without its pixel size (an openings.json from before the lift wrote it) has no edge
    # error: a cue of error 0 would be taken as a given, exact scale.
    usable = [d for d in doors if d.get("height", 0) > 0 and (d.get("pixel_m") or 0) > 0]
    if not usable or not metres_per_unit > 0:
        return None
    h = np.array([float(d["height"]) / metres_per_unit for d in usable])  # sfm units
    pixel = np.array([d["pixel_m"] / metres_per_unit for d in usable])
    keep = agreeing_doors(h, options.door_outlier_ratio)
    med = float(np.median(h[keep]))
    n = int(keep.sum())
    rel2 = 0.0
    if n >= 2:
        rel2 += (MEDIAN_SE_FACTOR * float(np.std(h[keep], ddof=1)) / med) ** 2 / n
    rel2 += (math.sqrt(2.0) * options.door_mask_bias_px * float(np.median(pixel[keep])) / med) ** 2
    # Each door's own reads: the views' spread at its top and foot (``edge_se_m``; an edge one view
    # alone measured errs as one view does), for the median of n doors as for their mean.
    kept = [d for d, k in zip(usable, keep) if k]
    own = [(_height_se(d), d["height"]) for d in kept]
    rel2 += sum((se / height) ** 2 for se, height in own if se is not None) / n ** 2
    factor = door_height_m / med
    detail = {"from": "openings", "doors": [
        {"id": d.get("id"), "height_sfm": round(float(hi), 9), "height_m": round(float(hi) * factor, 4),
         "pixel_sfm": round(float(p), 9), "used": bool(k)} for d, hi, p, k in zip(usable, h, pixel, keep)]}
    return ScaleCue("door_height", factor, math.sqrt(rel2), detail)


def _height_se(door: dict) -> float | None:
    """A lifted door's height error from its top and bottom edges' (``openings.json`` ``edge_se_m``,
    metres at the run's scale), or None when no edge has one.

    An edge that one view alone measured has no spread of its own (``edge_se_m`` None). It errs as
    one view of the door's other edges does: their largest standard error times the root of the
    door's views. Left out, a plain room's door whose top one photo showed counted as exact: with
    noisy masks its cue was 1.71 % off and said 0.36 %."""
    se = door.get("edge_se_m") or [None] * 4
    known = [s for s in se if s is not None]
    if not known:
        return None
    one_view = max(known) * math.sqrt(max(int(door.get("views") or 1), 1))
    top = se[3] if se[3] is not None else one_view
    bottom = se[2] if se[2] is not None else one_view
    return math.hypot(top, bottom)
