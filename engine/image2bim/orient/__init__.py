"""Stage "orient": from the reconstruction's arbitrary frame to the world frame (metres, z up).

``orient_and_scale(ws, options)`` reads ``ws.cloud`` (labelled points, "sfm" frame: arbitrary
scale, orientation and origin) and ``ws.poses_json``, and writes ``ws.alignment_json``
(``artifacts.alignment.Alignment``: the similarity world_from_sfm, up, the scale's method, factor
and relative uncertainty, and each door height measured).

How the frame is found:

* **Floor points.** Masks without a floor class (the paper's palettes) call the floor background:
  its points are then the background points on the fullest level below the cameras (up from the
  cameras' image up, ``geometry/floor.py``). They level the frame like floor points; z = 0 stays at
  the walls' foot in the masks wherever that can be read, and is theirs only where it cannot (a
  blank room: too few wall points by its feet).
* **Up.** Walls are vertical, so their normals are horizontal; floors and ceilings are level, so
  theirs are vertical. Each labelled point gets a local plane normal from its nearest neighbours
  (counted in points, so no metric scale is needed); up is the direction that is most nearly
  perpendicular to the wall normals and parallel to the floor/ceiling normals (smallest eigenvector
  of ``mean(n n^T)_wall - mean(n n^T)_floor``), refined by dropping normals that disagree with it.
  When the walls alone leave up undetermined (one facade, no floor), and for the sign, the cameras
  decide: photos are mostly upright, so the cameras' image-up axes (-y in OpenCV's camera frame)
  point roughly up. Without usable walls or floor, the cameras alone give up. Up is then refined
  on whole planes (``up_planes.py``: the floor's, the ceiling's and each wall's fitted to all their
  points, whose lever arm is the whole wall, where a local normal's is its few neighbours; the walls
  alone where the ground slopes). Without floor points, up is then levelled on the plane the walls'
  feet stand on in the masks (``ground.py``), along the plan directions those feet span.
* **Plan axes** follow the dominant wall direction: horizontal wall-normal angles folded modulo
  90 degrees, the histogram's peak refined by a circular mean, then by the walls' whole planes
  (``up_planes.refine_yaw``); a room with too few wall normals (blank walls) takes them from where
  its walls meet the floor in the masks (``floor_lines.py``), else from the floor points' outline.
  Walls then run along x and y. Of
  the four quarter turns that leaves, plan +y is the wall direction the first registered photo
  faces (``OrientOptions.plan_up_corner_split_deg`` splits a photo into a corner); a point cloud
  the user brings keeps the smallest turn from its own axes.
* **Origin:** z = 0 at the floor (median floor height; without floor points where the masks show
  the walls' foot, ``ground.py``; without that the lowest wall points), x = y = 0 at the middle of
  the walls' plan extent (a blank-walled room: of its walls' feet in the masks; too few wall points:
  of the floor's).
* **Scale:** ``options.scale`` ("given", exact); else ``options.door_height_m`` ("door_height":
  the door points are grouped in plan; each door reaches from the floor in front of it to its
  top edge, read off the label masks (vertical lines on the door's wall face projected into
  every view: where the run of door pixels ends; one height per view, outlying views set aside,
  the median weighted by pixel size, so imperfect masks that err by whole views do not move it),
  averaged with the point-based top where the two agree, else midway between its highest points and the
  lowest wall points above it (falling back to the spread of its own points where neighbours
  are missing); without floor points the bottom too is read off the masks, on the leaf's plane
  (on the wall face the floor seen in the recess before a set-back leaf would lift it); the
  factor is the known height over the median door height; the uncertainty comes from the
  spread between doors, between views and the number of points); else "unscaled" (factor 1, uncertainty 1.0, and
  every metre threshold of later stages is applied to reconstruction units). This door cue is
  provisional in a run: once the openings stage has lifted the doors onto the walls, their heights
  there (``lifted.py``) replace it when they move the scale (``rescale.lifted_doors``), since an
  open doorway's see-through "door" points can spread a door group metres wide.

The later stages read the result through ``artifacts.alignment`` (``load_alignment``,
``load_world_cloud``, ``load_world_views``). The package: ``axes.py`` (up, plan axes, origin),
``up_planes.py`` (up and the plan axes refined on whole planes), ``floor_lines.py`` (a blank-walled
room's plan axes and middle read off the masks), ``doors.py`` (the door-height scale from the points),
``lifted.py`` (from the doors lifted onto the walls), ``door_masks.py`` (door edges read off the label
masks), ``ground.py`` (the walls' foot read off the masks).
"""


from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..artifacts import require
from ..artifacts.alignment import Alignment, load_alignment, write_alignment
from ..artifacts.cloud import load_cloud
from ..artifacts.frames import load_frame_list, load_frames
from ..artifacts.sfm import load_distortion, load_views
from ..errors import InputError, StageError
from ..geometry.floor import background_floor
from ..geometry.plan import rotation_about_z
from ..labels import BACKGROUND, CEILING, DOOR, FLOOR, WALL, foot_label
from ..options import OrientOptions
from ..progress import Progress
from ..stages import fingerprint, is_fresh, record_stage
from ..workspace import Workspace
from .axes import (camera_up, dominant_wall_angle, estimate_up, first_view_heading, local_normals, local_planes,
                   orient_up_sign, origin_of, plan_yaw, rotation_to_z)
from .ceiling import ceiling_cue
from .cues import ScaleCue, fuse
from .door_masks import MaskViews
from .doors import door_cue
from .floor_lines import floor_lines
from .geo import gps_cue, metric_poses_cue
from .ground import ground_from_masks, levelling
from .markers import marker_cue
from .up_planes import refine_up, refine_yaw

STAGE = "orient"


@dataclass
class OrientResult:
    alignment: Alignment
    skipped: bool = False
    counts: dict | None = None


def orient_and_scale(ws: Workspace, options: OrientOptions = OrientOptions(),
                     progress: Progress | None = None, extra_cues: tuple[ScaleCue, ...] = ()) -> OrientResult:
    """Find z up, the plan axes, the origin and the metric scale; write ``ws.alignment_json``.

    ``extra_cues``: cues measured elsewhere (known lengths on a finished run's walls, ``rescale``;
    the doors' heights on them, ``lifted``), fused with the ones measured here; a door-height cue
    among them takes the place of this stage's own.
    """
    progress = progress or Progress()
    if options.scale is not None and options.door_height_m is not None:
        raise InputError("orient: give either a scale (--scale) or a door height (--door-height), not both")
    for name in ("scale", "door_height_m", "ceiling_height_m", "marker_size_m"):
        value = getattr(options, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"orient: {name} must be a positive number, got {value}")
    if options.metric_poses is not None and not Path(options.metric_poses).is_file():
        raise InputError(f"{options.metric_poses}: no such transforms.json (--metric-poses)")
    require(ws.cloud, "cloud")
    inputs = [p for p in (ws.cloud, ws.poses_json, ws.frames_json) if p.exists()]  # frames: the masks
    stamp = fingerprint(options, inputs, _versions())
    if extra_cues:
        stamp["extra_cues"] = [c.to_dict() for c in extra_cues]
    if is_fresh(ws, STAGE, stamp, [ws.alignment_json]):
        return OrientResult(load_alignment(ws), skipped=True)

    t0 = time.perf_counter()
    cloud = load_cloud(ws)
    if len(cloud) == 0:
        raise StageError(STAGE, f"{ws.cloud} holds no points")
    views = load_views(ws) if ws.poses_json.exists() else []
    rng = np.random.default_rng(options.seed)
    pts = cloud.points.astype(float)
    frame_list = load_frame_list(ws) if ws.frames_json.exists() else None
    labels = cloud.labels
    labelled_floor = int((labels == FLOOR).sum())
    if labelled_floor < options.min_surface_points and frame_list is not None \
            and foot_label(frame_list.label_format) == BACKGROUND:
        labels = _floor_from_background(pts, labels, views, options)
    wall_pts = pts[labels == WALL]
    floor_pts = pts[labels == FLOOR]
    ceiling_pts = pts[labels == CEILING]

    progress.update(0.1, message="normals")
    wall_at, wall_n = local_planes(wall_pts, options, rng)
    flat_n = np.concatenate([local_normals(floor_pts, options, rng),
                             local_normals(ceiling_pts, options, rng)])
    # A scan's stations are written as upright views in the file's own z (ingest.stations): that is
    # an assumption, not a measurement, and a cloud in another frame (an export rotated any way)
    # would have its up flipped by them. Only photos' cameras say where up is.
    from_photos = frame_list is None or frame_list.kind != "cloud"
    cameras_up = camera_up(views) if from_photos else None
    progress.update(0.4, message="up")
    up = estimate_up(wall_n, flat_n, cameras_up, options)
    up = orient_up_sign(up, cameras_up, floor_pts, ceiling_pts, wall_pts)

    heading_views = views if from_photos else []
    masks = MaskViews(ws, views, np.eye(3)) if views and ws.masks.is_dir() else None
    rot, _ = _frame(up, wall_at, wall_n, heading_views, floor_pts, options)
    up_planes = None
    if options.up_from_planes:
        refined, up_planes = refine_up(rot, wall_at, wall_n, [floor_pts, ceiling_pts], options)
        if up_planes["refined_deg"] is not None:
            up = refined
    # Once up is final: only then may a blank-walled room read its foot lines off the masks (each
    # mask decoded once more).
    rot, feet = _frame(up, wall_at, wall_n, heading_views, floor_pts, options, masks)

    progress.update(0.6, message="origin")
    pts_r = pts @ rot.T
    origin = origin_of(pts_r, labels, options, feet)
    masks = masks.rotated(views, rot) if masks is not None else None
    ground, levelled, not_levelled = None, None, None
    # The walls' foot in the masks sets z = 0 wherever no floor was labelled (the background floor only
    # levels the frame then): it is where the walls stand; the background's fullest level may be a
    # pavement beside them (the synthetic facade's walls' tops came out 1 cm worse on it).
    if options.ground_from_masks and masks is not None and labelled_floor < options.min_surface_points:
        progress.update(0.65, message="ground")
        ground = ground_from_masks(masks, pts_r[labels == WALL], options)
        normal, tilt = levelling(ground, options) if ground is not None and options.level_from_ground else (None, None)
        if normal is None:
            not_levelled = tilt
        else:  # level on the ground the walls stand on, then read their feet again
            levelled = tilt
            up = rot.T @ normal
            rot, _ = _frame(up, wall_at, wall_n, heading_views, floor_pts, options)
            pts_r = pts @ rot.T
            origin = origin_of(pts_r, labels, options)
            masks = masks.rotated(views, rot)
            ground = ground_from_masks(masks, pts_r[labels == WALL], options)
    lowest_walls = float(origin[2])
    if ground is not None:
        origin[2] = ground.z

    progress.update(0.7, message="scale")
    # A door cue measured on the walls (``lifted``) replaces this stage's own: the same doors.
    own = replace(options, door_height_m=None) if any(c.name == "door_height" for c in extra_cues) else options
    cues, messages, georef = _cues(ws, pts_r, labels, origin, views, rot, own, len(floor_pts), masks)
    cues += list(extra_cues)
    door_heights = next((tuple(d["height_sfm"] for d in c.detail.get("doors", []) if d["used"])
                         for c in cues if c.name == "door_height"), ())
    threshold = 1.0
    if cues:
        fused = fuse(cues, options.scale_outlier_alpha, options.min_scale_uncertainty)
        method, factor, rel = fused.method, fused.factor, fused.relative_uncertainty
        cues, messages = list(fused.cues), messages + list(fused.messages)
    else:
        method, factor, rel = "unscaled", 1.0, 1.0
        threshold, why = _prior(pts_r, labels, origin, views, rot, options, len(floor_pts))
        messages.append(f"unscaled: no scale cue was given or could be measured; the result is in reconstruction "
                        f"units (metre thresholds read as {why}); give --door-height, --ceiling-height, "
                        "--marker-size or --scale, or rescale later (image2bim rescale)")

    world_from_sfm = np.eye(4)
    world_from_sfm[:3, :3] = factor * rot
    world_from_sfm[:3, 3] = -factor * origin
    if georef is not None:  # ENU from world = ENU from sfm . sfm from world
        georef = {"origin": georef["origin"],
                  "enu_from_world": (np.asarray(georef["enu_from_sfm"]) @ np.linalg.inv(world_from_sfm)).tolist()}
    alignment = Alignment(world_from_sfm, up, method, factor, float(rel), tuple(door_heights),
                          tuple(c.to_dict() for c in cues), tuple(messages), threshold, georef)
    write_alignment(ws, alignment)
    counts = {"wall_normals": int(len(wall_n)), "floor_ceiling_normals": int(len(flat_n)),
              "views": len(views), "doors": len(door_heights), "scale_method": method,
              "cues": [c.name for c in cues if c.used], "ground": _ground_counts(ground, lowest_walls, factor,
                                                                               len(floor_pts), options),
              "up_planes": up_planes,
              "levelled_on_ground_deg": None if levelled is None else round(levelled, 5),
              "ground_tilt_not_levelled_deg": None if not_levelled is None else round(not_levelled, 5)}
    record_stage(ws, STAGE, stamp, [ws.alignment_json], time.perf_counter() - t0, counts)
    progress.update(1.0, message=f"scale {method}")
    return OrientResult(alignment, skipped=False, counts=counts)


def _floor_from_background(pts: np.ndarray, labels: np.ndarray, views: list, options: OrientOptions) -> np.ndarray:
    """``labels`` with the background points on the floor (``geometry.floor.background_floor``, up from
    the cameras' image up: a hand-held or drone capture is upright) relabelled ``FLOOR``."""
    up = camera_up(views)
    bg = np.nonzero(labels == BACKGROUND)[0]
    if up is None:
        return labels
    on = background_floor(pts[bg] @ up, np.array([v.pose.center for v in views]) @ up, options.min_surface_points)
    if on is None:
        return labels
    out = labels.copy()
    out[bg[on]] = FLOOR
    return out


def _frame(up: np.ndarray, wall_at: np.ndarray, wall_n: np.ndarray, views: list, floor_pts: np.ndarray,
           options: OrientOptions, masks: MaskViews | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """(3, 3) rotation from the sfm frame to one with ``up`` as +z and the walls along x and y (their
    local normals ``wall_n`` at ``wall_at``, then their planes; too few: the walls' foot lines in
    ``masks``, else the outline of ``floor_pts``), plan +y the wall direction the first of ``views``
    faces (none given: the smallest turn); and the feet read off the masks, in the frame it turns to
    (None when not read)."""
    tilt = rotation_to_z(up)
    lines = None
    if masks is not None and len(floor_pts) >= options.min_surface_points and \
            dominant_wall_angle(wall_n @ tilt.T, options) is None:
        lines = floor_lines(masks.rotated(views, tilt), float(np.median(floor_pts @ up)), options)
    floor_xy = (floor_pts @ tilt.T)[:, :2] if len(floor_pts) else None
    yaw = plan_yaw(wall_n @ tilt.T, first_view_heading(views, tilt), options, floor_xy,
                   lines[0] if lines else None)
    rot = rotation_about_z(-yaw) @ tilt
    if options.plan_axes_from_planes:
        rot, _ = refine_yaw(rot, wall_at, wall_n, options)
    return rot, (None if lines is None else lines[1] @ tilt @ rot.T)


def _ground_counts(ground, lowest_walls: float, factor: float, n_floor: int, options: OrientOptions) -> dict:
    """Where z = 0 came from, for the stage record: the floor points, the walls' foot in the masks
    (with how far, metres, that is from the wall points' lowest), or the wall points."""
    if n_floor >= options.min_surface_points:
        return {"from": "floor_points"}
    if ground is None:
        return {"from": "wall_points"}
    return {"from": "masks", "views": ground.views, "runs": ground.runs, "se_m": round(ground.se * factor, 5),
            "above_lowest_walls_m": round((ground.z - lowest_walls) * factor, 5)}


def _cues(ws, pts_r, labels, origin, views, rot, options: OrientOptions, n_floor: int, masks: MaskViews | None):
    """The scale cues that can be measured, one line for each asked for that cannot, and a georeference."""
    cues: list[ScaleCue] = []
    messages: list[str] = []
    georef = None
    if options.scale is not None:
        cues.append(ScaleCue("given", float(options.scale), 0.0))
    if options.door_height_m is not None:
        floor_z = origin[2] if n_floor >= options.min_surface_points else None
        cue, why = door_cue(pts_r, labels, floor_z, options.door_height_m, options,
                            masks if options.door_from_masks else None)
        if why:
            messages.append(f"door height: {why}")
        elif cue is None:
            least = (f"{options.door_min_points}, or {options.door_min_points_masked} whose top the masks read"
                     if masks is not None else f"{options.door_min_points}")
            messages.append(f"door height: no door found in {ws.cloud} ({int(np.sum(labels == DOOR))} door-labelled "
                            f"points, need a group of at least {least})")
        else:
            cues.append(cue)
    if options.ceiling_height_m is not None:
        cue, why = ceiling_cue(pts_r, labels, options.ceiling_height_m, options)
        cues += [cue] if cue else []
        messages += [why] if why else []
    needs_images = options.marker_size_m is not None or options.use_gps
    images = {f.name: f.path for f in load_frames(ws)} if needs_images and ws.frames_json.exists() else {}
    if options.marker_size_m is not None:
        cue, why = marker_cue(views, images, options.marker_size_m, options, load_distortion(ws))
        cues += [cue] if cue else []
        messages += [why] if why else []
    if options.use_gps and images:
        cue, why, georef = gps_cue(views, images, options)
        cues += [cue] if cue else []
        if why and "0 of" not in why:  # photos without any GPS are not worth a line
            messages.append(why)
    if options.metric_poses is not None:
        cue, why = metric_poses_cue(views, options.metric_poses, options)
        cues += [cue] if cue else []
        messages += [why] if why else []
    return cues, messages, georef


def _prior(pts_r, labels, origin, views, rot, options: OrientOptions, n_floor: int) -> tuple[float, str]:
    """Unscaled: rough metres per sfm unit for the metre thresholds only, and what it came from."""
    if views and n_floor >= options.min_surface_points:
        heights = np.array([(rot @ v.pose.center)[2] for v in views]) - origin[2]
        h = float(np.median(heights))
        if h > 0:
            return options.prior_camera_height_m / h, f"the cameras {options.prior_camera_height_m} m above the floor"
    cue, _ = door_cue(pts_r, labels, None, options.prior_door_height_m, replace(options, door_from_masks=False))
    if cue is not None:
        return cue.factor, f"doors {options.prior_door_height_m} m tall"
    return 1.0, "reconstruction units"


def _versions() -> dict:
    import open3d
    import scipy

    return {"numpy": np.__version__, "scipy": scipy.__version__, "open3d": open3d.__version__}


__all__ = ["OrientResult", "orient_and_scale"]
