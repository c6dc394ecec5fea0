"""``openings.json``: windows and doors on their host walls, world frame, metres (stage "openings")::

    {"method": "lift", "windows": [{"id": "w0-win0", "host_wall_id": "w0", "center": [x, y, z],
      "width": m, "height": m, "depth": m (optional), "confidence": 0..1, "u_range": [u0, u1],
      "z_range": [z0, z1], "views": n | "points": n}, ...], "doors": [... "w1-door0" ...],
     "dropped": [{"kind": "window", "reason": "...", "center": [x, y, z] | null, ...}]}

``center`` is the centre of the opening's box, which spans from the wall face back by ``depth``
(``center = face point - normal * depth / 2``); without a measured depth ``center`` lies on the face.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..atomic import write_json
from ..workspace import Workspace
from . import invalid, read_json

PRODUCER = "openings"


@dataclass
class Openings:
    """The content of ``openings.json``: plain dicts as above, one list per kind."""

    method: str
    windows: list[dict] = field(default_factory=list)
    doors: list[dict] = field(default_factory=list)
    dropped: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"method": self.method, "windows": self.windows, "doors": self.doors, "dropped": self.dropped}


def write_openings(ws: Workspace, openings: Openings) -> None:
    write_json(ws.openings_json, openings.to_dict())


def load_openings(ws: Workspace) -> Openings:
    doc = read_json(ws.openings_json, PRODUCER, "openings file")
    try:
        return Openings(str(doc["method"]), list(doc["windows"]), list(doc["doors"]), list(doc.get("dropped", [])))
    except (KeyError, TypeError) as exc:
        raise invalid(ws.openings_json, PRODUCER, "openings file", exc) from exc
