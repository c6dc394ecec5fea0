"""Stage "openings": windows and doors in the world frame (metres, z up), each on its host wall.

``extract_openings(ws, options)`` reads ``ws.walls_json`` and ``ws.alignment_json`` and, by
``OpeningOptions.method``, either

* ``dbscan`` (the paper, section 3.2.4): the window (label 2) and door (label 3) points of
  ``ws.cloud``, moved to the world frame, are clustered with DBSCAN (open3d); each cluster becomes a
  box in its host wall's coordinates: width along the wall, height in z, depth across (from the face
  back to the deepest points). A sparse SfM cloud holds tens of points per window where the paper's
  NeRF cloud held thousands, so the core sizes default far below the paper's 60 and 25 points, and
  the extent of the points is widened by the unbiased range factor (n + 1) / (n - 1) because
  scattered points never reach the true edges; or
* ``lift`` (default): every view's window and door mask components (``ws.mask_path``,
  ``cv2.connectedComponentsWithStats``) are lifted onto a wall's face plane by intersecting the
  pixel rays with it. The wall is the first face the component's centre ray meets in front of the
  camera, from the face's front side, within the wall's extent (else within ``wall_extent_margin_m``
  of it), so an opening seen past a nearer wall is not put on it. Each
  component becomes a rectangle in wall coordinates (u along the wall from ``start``, z). Rectangles
  of one class on one wall that overlap are one opening; it needs ``min_views`` views, and each of
  its four edges is the robust mean (Tukey's biweight) over the views that saw that edge. A
  component cut by the image border is a partial view: its edges along the cut are not measured
  and are left out of the means (the view still counts as support). Confidence is the share of the views that should
  have seen the opening (its centre projects into the image, unoccluded) that did. Masks say
  nothing about the recess, so when ``ws.cloud`` exists the depth is measured from the labelled
  points of the opening's class inside its rectangle (``lift_depth_from_cloud``), weighed with the
  recess of its wall's other openings of the kind (``wall_depth_prior``, ``boxes.pooled_depths``).

Then every ``dbscan`` cluster gets a host wall by perpendicular distance to the face planes, among
the walls whose extent (plus ``wall_extent_margin_m``) holds its centroid; one farther than
``max_host_distance_m`` from every wall is dropped and listed with the reason (a ``lift`` opening
lies on its wall's face by construction; mask components whose ray meets no wall are counted in
``dropped``, and so are openings seen in fewer than ``min_views`` views or in less than
``min_view_fraction`` of the views that show their place: false blobs of imperfect masks). ``center`` is the centre of the opening's box,
which spans from the wall face back by ``depth`` (``center = face point - normal * depth / 2``);
without a measured depth (flush, or too few points) ``depth`` is left out and ``center`` lies on
the face. Writes ``ws.openings_json`` (``artifacts.openings``). Each opening's id is its host
wall's and its place among that wall's openings of its kind (``opening_ids``).

The package: ``wall_face.py`` (a wall's face as a plane, rays onto it, hosting), ``boxes.py`` (an
opening's box in wall coordinates), ``dbscan.py`` and ``lift.py`` (the two methods), ``grouping.py``
(the views' rectangles of one opening grouped).
"""


from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..artifacts import require
from ..artifacts.alignment import load_alignment
from ..artifacts.openings import Openings, load_openings, write_openings
from ..artifacts.walls import load_walls
from ..errors import InputError, StageError
from ..options import OpeningOptions, in_world_units
from ..progress import Progress
from ..stages import fingerprint, is_fresh, record_stage
from ..workspace import Workspace
from .boxes import ID_PREFIX, on_floor
from .dbscan import dbscan_openings
from .lift import lift_openings
from .wall_face import WallFace

STAGE = "openings"


@dataclass
class OpeningsResult:
    windows: list[dict]
    doors: list[dict]
    dropped: list[dict]
    method: str
    skipped: bool = False
    seconds: float = 0.0
    counts: dict = field(default_factory=dict)


def extract_openings(ws: Workspace, options: OpeningOptions = OpeningOptions(),
                     progress: Progress | None = None) -> OpeningsResult:
    """Find the windows and doors, host them on walls and write ``ws.openings_json``."""
    t0 = time.perf_counter()
    progress = progress or Progress()
    if options.method not in ("dbscan", "lift", "holes"):
        raise InputError(f"openings: unknown method {options.method!r} (dbscan, lift or holes)")
    inputs = [require(ws.walls_json, "walls"), require(ws.alignment_json, "orient")]
    if options.method == "dbscan":
        inputs.append(require(ws.cloud, "cloud"))
    elif options.method == "holes":  # holes.py; the stations' views when there are any
        inputs += [require(ws.cloud, "cloud")] + ([ws.poses_json] if ws.poses_json.exists() else [])
    else:
        inputs.append(require(ws.poses_json, "poses"))
        if options.lift_depth_from_cloud and ws.cloud.exists():
            inputs.append(ws.cloud)
        inputs += sorted(ws.masks.glob("*.png")) if ws.masks.is_dir() else []
    stamp = fingerprint(options, inputs, _versions(options.method))
    if is_fresh(ws, STAGE, stamp, [ws.openings_json]):
        done = load_openings(ws)
        return OpeningsResult(done.windows, done.doors, done.dropped, done.method, True, time.perf_counter() - t0)

    options = in_world_units(options, load_alignment(ws).threshold_metres_per_unit)  # see walls
    walls = [WallFace.from_wall(w) for w in load_walls(ws)]
    if not walls:
        raise StageError(STAGE, f"{ws.walls_json} lists no walls; openings need host walls")
    if options.method == "dbscan":
        found, dropped = dbscan_openings(ws, walls, options, progress)
    elif options.method == "holes":
        from .holes import hole_openings

        found, dropped = hole_openings(ws, walls, options, progress)
    else:
        found, dropped = lift_openings(ws, walls, options, progress)

    faces = {w.id: w for w in walls}
    found = [on_floor(op, faces[op["host_wall_id"]], options) if op.get("host_wall_id") in faces else op for op in found]
    by_kind = {"window": [], "door": []}
    for op in opening_ids(reading_order(found, [w.id for w in walls])):
        by_kind[op.pop("kind")].append(op)
    write_openings(ws, Openings(options.method, by_kind["window"], by_kind["door"], dropped))
    counts = {"windows": len(by_kind["window"]), "doors": len(by_kind["door"]), "dropped": len(dropped)}
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, stamp, [ws.openings_json], seconds, counts)
    return OpeningsResult(by_kind["window"], by_kind["door"], dropped, options.method, False, seconds, counts)


def _versions(method: str) -> dict:
    import cv2

    out = {"numpy": np.__version__, "opencv": cv2.__version__}
    if method == "dbscan":
        import open3d

        out["open3d"] = open3d.__version__
    return out


__all__ = ["OpeningsResult", "WallFace", "extract_openings"]


def opening_ids(ordered: list[dict]) -> list[dict]:
    """Each opening (in ``reading_order``) with its id first: its host wall's id, its kind's prefix
    and its place among that wall's openings of the kind (``w3-win0``, ``w3-win1``, ``w0-door0``).

    Counted over the whole model (``win0`` ... ``win28``), one window more or fewer on one wall
    renumbered every window after it: 25 of 33 walls and openings of the Sceaux photos changed ids
    between two seeds' runs for one window more on the first wall. A modeller's Revit elements keep
    these ids (``image2bim_id``), so they should change only where the model did."""
    count: dict[tuple[str, str], int] = {}
    out = []
    for op in ordered:
        key = (op["host_wall_id"], op["kind"])
        count[key] = count.get(key, -1) + 1
        out.append({"id": f"{key[0]}-{ID_PREFIX[key[1]]}{count[key]}", **op})
    return out


def reading_order(found: list[dict], wall_ids: list[str]) -> list[dict]:
    """Openings in the order their ids count: by host wall (``wall_ids``' order), then on each wall
    in rows from the bottom, each row along the wall (``u_range`` from the wall's start).

    A row is the openings whose middle height lies within half the row's first opening's height of
    its middle (windows of one storey, a door beside them). Sorting along the wall first, as this
    did, let a millimetre decide between the windows of one column, one above the other, and
    renumbered a facade's windows between two seeds' runs (126 of 164, the repeat bench, seed 104)."""
    order = {w: i for i, w in enumerate(wall_ids)}
    out = []
    for host in sorted({o["host_wall_id"] for o in found}, key=lambda h: order[h]):
        rest = sorted((o for o in found if o["host_wall_id"] == host), key=lambda o: sum(o["z_range"]))
        while rest:
            first = rest[0]
            mid, half = 0.5 * sum(first["z_range"]), 0.5 * (first["z_range"][1] - first["z_range"][0])
            row = [o for o in rest if 0.5 * sum(o["z_range"]) - mid <= half]
            out += sorted(row, key=lambda o: (o["u_range"][0], o["z_range"][0]))
            rest = rest[len(row):]
    return out

