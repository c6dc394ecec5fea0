"""Stage "layout": storeys, rooms and which storey each wall, window and door is on.

``arrange_layout(ws, options)`` reads the walls (``walls.json``), the openings (``openings.json``) and
the labelled cloud in the world frame, and writes ``ws.layout_json`` (``artifacts.layout``), which the
export stage turns into bim.json 1.1's ``levels``, ``rooms`` and ``level_id``:

* **Capture side.** The walls' normals point toward the cameras: into the rooms for an interior, out
  of the building for an exterior. Each wall votes by its length, "inside" when its normal points
  toward the walls' middle.
* **Storeys.** An interior is one storey: its floor at the walls' median base, its height the walls'
  median height. An exterior's storeys come from its rows of windows: window centres gather in rows
  (a gap of more than ``row_gap_m`` between heights starts a new row); rows evenly spaced (within
  ``row_tolerance_m`` of a period fitted to them) are storeys. Each floor stands above the one below
  by the median rise of the windows stacked over a window of the row below (``_stacked_rise``), else
  by the period; the first at the walls' median base, the top storey up to the walls' top (their
  median by length, ``walls_top``). Without regular rows it is one storey.
* **Walls per storey.** A wall spanning several storeys becomes one wall per storey (ids ``w3``,
  ``w3-2``, ``w3-3`` ...), each opening hosted on the piece that holds its centre; every wall and
  opening gets the ``level_id`` of the storey it is on.
* **Rooms** (interiors): the plan drawn on a ``room_cell_m`` grid, each wall as the band between its
  face and its other face (a line where only one face was seen), the face lines grown by
  ``room_gap_m`` at both ends so corners close; every enclosed region of at least ``room_min_area_m2``
  is a room: its outline traced, each edge snapped onto the face line it runs along, counter-clockwise,
  with its area, height and the walls that bound it.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, replace

import numpy as np

from .artifacts import require
from .artifacts.layout import Layout, write_layout
from .artifacts.openings import load_openings
from .artifacts.walls import Wall, load_dropped, load_walls
from .errors import StageError
from .geometry.plan import Grid, polygon_area, snap_outline
from .geometry.robust import weighted_median
from .options import LayoutOptions
from .progress import Progress
from .stages import fingerprint, is_fresh, record_stage
from .workspace import Workspace

STAGE = "layout"


@dataclass
class LayoutResult:
    layout: Layout
    skipped: bool = False
    seconds: float = 0.0


def arrange_layout(ws: Workspace, options: LayoutOptions = LayoutOptions(),
                   progress: Progress | None = None) -> LayoutResult:
    """Storeys, walls per storey, rooms; write ``ws.layout_json`` (see the module docstring)."""
    from .artifacts.layout import load_layout

    t0 = time.perf_counter()
    progress = progress or Progress()
    inputs = [require(ws.walls_json, "walls"), require(ws.openings_json, "openings")]
    stamp = fingerprint(options, inputs, {"numpy": np.__version__})
    if is_fresh(ws, STAGE, stamp, [ws.layout_json]):
        return LayoutResult(load_layout(ws), True, time.perf_counter() - t0)
    walls = load_walls(ws)
    if not walls:
        raise StageError(STAGE, f"{ws.walls_json} lists no walls")
    openings = load_openings(ws)
    interior = capture_side(walls) == "interior"
    progress.update(0.2, message="storeys")
    levels = interior_level(walls) if interior else storeys(walls, openings.windows, options)
    wall_dicts, windows, doors = split_by_storey(walls, openings.windows, openings.doors, levels)
    progress.update(0.6, message="rooms")
    rooms = find_rooms(walls, levels[0], options) if interior else []
    layout = Layout("interior" if interior else "exterior", levels, rooms, wall_dicts, windows, doors,
                    load_dropped(ws))
    write_layout(ws, layout)
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, stamp, [ws.layout_json], seconds,
                 {"capture": layout.capture, "levels": len(levels), "rooms": len(rooms), "walls": len(wall_dicts)})
    progress.update(1.0, message=f"{len(levels)} storeys, {len(rooms)} rooms")
    return LayoutResult(layout, False, seconds)


def capture_side(walls: list[Wall]) -> str:
    """``interior`` when the walls' normals point (length-weighted) toward their middle, else ``exterior``."""
    mids = np.array([(np.array(w.start) + np.array(w.end)) / 2.0 for w in walls])
    lengths = np.array([w.length for w in walls])
    centre = (mids * lengths[:, None]).sum(axis=0) / lengths.sum()
    vote = sum(L * float(np.sign(np.array(w.normal) @ (centre - m))) for w, m, L in zip(walls, mids, lengths))
    return "interior" if vote > 0 else "exterior"


def interior_level(walls: list[Wall]) -> list[dict]:
    base = float(np.median([w.base_z for w in walls]))
    top = float(np.median([w.base_z + w.height for w in walls]))
    return [{"id": "L1", "name": "Level 1", "elevation": round(base, 4), "height": round(top - base, 4)}]


def storeys(walls: list[Wall], windows: list[dict], options: LayoutOptions) -> list[dict]:
    """The storeys of an exterior from its rows of windows (see the module docstring)."""
    ground = float(np.median([w.base_z for w in walls]))
    rows: list[list[dict]] = []
    for o in sorted(windows, key=lambda o: float(o["center"][2])):
        if rows and float(o["center"][2]) - float(rows[-1][-1]["center"][2]) <= options.row_gap_m:
            rows[-1].append(o)
        else:
            rows.append([o])
    rows = [r for r in rows if len(r) >= options.row_min_windows]
    centres = np.array([float(np.median([o["center"][2] for o in r])) for r in rows])
    if len(centres) >= 2:
        k = np.arange(len(centres))
        period, first = np.polyfit(k, centres, 1)
        if period > 2.0 and np.all(np.abs(first + period * k - centres) <= options.row_tolerance_m):
            floors = [ground]
            for below, above in zip(rows, rows[1:]):
                floors.append(floors[-1] + (_stacked_rise(below, above) or period))
            floors.append(walls_top(walls, floors[-1]))
            return [{"id": f"L{i + 1}", "name": f"Level {i + 1}", "elevation": round(floors[i], 4),
                     "height": round(floors[i + 1] - floors[i], 4)} for i in range(len(centres))]
    return [{"id": "L1", "name": "Level 1", "elevation": round(ground, 4),
             "height": round(walls_top(walls, ground) - ground, 4)}]


def _stacked_rise(below: list[dict], above: list[dict]) -> float | None:
    """How far one row of windows stands above the one below, metres: the median rise of the windows
    directly above one below (the same wall, their centres within half the narrower's width in
    plan); None when no window is.

    Not the rows' median heights: a house's windows differ in size from wall to wall, and the median
    of each row fell on a different wall's window: seed 130's house had its second storey 3.0 cm
    high that way, while every window stacked over another rose by its storey's 2.890 m to 3 mm.
    """
    rises = []
    for a in above:
        for b in below:
            apart = math.dist(a["center"][:2], b["center"][:2])
            if a.get("host_wall_id") == b.get("host_wall_id") and apart <= 0.5 * min(a["width"], b["width"]):
                rises.append(float(a["center"][2]) - float(b["center"][2]))
    return float(np.median(rises)) if rises else None


def walls_top(walls: list[Wall], floor_z: float) -> float:
    """Where the top storey ends: the walls' tops that rise above its floor ``floor_z``, their median
    by wall length (metres, world z). Not the highest top: each top errs upward where a mask joins
    a few pixels of sky to the wall, and the highest of a house's walls carried its worst error into
    the storey (5.7 cm on a noisy house); a lower annex's walls, below the top floor, have no say."""
    tops = np.array([w.base_z + w.height for w in walls])
    lengths = np.array([w.length for w in walls])
    above = tops > floor_z
    if not above.any():
        return float(tops.max())
    return weighted_median(tops[above], lengths[above])


def _level_of(z: float, levels: list[dict]) -> dict:
    for lv in reversed(levels):
        if z >= lv["elevation"] - 1e-6:
            return lv
    return levels[0]


def split_by_storey(walls: list[Wall], windows: list[dict], doors: list[dict],
                    levels: list[dict]) -> tuple[list[dict], list[dict], list[dict]]:
    """Walls cut at the storeys' floors (as walls.json dicts with ``level_id``), and the windows and
    doors moved onto the piece that holds their centre, with its ``level_id``."""
    pieces: list[tuple[Wall, str]] = []
    piece_of: dict[str, list[tuple[float, float, str]]] = {}
    for w in walls:
        top = w.base_z + w.height
        cuts = [lv for lv in levels if w.base_z - 0.05 < lv["elevation"] + lv["height"] and lv["elevation"] < top - 0.05]
        if len(cuts) <= 1:
            lv = cuts[0] if cuts else _level_of(w.base_z, levels)
            pieces.append((w, lv["id"]))
            piece_of[w.id] = [(-math.inf, math.inf, w.id)]
            continue
        piece_of[w.id] = []
        for k, lv in enumerate(cuts):
            z0 = max(w.base_z, lv["elevation"]) if k else w.base_z
            z1 = min(top, lv["elevation"] + lv["height"]) if k < len(cuts) - 1 else top
            pid = w.id if k == 0 else f"{w.id}-{k + 1}"
            pieces.append((replace(w, id=pid, base_z=z0, height=z1 - z0), lv["id"]))
            piece_of[w.id].append((z0, z1, pid))
    level_id = {w.id: lid for w, lid in pieces}
    out_walls = [{**w.to_dict(), "level_id": lid} for w, lid in pieces]

    def rehost(items):
        out = []
        for o in items:
            z = float(o["center"][2])
            spans = piece_of.get(o["host_wall_id"], [(-math.inf, math.inf, o["host_wall_id"])])
            host = next((pid for z0, z1, pid in spans if z0 - 1e-6 <= z < z1), spans[-1][2])
            out.append({**o, "host_wall_id": host, "level_id": level_id.get(host, _level_of(z, levels)["id"])})
        return out

    return out_walls, rehost(windows), rehost(doors)


def _bands(walls: list[Wall], gap: float):
    """Each wall as a plan polygon: its face line (grown by ``gap`` at both ends) to its other face,
    or None for a wall seen from one side only; and the lines the room outlines snap to."""
    polys, starts, ends = [], [], []
    for w in walls:
        a, b = np.array(w.start), np.array(w.end)
        d = (b - a) / w.length
        a, b = a - gap * d, b + gap * d
        starts.append(a)
        ends.append(b)
        if w.thickness:
            back = -np.array(w.normal) * w.thickness
            polys.append(np.array([a, b, b + back, a + back]))
            starts.append(a + back)
            ends.append(b + back)
        else:
            polys.append(None)
    return polys, np.array(starts), np.array(ends)


def find_rooms(walls: list[Wall], level: dict, options: LayoutOptions) -> list[dict]:
    """The rooms the walls enclose (see the module docstring), counter-clockwise, with areas and walls."""
    import cv2

    polys, starts, ends = _bands(walls, options.room_gap_m)
    allp = np.vstack([starts, ends])
    grid = Grid.covering(allp.min(axis=0), allp.max(axis=0), options.room_cell_m, 20_000_000)
    img = np.zeros((grid.rows, grid.cols), np.uint8)
    shift = 4
    for w, poly in zip(walls, polys):
        if poly is not None:
            pix = np.round(grid.to_pixel(poly) * (1 << shift)).astype(np.int32)
            cv2.fillPoly(img, [pix], 1, cv2.LINE_8, shift)
        else:
            a, b = np.array(w.start), np.array(w.end)
            d = (b - a) / w.length
            p = np.round(grid.to_pixel(np.array([a - options.room_gap_m * d, b + options.room_gap_m * d]))
                         * (1 << shift)).astype(np.int64)
            cv2.line(img, (int(p[0, 0]), int(p[0, 1])), (int(p[1, 0]), int(p[1, 1])), 1, 1, cv2.LINE_8, shift)
    flood = np.zeros((grid.rows + 2, grid.cols + 2), np.uint8)
    cv2.floodFill(img, flood, (0, 0), 2, flags=4)
    count, comp = cv2.connectedComponents((img == 0).astype(np.uint8), connectivity=4)
    snap_m = max(0.03, 3.0 * grid.cell_m)
    rooms = []
    for c in range(1, count):
        region = (comp == c).astype(np.uint8)
        # Grown by a cell, the region reaches the face lines it is drawn against.
        region = cv2.dilate(region, np.ones((3, 3), np.uint8)) & (img != 2).astype(np.uint8)
        contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        if not contours:
            continue
        c_max = max(contours, key=len)
        poly = grid.to_metres(cv2.approxPolyDP(c_max, 1.5, True).reshape(-1, 2).astype(float))
        if len(poly) < 3 or polygon_area(poly) < options.room_min_area_m2:
            continue
        poly = snap_outline(poly, starts, ends, options.room_gap_m, snap_m, 10.0)
        x, y = poly[:, 0], poly[:, 1]
        if float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 0:
            poly = poly[::-1]
        rooms.append({"polygon": poly, "walls": _bounding(poly, walls, snap_m)})
    rooms.sort(key=lambda r: (round(float(r["polygon"][:, 1].mean()), 3), round(float(r["polygon"][:, 0].mean()), 3)))
    out = []
    for k, r in enumerate(rooms):
        poly = r["polygon"]
        out.append({"id": f"R{k + 1}", "level_id": level["id"],
                    "polygon": [[round(float(px), 4), round(float(py), 4)] for px, py in poly],
                    "height": level["height"], "area": round(abs(polygon_area(poly)), 4),
                    "wall_ids": r["walls"]})
    return out


def _bounding(poly: np.ndarray, walls: list[Wall], tol: float) -> list[str]:
    """Ids of the walls one of whose faces an edge of the outline runs along."""
    ids = []
    for w in walls:
        a, b = np.array(w.start), np.array(w.end)
        d = (b - a) / w.length
        n = np.array(w.normal)
        offsets = [0.0] + ([-w.thickness] if w.thickness else [])
        for k in range(len(poly)):
            p, q = poly[k], poly[(k + 1) % len(poly)]
            e = q - p
            if np.linalg.norm(e) < 1e-9 or abs(float(e @ d)) < 0.98 * float(np.linalg.norm(e)):
                continue
            m = 0.5 * (p + q)
            if any(abs(float((m - a) @ n) - off) <= tol for off in offsets):
                s = float((m - a) @ d)
                if -tol <= s <= w.length + tol:
                    ids.append(w.id)
                    break
    return sorted(set(ids), key=lambda i: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", i)])
