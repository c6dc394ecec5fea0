"""``walls.json``: the measured wall faces, world frame, metres, z up (written by stage "walls")::

    {"frame": "world", "units": "m", "walls": [{"id": "w0", "start": [x, y], "end": [x, y],
      "normal": [nx, ny], "base_z": z, "height": h, "confidence": 0..1, "inlier_count": n,
      "plane": [a, b, c, d], "thickness": t (optional), "sources": ["points", "floor_line",
      "ceiling_line"] (what measured it), "views": n (views whose masks showed its foot or head),
      "offset_se": metres (the face line's standard error across it), "height_from": "ceiling_line" |
      "ceiling" | "points" | "sky" | "wall_top" | "ceiling_lines" (optional)}, ...],
     "dropped": [{"start": [x, y], "end": [x, y], "reason": "..."}, ...],
     "fusion": [{"wall": id, ...}, ...] (optional: walls measured by points and masks, which won and why)}

``start``/``end`` are the ends of the measured face line, ``normal`` (unit, plan) points from the
face toward the cameras that saw it and is on the left of start -> end (an interior room's walls
run counter-clockwise), ``plane`` is ``a x + b y + c z + d = 0`` with (a, b, c) that normal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..atomic import write_json
from ..workspace import Workspace
from . import invalid, read_json

PRODUCER = "walls"


@dataclass(frozen=True)
class Wall:
    """One measured wall face, world frame, metres, z up (see the module docstring)."""

    id: str
    start: tuple[float, float]
    end: tuple[float, float]
    normal: tuple[float, float]
    base_z: float
    height: float
    confidence: float
    inlier_count: int
    plane: tuple[float, float, float, float]
    thickness: float | None = None
    """Metres from the face back to the other face when both were seen (or a default was given)."""
    sources: tuple[str, ...] = ()
    """What measured the face: ``points``, ``floor_line``, ``ceiling_line`` (empty: not recorded)."""
    views: int = 0
    """Views whose label masks showed the wall's foot or head (0: none, or not counted)."""
    offset_se: float | None = None
    """Standard error of the face line across it, metres."""
    height_from: str | None = None
    """Where the top came from: ``ceiling_line``, ``ceiling`` (the ceiling plane or the ceiling points
    beside it), ``points``, ``sky`` (the wall's top edge against the background in the masks: an
    exterior wall), ``wall_top`` (the highest wall pixels seen: a lower bound), ``ceiling_lines`` (the
    ceiling lines of the other walls of its storey, ``walls.measure.shared_ceiling``)."""

    @property
    def length(self) -> float:
        return float(math.dist(self.start, self.end))

    def to_dict(self) -> dict:
        out = {"id": self.id, "start": [float(v) for v in self.start], "end": [float(v) for v in self.end],
               "normal": [float(v) for v in self.normal], "base_z": float(self.base_z),
               "height": float(self.height), "confidence": float(self.confidence),
               "inlier_count": int(self.inlier_count), "plane": [float(v) for v in self.plane]}
        if self.thickness is not None:
            out["thickness"] = float(self.thickness)
        if self.sources:
            out["sources"] = list(self.sources)
            out["views"] = int(self.views)
        if self.offset_se is not None:
            out["offset_se"] = float(self.offset_se)
        if self.height_from is not None:
            out["height_from"] = self.height_from
        return out

    @staticmethod
    def from_dict(d: dict) -> "Wall":
        return Wall(str(d["id"]), tuple(float(v) for v in d["start"][:2]), tuple(float(v) for v in d["end"][:2]),
                    tuple(float(v) for v in d["normal"][:2]), float(d["base_z"]), float(d["height"]),
                    float(d["confidence"]), int(d.get("inlier_count", 0)),
                    tuple(float(v) for v in d.get("plane", [d["normal"][0], d["normal"][1], 0.0, 0.0])),
                    float(d["thickness"]) if d.get("thickness") is not None else None,
                    tuple(str(v) for v in d.get("sources", ())), int(d.get("views", 0)),
                    float(d["offset_se"]) if d.get("offset_se") is not None else None,
                    str(d["height_from"]) if d.get("height_from") is not None else None)


def write_walls(ws: Workspace, walls: list[Wall], dropped: list[dict] | None = None,
                fusion: list[dict] | None = None, floor_lines: list[dict] | None = None) -> None:
    """``walls``, the faces the layout rules dropped (``{"start", "end", "reason"}``), where points and
    masks both measured a wall how they were combined, and the floor-line observations of the masks
    (``{"view", "start", "end"}``: one straight wall-floor contact of one view, plan metres, world
    frame), in ``ws.walls_json``."""
    doc = {"frame": "world", "units": "m", "walls": [w.to_dict() for w in walls], "dropped": list(dropped or [])}
    if fusion:
        doc["fusion"] = list(fusion)
    if floor_lines:
        doc["floor_lines"] = list(floor_lines)
    write_json(ws.walls_json, doc)


def load_floor_lines(ws: Workspace) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The masks' floor-line observations of ``ws.walls_json`` as plan segments (metres, world frame);
    none when the walls came from points alone."""
    doc = read_json(ws.walls_json, PRODUCER, "wall list")
    try:
        return [((float(d["start"][0]), float(d["start"][1])), (float(d["end"][0]), float(d["end"][1])))
                for d in doc.get("floor_lines", [])]
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise invalid(ws.walls_json, PRODUCER, "wall list", exc) from exc


def load_fusion(ws: Workspace) -> list[dict]:
    """Where points and masks both measured a wall: their offsets, errors and which was kept."""
    return list(read_json(ws.walls_json, PRODUCER, "wall list").get("fusion", []))


def load_dropped(ws: Workspace) -> list[dict]:
    """The faces the walls stage dropped, and why."""
    return list(read_json(ws.walls_json, PRODUCER, "wall list").get("dropped", []))


def load_walls(ws: Workspace) -> list[Wall]:
    """The walls of ``ws.walls_json``, in their file order (ids w0, w1, ...)."""
    doc = read_json(ws.walls_json, PRODUCER, "wall list")
    try:
        return [Wall.from_dict(d) for d in doc["walls"]]
    except (ValueError, KeyError, TypeError, IndexError) as exc:
        raise invalid(ws.walls_json, PRODUCER, "wall list", exc) from exc
