"""Stage "walls": wall faces from the wall-labelled points (paper, sections 3.2.2-3.2.3).

``extract_walls(ws, options)`` reads ``ws.cloud`` through the orient stage's alignment (world
frame, metres, z up) and the camera poses, and writes ``ws.walls_json`` (``artifacts.walls.Wall``:
each face line's ends, its normal toward the cameras, base, height, confidence, inlier count).

Steps, with the paper's parameters as the defaults in ``WallOptions``:

1. wall points (label 1): statistical outlier removal (20 neighbours, ratio 3.0), then voxel
   down-sampling (0.01 m), both open3d;
2. repeated RANSAC planes (0.3 m, 1000 iterations) until ``max_walls`` tries or fewer than 100
   points remain; planes more than ``max_normal_z`` off vertical are not walls. The 0.3 m band is
   far too coarse for a face measured to a centimetre and may straddle two walls at a corner, so
   a second RANSAC at ``face_distance_m`` on its inliers picks the one face, which is refitted as
   a vertical plane by least squares on the points within ``face_distance_m``; only those belong
   to the wall (so the ends of the walls across a corner are not eaten by the 0.3 m band). That
   band is at least ``face_band_sigmas`` times the points' measured face thickness, so a noisy
   real cloud's face is one band and not two or three parallel slabs;
   ``ransac_runs`` such runs with their own seeds, each plane refined to a fixed point on all the
   points, merged, kept when most runs found it, and each point given to its nearest plane
   (``geometry/planes.py``): the walls do not hinge on which sample came first;
3. a face's points are split along the line where they leave a gap wider than ``max_gap_m``, so
   collinear walls become separate walls; each piece is refitted;
4. near-duplicate faces (within ``merge_angle_deg`` and ``merge_distance_m``, overlapping) are
   merged, as the paper's Revit step does (0.1 m, 5 degrees); a weak face within the 0.3 m band
   of a much stronger parallel one (``shadow_ratio``) is part of that wall and dropped; a face
   within that band of a stronger one seen from the same side (relief: a pilaster, a projecting
   bay) joins it, as the paper's 0.3 m band would have it;
5. per wall: the face line's ends are the extreme projections of its points on the line (the
   paper's PCA line; ``end_percentile`` for robust ends), extended over wall points on the face
   that the outlier filter dropped where a sparse cloud thins out (``end_extend_step_m``); base
   and height from its points' z (``height_percentile``), moved to the floor and the ceiling
   next to the wall when within ``level_snap_m`` of them; faces lower than
   ``min_wall_height_m`` (parapets) are dropped; confidence = inlier support x mean label
   confidence;
6. the normal is turned toward the cameras that see the face: in their image, in front, and
   not hidden behind another wall (a drone across the building has the far walls in its image);
7. a coherent plan (``layout.py``): faces snapped onto the plan's directions (oblique ones kept
   when enough points hold them, else dropped), a face crossing a stronger one dropped and its
   points given to the faces they lie on, collinear pieces merged, the two faces of one wall
   (seen from both sides) paired into one wall with its ``thickness``; then the plan is tidied,
   because sparse points thin out at corners and the footprint must close:
   two ends of non-parallel walls whose lines meet ahead of both within ``corner_extend_m``
   (or behind by at most ``corner_snap_m``) both move to that intersection, nearest pairs
   first; an end farther off meets a wall's free end that lies on its line (``corner_on_line_m``),
   by at most its own length; an end whose line runs into such a corner goes on to it; an end left
   over moves onto a wall it nearly touches (T-junction, ``corner_snap_m``); pieces of one face line
   at most ``max_gap_m`` apart are joined; a plan whose only two free ends are one corner's (one end
   on the other wall's line) is closed there, however far, and one whose only free end lies on a
   wall's line ahead of that wall's end has that wall go on to it; last, where two walls still
   cross, the one that overshoots is trimmed, else the weaker dropped.
   What was dropped is listed in walls.json with the reason.

Blank walls (issue 14): before step 7, where the views have label masks (``boundaries``), the walls'
feet and heads are read off them (``boundaries.py``: wall-over-floor and ceiling-over-wall contacts
clear of every other label, straight pieces per view lifted onto the floor, ``lines.py``: plan lines
across views with a standard error from the spread of the views, heights from the ceiling line) and
fused with the point faces (``fuse.py``: inverse variance on the offset, or the smaller error when
they disagree, recorded in walls.json's ``fusion``); a wall the points missed is added from the masks.
A wall whose top came from its points (no ceiling beside it: an exterior wall) is raised to its top
edge against the background in the masks, seen in ``sky_min_views`` views (``lines.sky_tops``).
A blank room in masks without a floor class (the paper's palettes) has its feet read as wall over
background, on the floor the background points give, and its tops raised to the background above
the walls (``_foot_label``).
A wall whose top is still its points' or a lower bound, in a storey whose other walls' ceiling lines
show one flat ceiling, rises to it (``measure.shared_ceiling``).
Each wall lists its ``sources`` (points, floor_line, ceiling_line), ``views`` and ``offset_se``. The
floor is its points' median height, else z = 0 (orient's: the walls' foot in the masks, else the
lowest wall points), else ``camera_height_m`` below the cameras.

Without a metric scale (orient "unscaled") every metre option applies to reconstruction units.
Ids ``w0, w1, ...`` go counter-clockwise around the middle of the walls, starting at -x.

The package: ``faces.py`` (steps 1-4: the faces and their points), ``measure.py`` (step 5),
``sides.py`` (step 6), ``tidy.py`` (step 7 and the ids), ``boundaries.py``, ``lines.py`` and ``fuse.py``
(the masks' floor and ceiling lines); plane search in ``geometry/planes.py``.
"""


from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..artifacts import require
from ..artifacts.alignment import load_alignment, load_world_cloud, load_world_views
from ..artifacts.frames import load_frame_list
from ..artifacts.walls import Wall, load_walls, write_walls
from ..errors import StageError
from ..geometry.floor import background_floor
from ..labels import BACKGROUND, CEILING, FLOOR, WALL, foot_label
from ..options import WallOptions, in_world_units
from ..progress import Progress
from ..stages import fingerprint, is_fresh, record_stage
from ..workspace import Workspace
from .boundaries import view_pieces
from .faces import clean, drop_shadows, find_faces, merge_duplicates, merge_relief, split, with_face_band
from .fuse import fuse_walls
from .layout import OFF_DIRECTIONS, axis_angle, drop_crossing_faces, pair_faces, remove_crossings, snap_directions
from .lines import boundary_walls, sky_tops
from .measure import shared_ceiling, to_levels, to_wall
from .sides import face_cameras
from .tidy import close_corners, close_last_gap, join_collinear, ordered

STAGE = "walls"


@dataclass
class WallsResult:
    walls: list[Wall]
    skipped: bool = False
    counts: dict | None = None


def extract_walls(ws: Workspace, options: WallOptions = WallOptions(),
                  progress: Progress | None = None) -> WallsResult:
    """Find the wall faces in the labelled cloud and write ``ws.walls_json``."""
    progress = progress or Progress()
    require(ws.cloud, "cloud")
    require(ws.alignment_json, "orient")
    inputs = [ws.cloud, ws.alignment_json] + [p for p in (ws.poses_json, ws.frames_json) if p.exists()]
    stamp = fingerprint(options, inputs, _versions())
    if is_fresh(ws, STAGE, stamp, [ws.walls_json]):
        return WallsResult(load_walls(ws), skipped=True)

    t0 = time.perf_counter()
    # Unscaled, the world is in reconstruction units: read the metre options in the orient stage's
    # rough units (cameras' or doors' prior), not as metres of an arbitrary frame.
    options = in_world_units(options, load_alignment(ws).threshold_metres_per_unit)
    cloud = load_world_cloud(ws)
    views = load_world_views(ws) if ws.poses_json.exists() else []
    wall = cloud.subset(cloud.labels == WALL)
    floor, ceiling = cloud.points[cloud.labels == FLOOR], cloud.points[cloud.labels == CEILING]
    walls, dropped, plane_counts, n_filtered, options = _point_walls(ws, wall, floor, ceiling, views, options,
                                                                     progress)
    foot, floor = _foot_label(ws, cloud, views, walls, floor, options, dropped)
    line_counts, fusion, floor_lines = {}, [], []
    if options.boundaries and views and ws.masks.is_dir():
        progress.update(0.85, message="floor and ceiling lines")
        t1 = time.perf_counter()
        floor_z = _floor_z(floor, len(wall), views, options)
        ceiling_z = float(np.median(ceiling[:, 2])) if len(ceiling) >= options.level_min_points else None
        directions = sorted({round(axis_angle(np.array(w.normal)), 6) for w in walls}) or None
        # The sky contacts serve only walls whose top came from their points (a room's come from its ceiling),
        # and rooms in masks without a floor class: their ceiling is background too.
        need_sky = options.sky_tops and (foot == BACKGROUND or any(w.height_from == "points" for w in walls))
        pieces, heads = view_pieces(ws, views, floor_z, options, sky=need_sky, foot=foot)
        floor_lines = [_segment(p) for p in pieces]  # view_pieces gives the floor contacts only
        lines, line_dropped, line_counts = boundary_walls(pieces, heads, views, floor_z, ceiling_z, directions,
                                                          options, occluders_on_foot=foot == BACKGROUND)
        walls, fusion = fuse_walls(walls, lines, wall.points, options)
        walls = shared_ceiling(sky_tops(walls, views, heads, options, lower_bounds=foot == BACKGROUND), options)
        dropped += line_dropped
        line_counts["floor_z"] = round(float(floor_z), 4)
        line_counts["seconds"] = round(time.perf_counter() - t1, 4)
    if not walls:
        raise StageError(STAGE, f"no wall found; {ws.cloud} has {len(wall)} wall-labelled points (need at least "
                         f"{options.min_points} on a vertical plane) and the masks show no floor line on a wall "
                         f"in {options.boundary_min_views} views" if options.boundaries else
                         f"no wall found; {ws.cloud} has {len(wall)} wall-labelled points (need at least "
                         f"{options.min_points} on a vertical plane)")
    progress.update(0.9, message="tidy")
    walls = pair_faces(walls, options)
    walls = close_last_gap(join_collinear(close_corners(walls, options), options), options)
    walls, crossed = remove_crossings(walls, options)
    dropped += crossed
    walls = ordered(walls)
    write_walls(ws, walls, dropped, _fusion_ids(fusion, walls), floor_lines)
    counts = {"wall_points": int(len(wall)), "filtered_points": n_filtered, "ransac_runs": plane_counts["runs"],
              "planes_found": plane_counts["found"], "planes_distinct": plane_counts["distinct"],
              "face_thickness_m": plane_counts["face_thickness_m"], "face_band_m": plane_counts["face_band_m"],
              "planes": plane_counts["faces"], "walls": len(walls), "paired": sum(w.thickness is not None for w in walls),
              "dropped": len(dropped), "boundaries": line_counts,
              "sources": {k: sum(k in w.sources for w in walls) for k in ("points", "floor_line", "ceiling_line")}}
    record_stage(ws, STAGE, stamp, [ws.walls_json], time.perf_counter() - t0, counts)
    progress.update(1.0, message=f"{len(walls)} walls")
    return WallsResult(walls, skipped=False, counts=counts)


def _point_walls(ws, wall, floor, ceiling, views, options, progress):
    """Steps 1-6 on the wall points: faces with normals toward the cameras (none when too few points),
    the faces dropped, the plane counts, the filtered point count and the options with the face band
    measured on these points (``with_face_band``), which every later step uses."""
    empty = {"runs": 0, "found": 0, "distinct": 0, "face_thickness_m": None, "face_band_m": options.face_distance_m}
    if len(wall) < options.min_points:
        if not options.boundaries:
            raise StageError(STAGE, f"no wall found; {ws.cloud} has {len(wall)} wall-labelled points "
                             f"(need at least {options.min_points})")
        return [], [], {**empty, "faces": 0}, 0, options
    progress.update(0.02, message="filter")
    pts, conf = clean(wall.points, wall.confidence.astype(float), options)
    options, local, thickness = with_face_band(pts, options)
    faces, plane_counts = find_faces(pts, conf, options, progress, local)
    plane_counts = {**plane_counts, "face_thickness_m": round(thickness, 4),
                    "face_band_m": round(options.face_distance_m, 4)}
    pieces = [p for f in faces for p in split(f, options)]
    pieces = drop_shadows(merge_duplicates(pieces, options), options)
    pieces = merge_relief(pieces, views, wall.points, floor, ceiling, options)
    # On the plan's directions; collinear pieces then merge exactly, and are snapped once more.
    pieces, dropped = snap_directions(pieces, options)
    pieces, dropped_again = snap_directions(merge_duplicates(pieces, options), options)
    dropped += dropped_again
    pieces, crossed = drop_crossing_faces(pieces, options)
    dropped += crossed
    if not pieces and not options.boundaries:
        raise StageError(STAGE, f"no wall found; no vertical plane with at least {options.min_points} "
                         f"points among the {len(pts)} wall points of {ws.cloud}")
    walls = [to_wall(f, wall.points, options) for f in pieces]
    walls = [to_levels(w, floor, ceiling, options) for w in walls]
    walls = [w for w in walls if w.height >= options.min_wall_height_m]
    if not walls and pieces and not options.boundaries:
        raise StageError(STAGE, f"no wall found; every vertical face in {ws.cloud} is lower than "
                         f"{options.min_wall_height_m} m")
    return (face_cameras(walls, views, wall.points), dropped, {**plane_counts, "faces": len(faces)}, int(len(pts)),
            options)


def _foot_label(ws: Workspace, cloud, views, walls: list[Wall], floor: np.ndarray,
                options: WallOptions, dropped: list[dict] = ()) -> tuple[int, np.ndarray]:
    """The label the masks give the floor under the walls' feet, and the floor points (world frame).

    ``FLOOR`` and the floor-labelled points, except in masks without a floor class
    (``labels.foot_label``) for a blank room (no wall from the points) or a room whose points left
    out an oblique face for too few points (``layout.snap_directions``: a slanted wall with little
    texture, seed 0's angled room, came out open with IoU 0): then ``BACKGROUND``, and the background
    points on the floor (``geometry.floor.background_floor``, as the orient stage found it), so that
    the masks' feet can show that wall. Only then: box and floor share that label, so a box's top
    edge against a wall reads as a foot too (``lines.in_front`` drops those), and where the points
    give every wall, the feet over background changed the palette L-room of seed 125 from IoU 0.998
    to 0.993.
    """
    oblique_left_out = any(OFF_DIRECTIONS in d.get("reason", "") for d in dropped)
    if (walls and not oblique_left_out) or len(floor) >= options.level_min_points or not views \
            or not ws.frames_json.exists() or foot_label(load_frame_list(ws).label_format) != BACKGROUND:
        return FLOOR, floor
    bg = cloud.points[cloud.labels == BACKGROUND]
    on = background_floor(bg[:, 2], np.array([v.pose.center[2] for v in views]), options.level_min_points)
    return BACKGROUND, (bg[on] if on is not None else floor)


def _floor_z(floor: np.ndarray, n_wall: int, views, options: WallOptions) -> float:
    """The floor's height: its points' median; else z = 0 when there are wall points (the orient
    stage's floor: the walls' foot in the masks, else their lowest); else ``camera_height_m`` below
    the cameras' median."""
    if len(floor) >= options.level_min_points:
        return float(np.median(floor[:, 2]))
    if n_wall >= options.min_points:
        return 0.0
    return float(np.median([v.pose.center[2] for v in views])) - options.camera_height_m


def _segment(piece) -> dict:
    """A floor-contact piece as the plan segment its fitted line covers (for plan.png), to the millimetre."""
    lo, hi = piece.extent()
    base = piece.n * piece.rho
    return {"view": int(piece.view), "start": [round(float(v), 3) for v in base + piece.u * lo],
            "end": [round(float(v), 3) for v in base + piece.u * hi]}


def _fusion_ids(records: list[dict], walls: list[Wall]) -> list[dict]:
    """Each fusion record with the id of the final wall on its face line (the nearest parallel one)."""
    out = []
    for r in records:
        mid = 0.5 * (np.array(r["start"]) + np.array(r["end"]))
        n = np.array(r["normal"])

        def cost(w):
            wn = np.array(w.normal)  # either side: the face may have been paired with the other one
            return (1.0 - abs(float(wn @ n))) * 100.0 + abs(float((mid - np.array(w.start)) @ wn))

        wid = min(walls, key=cost).id if walls else None
        out.append({"wall": wid, **{k: v for k, v in r.items() if k not in ("start", "end", "normal")}})
    return out


def _versions() -> dict:
    import open3d

    return {"numpy": np.__version__, "open3d": open3d.__version__}


__all__ = ["Wall", "WallsResult", "extract_walls", "load_walls"]
