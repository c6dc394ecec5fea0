"""Stage "cloud" for a point cloud the user brings (a laser scan, a phone or NeRF export): scan-to-BIM.

``ingest_cloud(ws, path, options, progress)`` reads ``path`` (E57, LAS/LAZ, PLY, PCD or XYZ;
``readers.py``) chunk by chunk, converts ``options.units`` to metres, and averages the points into
``options.voxel_m`` voxels as they come (``voxels.py``), so a 20 M point scan is never held at full
density; more than ``max_points`` voxels coarsen the grid once. A cloud in an arbitrary frame with
``--scale`` (``options.scale`` metres per unit) has every length option read in its units. Several scans of one E57 are merged
by their poses. A cloud without colours is drawn by its intensity (grey levels, when the file has
one: most laser scans without a camera). Labels: a ``label`` field of class ids is kept (majority per voxel); else colours
through a palette (``options.label_format``, as for masks); else geometry (``geometry.py``:
floor and ceiling from horizontal planes and the height histogram, walls from long tall vertical
planes, the rest background; the cloud must then be z up, as scanners level themselves).

Writes ``ws.cloud`` (points relative to a whole-metre origin near the cloud's minimum, so
georeferenced coordinates keep millimetres in float32; the origin is recorded), and, for a run
without images, an empty ``ws.frames_json`` and ``ws.poses_json`` with the scanner stations as
pseudo-views (``stations.py``), which the walls stage turns the walls toward and the holes method
reads occlusion from. Recorded as stage "cloud". A cloud that cannot be read, holds no points,
has labels out of range or no vertical structure, or unknown units, is an ``InputError`` naming
the file, and nothing is written.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..artifacts.cloud import LabelledCloud, write_cloud
from ..artifacts.frames import FrameList, write_frames
from ..artifacts.sfm import write_views
from ..errors import InputError
from ..labels import CLASS_NAMES, FLOOR, WALL, palette_for
from ..options import in_world_units
from ..options.ingest import UNITS, IngestOptions
from ..progress import Progress
from ..stages import file_signature, fingerprint, is_fresh, read_record, record_stage
from ..workspace import Workspace
from .external import labels_from_colours
from .geometry import label_by_geometry
from .readers import FORMATS, open_source
from .stations import exterior_stations, station_views
from .voxels import VoxelGrid, coarsen, grey_from_intensity

STAGE = "cloud"
MAX_CLASS_ID = max(CLASS_NAMES)


@dataclass
class IngestResult:
    points_read: int
    points: int
    voxel_m: float
    labels_from: str
    """``property`` (the file's label field), ``palette`` (colours) or ``geometry``."""
    label_counts: dict
    stations: int
    messages: list = field(default_factory=list)
    skipped: bool = False
    seconds: float = 0.0


def check_units(units: str) -> float:
    if units not in UNITS:
        raise InputError(f"--units: unknown unit {units!r} (one of {', '.join(UNITS)})")
    return UNITS[units]


def ingest_cloud(ws: Workspace, path, options: IngestOptions = IngestOptions(), progress: Progress | None = None,
                 views: bool = True) -> IngestResult:
    """Write ``path`` as ``ws.cloud`` (and, with ``views``, frames.json and poses.json); see the module."""
    t0 = time.perf_counter()
    progress = progress or Progress()
    factor = check_units(options.units)
    given = options  # in metres: the fingerprint's
    # Every length option in the cloud's own units when --scale says a unit is not a metre.
    metres_per_unit = options.scale or 1.0
    options = in_world_units(options, metres_per_unit)
    path = Path(path).expanduser().resolve()
    if not path.is_file():
        raise InputError(f"{path}: no such point cloud file")
    if path.suffix.lower() not in FORMATS:
        raise InputError(f"{path}: unknown point cloud format {path.suffix!r} (E57, LAS, LAZ, PLY, PCD or XYZ)")
    outputs = [ws.cloud] + ([ws.frames_json, ws.poses_json] if views else [])
    stamp = fingerprint(given, [path], _versions())
    stamp["views"] = views
    rec = read_record(ws, STAGE)
    if is_fresh(ws, STAGE, stamp, outputs) and rec and rec["counts"].get("cloud") == file_signature(ws.cloud):
        c = rec["counts"]
        return IngestResult(int(c["points_read"]), int(c["points"]), float(c["voxel_m"]), c["labels_from"],
                            dict(c["labels"]), int(c["stations"]), list(c.get("messages", [])), True,
                            time.perf_counter() - t0)

    src = open_source(path)
    grid = VoxelGrid(options.voxel_m, src.has_labels, str(path))
    dropped = 0
    for chunk in src.chunks(options.chunk_points):
        pts = chunk.points * factor
        finite = np.all(np.isfinite(pts), axis=1)
        dropped += int((~finite).sum())
        labels = chunk.labels
        if labels is not None and len(labels) and (labels.min() < 0 or labels.max() > MAX_CLASS_ID):
            raise InputError(f"{path}: label values {int(labels.min())}..{int(labels.max())}, "
                             f"but class ids are 0..{MAX_CLASS_ID}")
        sub = (lambda a: None if a is None else a[finite])
        grid.add(pts[finite], sub(chunk.colors), sub(labels), sub(chunk.confidence),
                 intensity=None if src.has_colors else sub(chunk.intensity))
        progress.update(0.6 * (grid.points_read + dropped) / src.count if src.count else 0.3,
                        message=f"read {grid.points_read + dropped:,} points")
    if len(grid) == 0:
        raise InputError(f"{path}: the point cloud has no points" + (f" ({dropped} NaN or infinite)" if dropped else ""))
    pts, cols, labels, conf, counts = grid.result()
    colours_from = "file" if src.has_colors else "none"
    if not src.has_colors and grid.with_intensity:
        cols, colours_from = grey_from_intensity(grid.mean_intensity()), "intensity"
    points_read, origin = grid.points_read, grid.origin.copy()
    del grid  # its table is as large as the result again, and coarsening needs as much once more
    voxel = options.voxel_m
    if len(pts) > options.max_points:
        voxel = options.voxel_m * math.sqrt(len(pts) / options.max_points) * 1.05
        pts, cols, labels, conf, counts = coarsen(pts, cols, labels, conf, counts, voxel, src.has_labels)
    pts = pts - origin
    stations = [np.asarray(s, float) * factor - origin for s in src.stations]
    messages = [f"{dropped} points with NaN or infinite coordinates were left out"] if dropped else []

    progress.update(0.65, message="labels")
    floor_z = ceiling_z = None
    if src.has_labels:
        source = "property"
    else:
        palette = palette_for(options.label_format)
        if palette is not None and not src.has_colors:
            raise InputError(f"{path}: --labels {options.label_format} reads the labels from colours, "
                             "but the cloud has none")
        if palette is not None:
            labels, conf = labels_from_colours(cols, palette, options.palette_tolerance)
            source = "palette"
        else:
            geo = label_by_geometry(pts, options, lambda f, m: progress.update(0.65 + 0.3 * f, message=m))
            labels, conf, floor_z, ceiling_z = geo.labels, geo.confidence, geo.floor_z, geo.ceiling_z
            source = "geometry"
    n_wall = int(np.sum(labels == WALL))
    if n_wall < options.min_wall_points:
        why = ("no vertical structure: no vertical plane at least "
               f"{options.wall_min_length_m} m long and {options.wall_min_height_m} m tall"
               if source == "geometry" else f"only {n_wall} wall-labelled points")
        raise InputError(f"{path}: {why} (need {options.min_wall_points} wall points; is it a building, "
                         "z up, in the --units given?)")
    if source != "property":
        messages += _plausibility(floor_z, ceiling_z, options, metres_per_unit)
    prefix = "station"
    if views and not stations:
        prefix = "pseudo"
        fz = floor_z if floor_z is not None else (float(np.median(pts[labels == FLOOR, 2]))
                                                  if np.any(labels == FLOOR) else None)
        stations = exterior_stations(pts, labels, options.exterior_share, fz)
        if stations:
            messages.append(f"no scanner positions: an exterior scan, seen from {len(stations)} pseudo-stations around it")

    cloud = LabelledCloud(pts, cols, labels.astype(np.uint8), np.clip(conf, 0, 1).astype(np.float32))
    write_cloud(ws.cloud, cloud)
    if views:
        write_frames(ws, FrameList([], str(path), "cloud", None, None))
        write_views(ws, station_views(stations, prefix), {})
    label_counts = {CLASS_NAMES[c]: int(np.sum(labels == c)) for c in sorted(CLASS_NAMES)}
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, stamp, outputs, seconds,
                 {"points_read": int(points_read), "points": len(pts),
                  "voxel_m": round(voxel * metres_per_unit, 6),
                  "labels_from": source, "colours_from": colours_from, "labels": label_counts, "stations": len(stations),
                  "origin": origin.tolist(), "units": options.units, "source": str(path),
                  "format": src.kind, "messages": messages, "cloud": file_signature(ws.cloud)})
    progress.update(1.0, message=f"{len(pts):,} points ({source} labels)")
    return IngestResult(int(points_read), len(pts), voxel * metres_per_unit, source, label_counts,
                        len(stations), messages, False, seconds)


def _plausibility(floor_z, ceiling_z, options: IngestOptions, metres_per_unit: float = 1.0) -> list[str]:
    if floor_z is None or ceiling_z is None:
        return []
    h = (ceiling_z - floor_z) * metres_per_unit
    lo, hi = options.plausible_storey_m
    if lo <= h <= hi:
        return []
    given = f"--units {options.units}" + (f" and --scale {metres_per_unit:g}" if metres_per_unit != 1.0 else "")
    return [f"implausible: the floor-to-ceiling height is {h:.2f} m in {given} "
            f"(expected {lo:g}-{hi:g} m); are the units right?"]


def _versions() -> dict:
    import open3d

    return {"numpy": np.__version__, "open3d": open3d.__version__}


__all__ = ["IngestResult", "check_units", "ingest_cloud"]
