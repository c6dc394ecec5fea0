"""Stage "export": ``bim.json`` (the result), ``report.json`` and ``plan.png``.

``export_bim(ws, run_info)`` builds the bim.json document (schema 1.0,
``shared_schema/bim.schema.json``; metres, world frame, z up) from ``ws.walls_json`` and
``ws.openings_json``, with ``source`` from ``frames.json`` (images given), ``poses.json`` (images
registered), ``alignment.json`` (how metres were obtained) and the backend (``run_info["backend"]``,
else the stage that made the cloud). The document is validated with
``image2bim.schema.validate_document`` *before* anything is written: an invalid one raises
``StageError`` listing the issues and leaves no file. Then it writes, each atomically,

* ``ws.bim_json``: only the schema's fields (walls.json and openings.json carry more);
* ``ws.plan_png``: a top-down plan, about 1200 px wide: the labelled points coloured by class, each
  wall's face line with a tick along its normal (toward the cameras) and its id, windows and doors
  as coloured bars on their host walls with their ids, the masks' floor-line observations (one thin
  line per straight wall-floor contact seen in one view, ``walls.json``'s ``floor_lines``) under the
  walls, a scale bar in metres and a legend;
* ``ws.report_json``: per-stage wall time and counts (from ``stages/NAME.json``), image counts,
  scale source, backend, opening method, dropped openings and whatever ``run_info`` carries.

A second run with the same inputs and backend does nothing; the report then still describes the
run that wrote it (``run_info``'s timings are not part of the fingerprint).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import SCHEMA_VERSION, __version__
from .artifacts import require
from .artifacts.alignment import load_alignment, load_world_cloud
from .artifacts.frames import load_frames
from .artifacts.layout import load_layout
from .artifacts.openings import load_openings
from .artifacts.sfm import load_views
from .artifacts.walls import load_dropped, load_floor_lines, load_fusion, load_walls
from .atomic import write_json, write_png
from .errors import StageError
from .labels import BACKGROUND, CEILING, DOOR, FLOOR, WALL, WINDOW
from .progress import Progress
from .stages import file_signature, is_fresh, read_record, record_stage
from .workspace import Workspace

STAGE = "export"
#: Pipeline order of the stages the report lists first; any other recorded stage follows by name.
STAGE_ORDER = ["frames", "segment", "poses", "cloud", "nerf", "orient", "walls", "openings", "doors_lifted", "layout"]

PLAN_WIDTH_PX = 1200
_PAD_PX = 30
_TITLE_PX = 30
_FOOTER_PX = 40
#: Plan colours, BGR.
_POINT_COLOURS = {BACKGROUND: (205, 205, 205), FLOOR: (190, 215, 230), CEILING: (225, 205, 225),
                  WALL: (120, 120, 120), WINDOW: (60, 180, 60), DOOR: (200, 110, 30)}
_BAR_COLOURS = {"window": (0, 150, 0), "door": (190, 60, 0)}
_FLOOR_LINE_COLOUR = (40, 120, 240)  # BGR orange: apart from every point class and bar
_WALL_FIELDS = ("id", "start", "end", "normal", "base_z", "height", "thickness", "confidence")
_OPENING_FIELDS = ("id", "host_wall_id", "center", "width", "height", "depth", "confidence")
_ROOM_FIELDS = ("id", "level_id", "polygon", "height", "area", "wall_ids")


@dataclass
class ExportResult:
    document: dict
    report: dict
    bim_json: Path
    report_json: Path
    plan_png: Path
    skipped: bool = False
    seconds: float = 0.0


def export_bim(ws: Workspace, run_info: dict | None = None, progress: Progress | None = None) -> ExportResult:
    """Write ``bim.json`` (validated first), ``plan.png`` and ``report.json``; see the module docstring."""
    t0 = time.perf_counter()
    progress = progress or Progress()
    # Paths and the like become strings now, so report.json cannot fail after bim.json is written.
    run_info = json.loads(json.dumps(run_info or {}, default=str))
    required = [require(ws.walls_json, "walls"), require(ws.openings_json, "openings"),
                require(ws.alignment_json, "orient"), require(ws.frames_json, "frames"),
                require(ws.poses_json, "poses")]
    backend = run_info.get("backend") or _backend_from_records(ws)
    inputs = required + [p for p in (ws.cloud, ws.layout_json) if p.exists()]
    records = sorted(p for p in ws.stages_dir.glob("*.json") if p.stem != STAGE) if ws.stages_dir.is_dir() else []
    fingerprint = {"inputs": [file_signature(p) for p in inputs + records], "backend": backend,
                   "engine_version": __version__, "versions": _versions()}
    outputs = [ws.bim_json, ws.report_json, ws.plan_png]
    if is_fresh(ws, STAGE, fingerprint, outputs):
        doc = json.loads(ws.bim_json.read_text(encoding="utf-8"))
        report = json.loads(ws.report_json.read_text(encoding="utf-8"))
        return ExportResult(doc, report, ws.bim_json, ws.report_json, ws.plan_png, True,
                            time.perf_counter() - t0)

    walls = load_walls(ws)
    openings = load_openings(ws)
    alignment = load_alignment(ws)
    doc = {
        "schema_version": SCHEMA_VERSION,
        "units": "m",
        "source": {
            "engine_version": __version__,
            "image_count": len(load_frames(ws)),
            "registered_images": len(load_views(ws)),
            **({"backend": backend} if backend else {}),
            "scale": {"method": alignment.scale_method, "factor": alignment.scale_factor,
                      "relative_uncertainty": alignment.relative_uncertainty,
                      **({"cues": [{k: c[k] for k in ("name", "factor", "relative_uncertainty", "used")}
                                   for c in alignment.cues]} if alignment.cues else {})},
            **({"georef": alignment.georef} if alignment.georef else {}),
        },
        "walls": [_pick(w.to_dict(), _WALL_FIELDS) for w in walls],
        "windows": [_pick(o, _OPENING_FIELDS) for o in openings.windows],
        "doors": [_pick(o, _OPENING_FIELDS) for o in openings.doors],
    }
    if ws.layout_json.exists():  # storeys and rooms: bim.json 1.1
        lay = load_layout(ws)
        doc.update({"schema_version": "1.1", "levels": lay.levels,
                    "rooms": [_pick(r, _ROOM_FIELDS) for r in lay.rooms],
                    "walls": [_pick(w, _WALL_FIELDS + ("level_id",)) for w in lay.walls],
                    "windows": [_pick(o, _OPENING_FIELDS + ("level_id",)) for o in lay.windows],
                    "doors": [_pick(o, _OPENING_FIELDS + ("level_id",)) for o in lay.doors]})
        doc = {k: doc[k] for k in ("schema_version", "units", "source", "levels", "rooms", "walls", "windows",
                                   "doors")}
    from .schema import format_issues, validate_document

    issues = validate_document(doc)
    if issues:
        raise StageError(STAGE, f"the document is not valid bim.json, nothing written:\n{format_issues(issues)}")
    progress.update(0.3, None, "plan")

    plan = draw_plan(doc, _world_cloud_or_none(ws), unit="m" if alignment.scaled else "units",
                     floor_lines=load_floor_lines(ws))
    progress.update(0.8, None, "report")
    report = _report(ws, doc, openings.to_dict(), alignment, backend, run_info, time.perf_counter() - t0)

    write_json(ws.bim_json, doc)
    try:
        write_png(ws.plan_png, plan)
    except OSError as exc:
        raise StageError(STAGE, str(exc)) from exc
    write_json(ws.report_json, report)
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, fingerprint, outputs, seconds,
                 {"walls": len(doc["walls"]), "windows": len(doc["windows"]), "doors": len(doc["doors"])})
    progress.update(1.0)
    return ExportResult(doc, report, ws.bim_json, ws.report_json, ws.plan_png, False, seconds)


# --- inputs ---------------------------------------------------------------------------------------

def _versions() -> dict:
    import cv2

    return {"numpy": np.__version__, "opencv": cv2.__version__}


def _pick(d: dict, fields: tuple[str, ...]) -> dict:
    return {k: d[k] for k in fields if k in d}


def _backend_from_records(ws: Workspace) -> str | None:
    for stage, backend in (("nerf", "nerf"), ("cloud", "sparse")):
        if ws.stage_record(stage).exists():
            return backend
    return None


def _world_cloud_or_none(ws: Workspace):
    return load_world_cloud(ws) if ws.cloud.exists() else None


# --- report ---------------------------------------------------------------------------------------

def _report(ws: Workspace, doc: dict, openings: dict, alignment, backend, run_info: dict,
            export_seconds: float) -> dict:
    names = [p.stem for p in ws.stages_dir.glob("*.json")] if ws.stages_dir.is_dir() else []
    names = [n for n in STAGE_ORDER if n in names] + sorted(n for n in names if n not in STAGE_ORDER
                                                            and n != STAGE)
    stages = []
    for name in names:
        rec = read_record(ws, name) or {}
        stages.append({"name": name, "seconds": rec.get("seconds"), "counts": rec.get("counts", {}),
                       "finished_at": rec.get("finished_at")})
    stages.append({"name": STAGE, "seconds": round(export_seconds, 4),
                   "counts": {"walls": len(doc["walls"]), "windows": len(doc["windows"]),
                              "doors": len(doc["doors"])}, "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
    return {
        "engine_version": __version__,
        "schema_version": SCHEMA_VERSION,
        "image_count": doc["source"]["image_count"],
        "registered_images": doc["source"]["registered_images"],
        "scale": {**doc["source"]["scale"], "cues": list(alignment.cues), "messages": list(alignment.messages)},
        "backend": backend,
        "opening_method": openings.get("method"),
        "counts": {"walls": len(doc["walls"]), "windows": len(doc["windows"]), "doors": len(doc["doors"]),
                   "dropped_openings": len(openings.get("dropped", []))},
        "dropped_openings": openings.get("dropped", []),
        "dropped_walls": load_dropped(ws),
        "wall_sources": [{"id": w.id, "sources": list(w.sources), "views": w.views,
                          "offset_se": None if w.offset_se is None else round(w.offset_se, 5),
                          "height_from": w.height_from} for w in load_walls(ws)],
        "wall_fusion": load_fusion(ws),
        **({"capture": load_layout(ws).capture, "levels": len(doc.get("levels", [])),
            "rooms": [{"id": r["id"], "area": r["area"], "walls": r.get("wall_ids", [])} for r in doc.get("rooms", [])]}
           if ws.layout_json.exists() else {}),
        "stages": stages,
        "total_stage_seconds": round(sum(s["seconds"] or 0.0 for s in stages), 4),
        "run": run_info,
    }


# --- plan -----------------------------------------------------------------------------------------

def draw_plan(doc: dict, cloud=None, width_px: int = PLAN_WIDTH_PX, unit: str = "m",
              floor_lines=()) -> np.ndarray:
    """Top-down plan of a bim.json document over a world-frame labelled cloud; (h, width_px, 3) BGR uint8.

    ``cloud``: a ``LabelledCloud`` with points in the world frame (metres, z up), or None.
    ``unit``: what a world unit is, for the scale bar and the title ("units" when unscaled).
    ``floor_lines``: ``((x0, y0), (x1, y1))`` plan segments (the masks' wall-floor contacts per view).
    """
    import cv2

    walls = {w["id"]: w for w in doc["walls"]}
    xy = [np.asarray(w[k], float) for w in doc["walls"] for k in ("start", "end")]
    xy += [np.asarray(o["center"][:2], float) for o in doc["windows"] + doc["doors"]]
    pts = labels = None
    if cloud is not None and len(cloud):
        pts, labels = np.asarray(cloud.points)[:, :2], np.asarray(cloud.labels)
        if xy:  # stray points far outside the walls would shrink the drawing to a dot
            lo, hi = np.min(xy, axis=0) - 1.0, np.max(xy, axis=0) + 1.0
        else:
            lo, hi = np.percentile(pts, 1, axis=0), np.percentile(pts, 99, axis=0)
        keep = np.all((pts >= lo) & (pts <= hi), axis=1)
        pts, labels = pts[keep], labels[keep]
        if len(pts):
            xy += [pts.min(axis=0), pts.max(axis=0)]
    if not xy:
        xy = [np.zeros(2), np.ones(2)]
    lo, hi = np.min(xy, axis=0), np.max(xy, axis=0)
    span = np.maximum(hi - lo, 1.0)
    bands = _TITLE_PX + _FOOTER_PX  # title above the drawing, scale bar and legend below it
    scale = (width_px - 2 * _PAD_PX) / span[0]  # pixels per metre
    height_px = int(np.clip(span[1] * scale + 2 * _PAD_PX + bands, 400, 1600))
    scale = min(scale, (height_px - 2 * _PAD_PX - bands) / span[1])
    origin = np.array([_PAD_PX + 0.5 * (width_px - 2 * _PAD_PX - span[0] * scale),
                       height_px - _FOOTER_PX - _PAD_PX])

    def px(p) -> tuple[int, int]:
        p = np.asarray(p, float)[:2] - lo
        return int(round(origin[0] + p[0] * scale)), int(round(origin[1] - p[1] * scale))

    img = np.full((height_px, width_px, 3), 255, np.uint8)
    if pts is not None and len(pts):
        cols = np.round(origin[0] + (pts[:, 0] - lo[0]) * scale).astype(int)
        rows = np.round(origin[1] - (pts[:, 1] - lo[1]) * scale).astype(int)
        inside = (cols >= 0) & (cols < width_px) & (rows >= 0) & (rows < height_px)
        # Openings and walls last, so the classes that matter are not hidden under floor points.
        for cls in (BACKGROUND, CEILING, FLOOR, WALL, WINDOW, DOOR):
            sel = inside & (labels == cls)
            r, c = rows[sel], cols[sel]
            for dr, dc in ((0, 0), (0, 1), (1, 0), (1, 1)):  # 2 x 2 px dots
                img[np.minimum(r + dr, height_px - 1), np.minimum(c + dc, width_px - 1)] = _POINT_COLOURS[cls]

    for a, b in floor_lines:  # under the face lines: where the views agree, the wall line covers them
        cv2.line(img, px(a), px(b), _FLOOR_LINE_COLOUR, 1, cv2.LINE_8)  # crisp: many thin lines

    font = cv2.FONT_HERSHEY_SIMPLEX
    for w in doc["walls"]:
        a, b = np.asarray(w["start"], float), np.asarray(w["end"], float)
        n = np.asarray(w["normal"], float)
        cv2.line(img, px(a), px(b), (0, 0, 0), 2, cv2.LINE_AA)
        mid = 0.5 * (a + b)
        tick = n / max(np.linalg.norm(n), 1e-9) * (14.0 / scale)
        cv2.line(img, px(mid), px(mid + tick), (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(img, w["id"], px(mid + 2.2 * tick), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for kind, items in (("window", doc["windows"]), ("door", doc["doors"])):
        for o in items:
            wall = walls.get(o["host_wall_id"])
            if wall is None:
                continue
            a, b = np.asarray(wall["start"], float), np.asarray(wall["end"], float)
            d = (b - a) / np.linalg.norm(b - a)
            n = np.asarray(wall["normal"], float)
            u = (np.asarray(o["center"][:2], float) - a) @ d
            p0, p1 = a + d * (u - o["width"] / 2), a + d * (u + o["width"] / 2)
            cv2.line(img, px(p0), px(p1), _BAR_COLOURS[kind], 6, cv2.LINE_AA)
            cv2.putText(img, o["id"], px(a + d * u - n * (34.0 / scale)), font, 0.4, _BAR_COLOURS[kind], 1,
                        cv2.LINE_AA)

    x_legend = _scale_bar(img, scale, span[0], height_px, unit)
    _legend(img, x_legend + 40, height_px - 20, bool(floor_lines))
    title = "metres" if unit == "m" else "UNSCALED: reconstruction units, not metres"
    cv2.putText(img, f"plan, world frame (x right, y up), {title}", (_PAD_PX, 20), font, 0.5, (0, 0, 0), 1,
                cv2.LINE_AA)
    return img


def _scale_bar(img: np.ndarray, scale: float, span_m: float, height_px: int, unit: str = "m") -> int:
    """Draw a bar of a round length in metres at the bottom left; returns the x where it ends."""
    import cv2

    length = max([v for v in (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000) if v <= 0.3 * span_m]
                 or [0.1])
    x0, y0 = _PAD_PX, height_px - 20
    x1 = x0 + int(round(length * scale))
    cv2.line(img, (x0, y0), (x1, y0), (0, 0, 0), 3)
    for x in (x0, x1):
        cv2.line(img, (x, y0 - 6), (x, y0 + 4), (0, 0, 0), 2)
    label = f"{length:g} {unit}"
    cv2.putText(img, label, (x1 + 8, y0 + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return x1 + 8 + cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)[0][0]


def _legend(img: np.ndarray, x: int, y: int, floor_lines: bool = False) -> None:
    """One row of legend entries from (x, y), left to right, as far as the image is wide."""
    import cv2

    entries = [("wall points", _POINT_COLOURS[WALL], "dot"), ("window points", _POINT_COLOURS[WINDOW], "dot"),
               ("door points", _POINT_COLOURS[DOOR], "dot"), ("floor", _POINT_COLOURS[FLOOR], "dot"),
               ("wall face + normal", (0, 0, 0), "line"), ("window", _BAR_COLOURS["window"], "bar"),
               ("door", _BAR_COLOURS["door"], "bar")]
    if floor_lines:  # before the bars: the row is cut at the image's edge
        entries.insert(5, ("floor line", _FLOOR_LINE_COLOUR, "line"))
    font = cv2.FONT_HERSHEY_SIMPLEX
    for name, colour, style in entries:
        text_w = cv2.getTextSize(name, font, 0.4, 1)[0][0]
        if x + 22 + text_w > img.shape[1] - 4:
            break
        if style == "dot":
            cv2.rectangle(img, (x, y - 4), (x + 8, y + 4), colour, -1)
        else:
            cv2.line(img, (x - 2, y), (x + 14, y), colour, 2 if style == "line" else 5)
        cv2.putText(img, name, (x + 20, y + 4), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        x += 20 + text_w + 18
