"""How far apart two bim.json documents of the same input are (the repeatability bench).

``compare_models(a, b)`` pairs the walls of two documents (metres, world frame) and their windows
and doors, and says whether the documents are identical, whether the layout is the same (the same
number of walls, windows and doors, each with a counterpart), and how far the matched elements
moved:

* a wall's shift is the largest distance between its face line's ends and its counterpart's (either
  direction of travel), or between their bases or tops;
* an opening's shift is the distance between the centres of its outlines on the host wall's face
  plus half the largest change of width or height: an upper bound on how far any edge of its outline
  moved. The document's ``center`` lies ``depth / 2`` behind the face when a recess depth was
  measured and on the face when not, so comparing ``center`` itself would count a depth measured in
  one run and not in the other as a move of half the recess; the depth is compared on its own
  (``depth_change_m``, and ``depth_flips``: matched openings with a depth in one document only);
* ``renamed``: matched elements whose ids (or, for an opening, host wall ids) differ. A modeller
  refers to walls by id (``--known-length w3=4.30``), and a rerun must not renumber them.

Runs from another seed or thread count reconstruct the scene in a slightly different frame and
scale (the poses and the door-height scale are estimates). ``aligned=True`` first fits ``b`` onto
``a`` by a plan similarity (rotation about z, shift and one scale) through the matched wall ends, so
the shifts measure the layout itself; the fitted scale is reported beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MATCH_GATE_M = 0.5
"""Openings farther apart than this have no counterpart, metres."""
WALL_LINE_ANGLE_DEG = 10.0
"""Two walls are counterparts only when their face lines are within this angle ..."""
WALL_LINE_OFFSET_M = 0.3
"""... and each one's middle within this of the other's line, and they overlap along it: a wall
whose end moved a metre is the same wall moved, not a missing one."""


@dataclass(frozen=True)
class ModelDiff:
    identical: bool
    """The two documents are equal, value for value."""
    counts: dict
    """``{"walls": (in a, in b), "windows": (...), "doors": (...)}``."""
    unmatched: dict
    """Elements of either document with no counterpart, per kind (walls: on another line; openings:
    farther than ``MATCH_GATE_M``)."""
    wall_shift_m: float | None
    """Largest shift of a matched wall (None: no walls matched)."""
    opening_shift_m: float | None
    """Largest shift of a matched window or door (None: none matched)."""
    scale_ratio: float
    """Scale of the plan similarity that took ``b`` onto ``a`` (1.0 when not aligned)."""
    depth_change_m: float | None = None
    """Largest change of recess depth among matched openings that have one in both (None: none has)."""
    depth_flips: int = 0
    """Matched openings whose depth was measured in one document and not in the other."""
    renamed: int = 0
    """Matched walls, windows and doors whose id (an opening's: or host wall id) differs between the two."""

    @property
    def same_layout(self) -> bool:
        return all(a == b for a, b in self.counts.values()) and not any(self.unmatched.values())

    def to_dict(self) -> dict:
        return {"identical": self.identical, "same_layout": self.same_layout,
                "counts": {k: list(v) for k, v in self.counts.items()}, "unmatched": dict(self.unmatched),
                "wall_shift_m": self.wall_shift_m, "opening_shift_m": self.opening_shift_m,
                "scale_ratio": self.scale_ratio, "depth_change_m": self.depth_change_m,
                "depth_flips": self.depth_flips, "renamed": self.renamed}


def compare_models(a: dict, b: dict, aligned: bool = False) -> ModelDiff:
    """Compare two bim.json documents (see the module docstring)."""
    identical, scale = a == b, 1.0
    if aligned:
        b, scale = _aligned(a, b)
    pairs, unmatched_walls, wall_shift = _match_walls(a["walls"], b["walls"])
    unmatched = {"walls": unmatched_walls}
    renamed = sum(a["walls"][i]["id"] != b["walls"][j]["id"] for i, j, _ in pairs)
    opening_shift, depth_changes, flips = None, [], 0
    for kind in ("windows", "doors"):
        oa, ob = _on_faces(a[kind], a["walls"]), _on_faces(b[kind], b["walls"])
        matched, missing, shift = _match_openings(oa, ob)
        unmatched[kind] = missing
        if shift is not None:
            opening_shift = shift if opening_shift is None else max(opening_shift, shift)
        for i, j, _ in matched:
            renamed += any(a[kind][i].get(k) != b[kind][j].get(k) for k in ("id", "host_wall_id"))
            da, db = a[kind][i].get("depth"), b[kind][j].get("depth")
            if (da is None) != (db is None):
                flips += 1
            elif da is not None:
                depth_changes.append(abs(float(da) - float(db)))
    counts = {k: (len(a[k]), len(b[k])) for k in ("walls", "windows", "doors")}
    return ModelDiff(identical, counts, unmatched, wall_shift, opening_shift, scale,
                     max(depth_changes) if depth_changes else None, flips, int(renamed))


def _on_faces(openings: list, walls: list) -> list:
    """Each opening with ``center`` moved onto its host wall's face (``depth / 2`` along the wall's
    normal, the side the face looks to); as it is when it has no depth or its host is not listed."""
    normals = {w["id"]: w["normal"] for w in walls}
    out = []
    for o in openings:
        n, depth = normals.get(o.get("host_wall_id")), o.get("depth")
        if n is None or depth is None:
            out.append(o)
            continue
        c = o["center"]
        out.append({**o, "center": [c[0] + 0.5 * depth * n[0], c[1] + 0.5 * depth * n[1], c[2]]})
    return out


def _wall_cost(w: dict, v: dict) -> float:
    ws, we = np.asarray(w["start"], float), np.asarray(w["end"], float)
    vs, ve = np.asarray(v["start"], float), np.asarray(v["end"], float)
    ends = min(max(np.linalg.norm(ws - vs), np.linalg.norm(we - ve)),
               max(np.linalg.norm(ws - ve), np.linalg.norm(we - vs)))
    levels = max(abs(w["base_z"] - v["base_z"]), abs((w["base_z"] + w["height"]) - (v["base_z"] + v["height"])))
    return float(max(ends, levels))


def _same_line(w: dict, v: dict) -> bool:
    a0, a1 = np.asarray(w["start"], float), np.asarray(w["end"], float)
    b0, b1 = np.asarray(v["start"], float), np.asarray(v["end"], float)
    da, db = a1 - a0, b1 - b0
    la, lb = float(np.linalg.norm(da)), float(np.linalg.norm(db))
    if la == 0 or lb == 0:
        return False
    da, db = da / la, db / lb
    if abs(float(da @ db)) < math.cos(math.radians(WALL_LINE_ANGLE_DEG)):
        return False

    def off(p, q, d):  # distance of point p from the line through q along d
        r = p - q
        return abs(float(r[0] * d[1] - r[1] * d[0]))

    if off((b0 + b1) / 2, a0, da) > WALL_LINE_OFFSET_M or off((a0 + a1) / 2, b0, db) > WALL_LINE_OFFSET_M:
        return False
    s0, s1 = sorted([float((b0 - a0) @ da), float((b1 - a0) @ da)])
    return min(la, s1) - max(0.0, s0) > 0


def _greedy(costs: np.ndarray, gate: float = np.inf) -> list[tuple[int, int, float]]:
    """Cheapest pairs first, each row and column once, up to ``gate``; an infinite cost never pairs."""
    pairs, used_r, used_c = [], set(), set()
    if costs.size == 0:
        return pairs
    for flat in np.argsort(costs, axis=None, kind="stable"):
        r, c = divmod(int(flat), costs.shape[1])
        if not (np.isfinite(costs[r, c]) and costs[r, c] <= gate):
            break
        if r in used_r or c in used_c:
            continue
        pairs.append((r, c, float(costs[r, c])))
        used_r.add(r)
        used_c.add(c)
    return pairs


def _match_walls(wa: list, wb: list):
    costs = np.array([[_wall_cost(w, v) if _same_line(w, v) else np.inf for v in wb]
                      for w in wa]).reshape(len(wa), len(wb))
    pairs = _greedy(costs)
    shift = max((c for _, _, c in pairs), default=None)
    return pairs, len(wa) + len(wb) - 2 * len(pairs), shift


def _opening_cost(o: dict, p: dict) -> float:
    centre = float(np.linalg.norm(np.asarray(o["center"], float) - np.asarray(p["center"], float)))
    return centre + 0.5 * max(abs(o["width"] - p["width"]), abs(o["height"] - p["height"]))


def _match_openings(oa: list, ob: list):
    costs = np.array([[_opening_cost(o, p) for p in ob] for o in oa]).reshape(len(oa), len(ob))
    pairs = _greedy(costs, MATCH_GATE_M)
    shift = max((c for _, _, c in pairs), default=None)
    return pairs, len(oa) + len(ob) - 2 * len(pairs), shift


def _aligned(a: dict, b: dict) -> tuple[dict, float]:
    """``b`` moved onto ``a`` by the plan similarity through its matched wall ends; and its scale."""
    pairs, _, _ = _match_walls(a["walls"], b["walls"])
    src, dst = [], []
    for i, j, _ in pairs:
        w, v = a["walls"][i], b["walls"][j]
        ends_v = [v["start"], v["end"]]
        if np.linalg.norm(np.subtract(w["start"], v["start"])) > np.linalg.norm(np.subtract(w["start"], v["end"])):
            ends_v = ends_v[::-1]
        src += ends_v
        dst += [w["start"], w["end"]]
    if len(src) < 2:
        return b, 1.0
    R, t, s = _similarity_2d(np.asarray(src, float), np.asarray(dst, float))

    def plan(p):
        return (s * (R @ np.asarray(p[:2], float)) + t).tolist()

    moved = {**b, "walls": [], "windows": [], "doors": []}
    for w in b["walls"]:
        moved["walls"].append({**w, "start": plan(w["start"]), "end": plan(w["end"]),
                               "normal": (R @ np.asarray(w["normal"], float)).tolist(),
                               "base_z": s * w["base_z"], "height": s * w["height"]})
    for kind in ("windows", "doors"):
        for o in b[kind]:
            moved[kind].append({**o, "center": plan(o["center"]) + [s * o["center"][2]],
                                "width": s * o["width"], "height": s * o["height"],
                                **({"depth": s * o["depth"]} if o.get("depth") is not None else {})})
    return moved, float(s)


def _similarity_2d(src: np.ndarray, dst: np.ndarray):
    """Least-squares ``dst ~ s R src + t`` (Umeyama) for (n, 2) paired points."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    u, sig, vt = np.linalg.svd(b.T @ a / len(src))
    d = np.diag([1.0, math.copysign(1.0, np.linalg.det(u @ vt))])
    R = u @ d @ vt
    var = (a ** 2).sum() / len(src)
    s = float(np.trace(np.diag(sig) @ d) / var) if var > 0 else 1.0
    return R, md - s * R @ ms, s
