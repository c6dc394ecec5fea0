"""The door-height scale cue: each door's top and bottom, its height, their spread.

``door_cue`` groups the door points in plan (a textureless band across a door cannot split it),
measures each group with ``one_door`` (top and bottom edges from where the door's points give way
to the wall above and the floor in front, or read off the masks, ``door_masks``), and returns the
heights, their robust median and its relative uncertainty. Lengths are sfm units in the rotated sfm
frame (z up): the scale is what this measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..labels import DOOR, FLOOR, WALL
from ..options import OrientOptions
from .cues import ScaleCue

if TYPE_CHECKING:  # door_masks imports this module
    from .door_masks import Edges, MaskViews

MEDIAN_SE_FACTOR = 1.2533
"""The standard error of the median of n normal samples is about this (sqrt(pi / 2)) times sigma / sqrt(n)."""


@dataclass(frozen=True)
class DoorFrame:
    """A door's local plan frame from its points (rotated sfm frame, sfm units).

    ``centre`` (2,) the points' plan mean; ``along`` and ``across`` unit plan vectors along and
    across its wall (principal axes of the points, or of the wall's beside it: ``on_wall``); ``u0``,
    ``u1`` its span along the wall, the ``span_trim_pct`` and 100 minus that percentiles of its
    points (a door's ends are ragged).
    """

    centre: np.ndarray
    along: np.ndarray
    across: np.ndarray
    u0: float
    u1: float

    @staticmethod
    def of(door: np.ndarray, span_trim_pct: float) -> "DoorFrame":
        centre = door[:, :2].mean(axis=0)
        _, _, vt = np.linalg.svd(door[:, :2] - centre, full_matrices=False)
        along, across = vt[0], vt[1]
        u0, u1 = np.percentile((door[:, :2] - centre) @ along, [span_trim_pct, 100.0 - span_trim_pct])
        return DoorFrame(centre, along, across, float(u0), float(u1))

    def on_wall(self, door: np.ndarray, walls: np.ndarray, rough: float, options: OrientOptions) -> "DoorFrame":
        """This frame turned to the direction of the wall the door stands in: the principal axis of
        the wall points beside it (as ``door_masks`` takes them for the face: within half the
        ``rough`` height past its ends, ``door_face_search_fraction`` of it across), found twice,
        the second time in the box the first one turned. A door's own points are few and bunched
        (14 on an unseen angled room's door): their axis was 10.6 degrees off the wall's, so the
        wall points beside it smeared across the "face" the masks' top is read on, which came out
        behind the face, and the top 1.5 cm high (the door cue 0.75 % off, saying 0.24 %).
        Unchanged when fewer than ``door_face_min_points`` wall points are beside it, or when they
        do not lie along one line (``door_wall_line_ratio``: a corner)."""
        frame = self
        for _ in range(2):
            wu, wn = frame.along_of(walls), frame.across_of(walls)
            beside = walls[(np.abs(wu) <= 0.5 * (frame.u1 - frame.u0) + 0.5 * rough)
                           & (np.abs(wn) <= options.door_face_search_fraction * rough), :2]
            if len(beside) < max(options.door_face_min_points, 2):
                return frame
            _, sv, vt = np.linalg.svd(beside - beside.mean(axis=0), full_matrices=False)
            if not sv[0] > 0 or sv[1] > options.door_wall_line_ratio * sv[0]:
                return frame
            along = vt[0] if vt[0] @ frame.along >= 0 else -vt[0]
            across = np.array([-along[1], along[0]])
            across = across if across @ frame.across >= 0 else -across
            trim = options.door_span_trim_pct
            u0, u1 = np.percentile((door[:, :2] - frame.centre) @ along, [trim, 100.0 - trim])
            frame = DoorFrame(frame.centre, along, across, float(u0), float(u1))
        return frame

    def along_of(self, points: np.ndarray) -> np.ndarray:
        """(n,) position of (n, 2+) points along the wall from the centre."""
        return (points[:, :2] - self.centre) @ self.along

    def across_of(self, points: np.ndarray) -> np.ndarray:
        """(n,) signed distance of (n, 2+) points across the wall from the centre."""
        return (points[:, :2] - self.centre) @ self.across



def door_frame(door: np.ndarray, walls: np.ndarray, rough: float, options: OrientOptions) -> DoorFrame:
    """The frame a door is measured in: its points' (``DoorFrame.of``), turned to its wall's
    (``DoorFrame.on_wall``); ``rough`` its rough height (sfm units)."""
    return DoorFrame.of(door, options.door_span_trim_pct).on_wall(door, walls, rough, options)

@dataclass(frozen=True)
class DoorMeasure:
    """One door measured (rotated sfm frame, sfm units), ``one_door``'s answer."""

    height: float
    relative_uncertainty: float
    """This door's own error: the spread of its reads (views, points), relative to ``height``."""
    systematic: float
    """The part of the error every door read off the masks shares (a mask's outline off by a
    fraction of a pixel in every view alike), relative: it does not average out over doors."""
    top_from: str
    bottom_from: str
    top_seen: bool = True
    """False when no view showed the top: it was raised to where the masks show the door going on
    out of the photos, so the height is only a lower bound."""


def door_cue(pts_r: np.ndarray, labels: np.ndarray, floor_z: float | None, door_height_m: float,
             options: OrientOptions, masks: "MaskViews | None" = None) -> tuple[ScaleCue | None, str]:
    """The door-height cue: ``door_height_m`` over the robust median of the doors' heights, and "";
    None and "" when no door group has enough points; None and why when every door measured was set
    aside (seen through an open doorway, or its top out of every photo).

    ``pts_r``: (n, 3) points in the rotated sfm frame (z up, sfm units), ``labels`` their classes,
    ``floor_z`` the floor level there (None: no floor points). Every door measured is listed in the
    cue's detail with its height (sfm units, and metres at the cue's scale), where its top and
    bottom came from, and whether it was used, with why not: a group seen through an open doorway
    (``seen_through``), a door whose top no photo shows (its height a lower bound: the plain rooms of
    two unseen seeds were 5.7 and 11.2 % short that way, saying 3.0 and 3.5 %), or a height off the
    median of the rest by more than ``door_outlier_ratio`` (seen in part, or two doors grouped).
    The error adds the doors' own errors (they average over doors), their spread (a median's
    standard error) and the systematic part of the mask reads (it does not average).
    """
    import open3d as o3d

    door_r = pts_r[labels == DOOR]
    least = options.door_min_points if masks is None else min(options.door_min_points, options.door_min_points_masked)
    none = (None, "")
    if len(door_r) < least:
        return none
    z = door_r[:, 2]
    extent = float(np.percentile(z, 100.0 - options.door_rough_trim_pct) - np.percentile(z, options.door_rough_trim_pct))
    if extent <= 0:
        return none
    # Doors are full height, so group them in plan: a textureless band across a door cannot split it.
    plan = np.column_stack([door_r[:, :2], np.zeros(len(door_r))])
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(plan))
    groups = np.asarray(pcd.cluster_dbscan(eps=options.door_cluster_eps_fraction * extent,
                                           min_points=options.door_core_points))
    walls, floor = pts_r[labels == WALL], pts_r[labels == FLOOR]
    doors: list[tuple[np.ndarray, DoorMeasure, str]] = []  # plan centre, measure, why it is set aside
    members = [door_r[groups == g] for g in range(groups.max() + 1 if len(groups) else 0)]
    members = [m for m in members if len(m) >= least]
    # All doors at once: each mask is read once for them all.
    read = masks.doors_edges(members, walls, options, floor_z) if masks is not None else [None] * len(members)
    for member, edges in zip(members, read):
        few = len(member) < options.door_min_points
        if few and (edges is None or edges.top is None):  # too few points to measure it from them alone
            continue
        m = one_door(member, walls, floor, floor_z, options, edges)
        if m.height > 0:
            doors.append((member[:, :2].mean(axis=0), m, _set_aside(member, walls, m, options)))
    if not doors:
        return none
    if all(why for _, _, why in doors):
        return None, f"every door measured was set aside: {'; '.join(sorted({why for _, _, why in doors}))}"
    usable = np.array([not why for _, _, why in doors])
    h_all = np.array([m.height for _, m, _ in doors])
    keep = np.zeros(len(doors), bool)
    keep[usable] = agreeing_doors(h_all[usable], options.door_outlier_ratio)
    kept = [m for (_, m, _), k in zip(doors, keep) if k]
    h = h_all[keep]
    med = float(np.median(h))
    rel2 = float(np.mean([m.relative_uncertainty ** 2 for m in kept])) / len(h)
    if len(h) >= 2:
        rel2 += (MEDIAN_SE_FACTOR * float(np.std(h, ddof=1)) / med) ** 2 / len(h)
    rel2 += float(np.mean([m.systematic for m in kept])) ** 2
    factor = door_height_m / med
    detail = {"doors": [{"centre_sfm": [round(float(c[0]), 6), round(float(c[1]), 6)],
                         "height_sfm": round(m.height, 9), "height_m": round(m.height * factor, 4),
                         "relative_uncertainty": round(m.relative_uncertainty, 6),
                         "top_from": m.top_from, "bottom_from": m.bottom_from, "used": bool(k),
                         **({"set_aside": why} if why else {})}
                        for (c, m, why), k in zip(doors, keep)]}
    return ScaleCue("door_height", factor, math.sqrt(rel2), detail), ""


def _set_aside(door: np.ndarray, walls: np.ndarray, m: DoorMeasure, options: OrientOptions) -> str:
    """Why the door group ``door``, measured as ``m``, is no measure of a door's height; "" when it is."""
    n_wall, n_door = seen_through(door, walls, options)
    if n_wall > options.door_through_wall_share * (n_wall + n_door):
        return f"seen through an open doorway ({n_wall} wall points where it stands, {n_door} door points)"
    return "" if m.top_seen else "no photo shows its top (a lower bound)"


def seen_through(door: np.ndarray, walls: np.ndarray, options: OrientOptions) -> tuple[int, int]:
    """(wall points, door points) in the box a door group stands in: inside its trimmed span along
    its plane (``DoorFrame``, less ``door_mask_line_inset`` at each end, where its jambs are), between
    its low and high heights (``door_extent_percentile``), within ``door_through_band_fraction`` of
    its rough height across its plane (the points' median). An opening holds no wall, so a box of
    mostly wall points (``door_through_wall_share``) makes the group a farther surface the masks called
    "door" because it was seen through an open doorway: a room's far wall, its points on the wall's
    own plane among that wall's points seen directly (rotated sfm frame, sfm units)."""
    p = options.door_extent_percentile / 100.0
    lo, hi = np.percentile(door[:, 2], [100.0 * p, 100.0 * (1.0 - p)])
    frame = door_frame(door, walls, (hi - lo) / (1.0 - 2.0 * p), options)
    inset = options.door_mask_line_inset * (frame.u1 - frame.u0)
    leaf = float(np.median(frame.across_of(door)))
    band = options.door_through_band_fraction * (hi - lo) / (1.0 - 2.0 * p)

    def inside(pts: np.ndarray) -> int:
        u, n = frame.along_of(pts), frame.across_of(pts)
        return int(np.sum((u >= frame.u0 + inset) & (u <= frame.u1 - inset) & (np.abs(n - leaf) <= band)
                          & (pts[:, 2] >= lo) & (pts[:, 2] <= hi)))

    return inside(walls), inside(door)


def agreeing_doors(heights: np.ndarray, ratio: float) -> np.ndarray:
    """Which doors count: those within ``ratio`` of the heights' median (a door seen in part, or two
    stacked doors grouped as one, are set aside). When none is (two doors far apart, their median
    between them), all count: their spread then makes the cue's error as large as their disagreement,
    and the fusion weighs it by that, instead of the cue having no door at all."""
    med = float(np.median(heights))
    keep = np.abs(heights - med) <= ratio * med
    return keep if keep.any() else np.ones(len(heights), bool)


def one_door(door: np.ndarray, walls: np.ndarray, floor: np.ndarray, floor_z: float | None,
             options: OrientOptions, edges: "Edges | None" = None) -> DoorMeasure:
    """One door measured (rotated sfm frame, sfm units); height 0 when it cannot be.

    ``edges``: the door's edges read off the masks (``door_masks.Edges``), or None.
    The top comes from the masks when given, averaged (inverse variance) with the points' top where
    the two agree within ``door_top_agreement_sigmas``; the bottom from the floor first, else from
    the masks' bottom edge (read on the leaf's plane, see ``door_masks.MaskViews.doors_edges``).
    """
    p = options.door_extent_percentile / 100.0
    z = door[:, 2]
    lo, hi = np.percentile(z, [100.0 * p, 100.0 * (1.0 - p)])
    rough = (hi - lo) / (1.0 - 2.0 * p)  # exact for points spread evenly over the door
    if rough <= 0:
        return DoorMeasure(0.0, 0.0, 0.0, "", "")
    frame = door_frame(door, walls, rough, options)
    centre, u0, u1 = frame.centre, frame.u0, frame.u1
    reach = options.door_neighbour_fraction * rough
    var = 0.0  # squared uncertainty of top and bottom, sfm units^2
    top_seen = True

    wu, wn = frame.along_of(walls), frame.across_of(walls)
    # Sparse clouds leave gaps, so look higher above the door than across it.
    above = walls[(wu >= u0) & (wu <= u1) & (np.abs(wn) <= reach) & (walls[:, 2] > hi)
                  & (walls[:, 2] < hi + 2.0 * reach)]
    if len(above) >= options.door_min_neighbours:
        # Neither label's points reach the edge (features on the edge itself are split between
        # the labels), so the edge is the middle of the gap between them; the k-th most extreme
        # point on each side, so one stray label does not move it.
        k = min(options.door_edge_rank, len(above), len(z))
        wall_low = float(np.sort(above[:, 2])[k - 1])
        door_top = float(np.sort(z)[-k])
        top = 0.5 * (door_top + wall_low)
        top_var = (wall_low - door_top) ** 2 / 12.0
        top_from = "wall points above"
    else:
        top = hi + p * rough
        top_var = p * (1.0 - p) * rough ** 2 / len(z)
        top_from = "door points"
    sys2 = 0.0  # squared systematic part, sfm units^2
    if edges is not None and edges.top is not None:
        # Where the masks' top was read: on the face found from the wall points (said as "masks"), the
        # face from the masks' floor line, or the leaf (no face found: a door seen from below reads tall).
        read = {"floor line": "masks (on the face from the floor line)", "leaf": "masks (on the leaf)"}.get(
            edges.face_from, "masks")
        # Two reads of one edge: where they agree, they are averaged (imperfect masks err by whole
        # views); where they do not, the masks' edge is kept, but its error is at least the
        # disagreement, since one of the two is wrong.
        gap = edges.top - top
        if gap ** 2 <= options.door_top_agreement_sigmas ** 2 * (edges.top_se ** 2 + top_var):
            # The points' labels are the same masks' votes: their top is known no better than the
            # masks' own, and errs with the masks' edge bias as much. Taken as exact (the gap between
            # a door's and the wall's points, 1 mm), a noisy angled room's one door said 0.04 % and
            # was 1.03 % off (seed 163, noise 0.2, door height alone).
            points_var = max(top_var, edges.top_se ** 2)
            w_mask = points_var / max(points_var + edges.top_se ** 2, 1e-300)
            top, top_var = top + w_mask * gap, edges.top_se ** 2 * points_var / max(points_var + edges.top_se ** 2, 1e-300)
            sys2 += (options.door_mask_bias_px * edges.top_pixel) ** 2
            top_from = f"{read} and {top_from}"
        else:
            top, top_var = edges.top, edges.top_se ** 2 + gap ** 2
            sys2 += (options.door_mask_bias_px * edges.top_pixel) ** 2
            top_from = read
    if edges is not None and edges.top_at_least is not None and edges.top_at_least > top:
        # The masks show the door going on above this top and out of the photos. A top from points alone
        # is raised there, as uncertain as the gap (a blank-walled door seen from above: its points
        # stopped 7.8 % short of its top, which no photo showed, and the cue said 0.5 %). A top the
        # masks read contradicts it: one of the two reads is not this door's (a group seen through an
        # open doorway), so the top stays and only its error takes in the gap.
        gap = edges.top_at_least - top
        top_var += gap ** 2
        if edges.top is None:
            top, top_seen = edges.top_at_least, False
            top_from += ", raised to where the masks show the door going on"
        else:
            top_from += ", below where the masks show the door going on"
    var += top_var

    fd = np.linalg.norm(floor[:, :2] - centre, axis=1) if len(floor) else np.zeros(0)
    near = max(reach + 0.5 * (u1 - u0), 0.5 * rough)
    below = floor[(fd <= near) & (floor[:, 2] < lo + reach)] if len(floor) else floor
    if len(below) >= options.door_min_neighbours:
        bottom = float(np.median(below[:, 2]))
        var += float(np.var(below[:, 2])) / len(below)
        bottom_from = "floor points"
    elif floor_z is not None and -reach <= lo - floor_z <= 2.0 * reach:  # doors stand on the floor
        bottom = floor_z
        bottom_from = "floor level"
    elif edges is not None and edges.bottom is not None:
        bottom = edges.bottom
        var += edges.bottom_se ** 2
        sys2 += (options.door_mask_bias_px * edges.bottom_pixel) ** 2
        bottom_from = "masks"
    else:
        bottom = lo - p * rough
        var += p * (1.0 - p) * rough ** 2 / len(z)
        bottom_from = "door points"
    height = top - bottom
    if height <= 0:
        return DoorMeasure(0.0, 0.0, 0.0, top_from, bottom_from)
    return DoorMeasure(float(height), math.sqrt(var) / height, math.sqrt(sys2) / height, top_from, bottom_from,
                       top_seen)
