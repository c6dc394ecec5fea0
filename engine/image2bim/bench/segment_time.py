"""The segment-stage timing bench (``image2bim bench --segment-time MODELS_JSON``).

For each input size (640 x 480 and 4032 x 3024 by default) a bench room is rendered (cached), the
poses stage runs on its frames from scratch (frames + poses, in this process), and then, for each
SAM 2.1 size in the models config's ``sam_sizes`` (or its one default pair), the segment stage's
per-frame steps run on the first ``frames`` frames exactly as ``Segmenter.label_map`` runs them:
read the photo, detect, one SAM encoder pass, one decoder pass per box, masks back to the image,
paint, write the label PNG. The sizes take turns on each frame (round robin), so load from other
work falls on all alike; the first frame warms the sessions up and is not counted; the rest give
the median and the least of each step (the least is the cost; the median shows the load).

Boxes: with usable models, the detector's. A detector marked unusable (random weights) finds no
box at its thresholds, which would time SAM on nothing; its boxes then come from the scene's true
masks (one box per connected region of a class, as a working detector would give after merging),
and the report says so. The detector still runs on every frame, so its time counts.

Both stages run in this process one after the other, so their ratio holds even on a machine other
work is loading; the report names the machine, its load average and the onnxruntime provider.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import InputError

SIZES = ((640, 480), (4032, 3024))
STEPS = ("read", "detect", "sam_encode", "sam_decode", "sam_masks", "paint", "write")
#: True-mask regions smaller than this share of the frame are no box a detector would give.
MIN_REGION_FRACTION = 0.001


def truth_boxes(mask: np.ndarray) -> list[tuple[int, tuple[float, float, float, float]]]:
    """(class id, x1, y1, x2, y2) per connected region of each class of a label-id mask, large first."""
    import cv2

    from ..labels import DOOR, WALL, WINDOW

    out = []
    for class_id in (WALL, WINDOW, DOOR):
        n, _, stats, _ = cv2.connectedComponentsWithStats((mask == class_id).astype(np.uint8), connectivity=8)
        for x, y, w, h, area in stats[1:n]:
            if area >= MIN_REGION_FRACTION * mask.size:
                out.append((class_id, (float(x), float(y), float(x + w), float(y + h))))
    return out


def _poses(scene_dir: Path, scene: dict, work: Path) -> dict:
    import shutil

    from .. import frames, poses
    from ..options import FramesOptions, PosesOptions, parse_camera
    from ..workspace import Workspace

    if work.exists():
        shutil.rmtree(work)  # a fresh run: the stage would otherwise resume and time nothing
    ws = Workspace(work).create()
    t0 = time.perf_counter()
    fr = frames.prepare_frames(ws, scene_dir / "images", scene_dir / "masks", FramesOptions())
    t1 = time.perf_counter()
    res = poses.estimate_poses(ws, PosesOptions(camera=parse_camera(scene["camera_arg"])))
    t2 = time.perf_counter()
    n = len(fr.frames)
    return {"frames": n, "registered": res.registered,
            "frames_seconds": round(t1 - t0, 3), "poses_seconds": round(t2 - t1, 3),
            "poses_per_frame_s": round((t2 - t1) / max(n, 1), 3), "colmap_seconds": round(res.colmap_seconds, 3)}


def _frame_steps(segmenter, path: Path, masks_dir: Path, use_truth: bool, scratch: Path) -> tuple[dict, int]:
    """One frame through the stage's steps: each step's seconds, and the number of boxes."""
    import cv2

    from ..atomic import write_png
    from ..segment.paint import paint_labels
    from ..segment.stage import read_rgb

    timing = {}
    t = time.perf_counter()
    image = read_rgb(path)
    timing["read"] = time.perf_counter() - t
    t = time.perf_counter()
    detections = segmenter.detector.detect(image)
    timing["detect"] = time.perf_counter() - t
    if use_truth:
        prompts = truth_boxes(cv2.imread(str(masks_dir / f"{path.stem}.png"), cv2.IMREAD_UNCHANGED))
    else:
        prompts = [(d.class_id, d.box) for d in detections]
    masks = segmenter.sam.segment(image, [b for _, b in prompts], timing)
    t = time.perf_counter()
    labels = paint_labels(image.shape, [(c, m.mask, 1.0) for (c, _), m in zip(prompts, masks)])
    timing["paint"] = time.perf_counter() - t
    t = time.perf_counter()
    write_png(scratch / f"{path.stem}.png", labels)
    timing["write"] = time.perf_counter() - t
    return timing, len(prompts)


def _time_frames(segmenters: dict, images: list[Path], masks_dir: Path, scratch: Path) -> dict:
    """Each frame through every segmenter in turn (round robin), the first frame as a warm-up.

    Round robin, not one size after the other: other work's load then falls on every size alike.
    Both the median and the minimum are kept; on a loaded machine the minimum is the cost.
    """
    runs = {key: {"steps": {s: [] for s in STEPS}, "totals": [], "boxes": []} for key in segmenters}
    for i, path in enumerate(images):
        for key, (segmenter, use_truth) in segmenters.items():
            timing, boxes = _frame_steps(segmenter, path, masks_dir, use_truth, scratch)
            if i == 0:
                continue  # session warm-up: onnxruntime plans its kernels on the first run
            runs[key]["totals"].append(sum(timing.values()))
            runs[key]["boxes"].append(boxes)
            for s in STEPS:
                runs[key]["steps"][s].append(timing.get(s, 0.0))
    out = {}
    for key, r in runs.items():
        out[key] = {"frames_timed": len(r["totals"]), "boxes_per_frame": round(statistics.mean(r["boxes"]), 1),
                    "steps_s": {s: round(statistics.median(v), 4) for s, v in r["steps"].items()},
                    "steps_min_s": {s: round(min(v), 4) for s, v in r["steps"].items()},
                    "per_frame_s": round(statistics.median(r["totals"]), 3),
                    "per_frame_min_s": round(min(r["totals"]), 3)}
    return out


def _sam_choices(models_config: Path) -> list[str | None]:
    import json

    try:
        data = json.loads(models_config.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{models_config}: cannot read the models config ({exc})") from exc
    return list(data.get("sam_sizes") or {}) or [None]


def _architecture(model) -> str:
    return model.metadata.get("image2bim_architecture") or model.path.name


def segment_timing(out, models_config, sizes=SIZES, images: int = 16, frames: int = 4, seed: int = 0,
                   provider: str = "auto", poses: bool = True, progress=print) -> dict:
    """Time the segment stage per frame for each SAM size in ``models_config``, next to the poses stage.

    ``images``: frames rendered per scene (the poses stage runs on all of them); ``frames``: frames
    the segment steps run on (the first is a warm-up); ``provider``: as ``SegmentOptions.provider``
    (``auto``: CUDA where onnxruntime-gpu and a GPU are there; each row names the one that ran).
    Returns the JSON-ready report.
    """
    from ..options import SegmentOptions
    from ..segment.models import resolve_model_paths
    from ..segment.stage import Segmenter
    from . import _machine, render_if_needed

    out = Path(out)
    models_config = Path(models_config).expanduser().resolve()
    if not models_config.is_file():
        raise InputError(f"{models_config}: models config not found (`image2bim models export` writes one)")
    if frames < 2:
        raise InputError(f"--segment-time: at least 2 frames are needed (the first warms up), got {frames}")
    report = {"machine": {**_machine(), "load_average": [round(v, 2) for v in os.getloadavg()]},
              "models_config": str(models_config), "seed": seed, "sizes": []}
    for width, height in sizes:
        scene_dir = out / f"room-{width}x{height}"
        progress(f"segment-time: rendering (or reusing) room {width}x{height}, {images} frames")
        scene = render_if_needed("room", scene_dir, seed, images, size=(width, height))
        frame_paths = sorted((scene_dir / "images").iterdir())[:frames]
        entry = {"size": f"{width}x{height}", "poses": None, "segment": []}
        if poses:
            progress(f"segment-time: poses stage on {images} frames of {width}x{height}")
            entry["poses"] = _poses(scene_dir, scene, out / f"poses-{width}x{height}")
        segmenters, rows = {}, {}
        for sam_size in _sam_choices(models_config):
            opts = SegmentOptions(models_config=str(models_config), sam_size=sam_size, provider=provider)
            paths = resolve_model_paths(opts, env={}).require()
            t0 = time.perf_counter()
            segmenter = Segmenter(paths, opts)
            use_truth = segmenter.detector.model.unusable is not None
            segmenters[sam_size] = (segmenter, use_truth)
            rows[sam_size] = {"sam_size": sam_size, "detector": _architecture(segmenter.detector.model),
                              "sam": _architecture(segmenter.sam.encoder), "provider": segmenter.provider,
                              "load_s": round(time.perf_counter() - t0, 2),
                              "boxes_from": "true masks" if use_truth else "detector",
                              "unusable": bool(segmenter.unusable)}
        progress(f"segment-time: {width}x{height}, SAM 2.1 {', '.join(str(s) for s in segmenters)} "
                 f"round robin on {len(frame_paths)} frames")
        with tempfile.TemporaryDirectory() as scratch:
            timed = _time_frames(segmenters, frame_paths, scene_dir / "masks", Path(scratch))
        for sam_size, row in rows.items():
            row.update(timed[sam_size])
            if entry["poses"]:
                row["segment_over_poses"] = round(row["per_frame_min_s"] / max(entry["poses"]["poses_per_frame_s"], 1e-9), 2)
            entry["segment"].append(row)
        segmenters.clear()
        report["sizes"].append(entry)
    return report


def format_segment_timing(report: dict) -> str:
    """The report as a plain-text table: one row per input size and SAM size, seconds per frame."""
    m = report["machine"]
    lines = [f"segment stage per frame ({m.get('cpus')} CPUs, load average {m.get('load_average')}, "
             f"{m.get('platform')})", ""]
    # The SAM column fits its longest name (sam2.1_hiera_base_plus and the unusable mark).
    wide = max([18] + [len(r["sam"]) + 1 for e in report["sizes"] for r in e["segment"]])
    head = (f"{'input':<10} {'detector':<16} {'SAM 2.1':<{wide}} {'boxes':>5} {'detect':>7} {'encode':>7} "
            f"{'decode':>7} {'masks':>6} {'r+p+w':>6} {'segment':>8} {'poses':>7} {'seg/poses':>9}")
    lines += [head, "-" * len(head)]
    marks = set()
    for entry in report["sizes"]:
        poses = entry.get("poses") or {}
        for row in entry["segment"]:
            s = row["steps_min_s"]
            rpw = s.get("read", 0) + s.get("paint", 0) + s.get("write", 0)
            sam = row["sam"] + ("*" if row["unusable"] else "")
            marks.add(row["boxes_from"])
            lines.append(f"{entry['size']:<10} {row['detector']:<16} {sam:<{wide}} {row['boxes_per_frame']:>5} "
                         f"{s.get('detect', 0):>7.2f} {s.get('sam_encode', 0):>7.2f} {s.get('sam_decode', 0):>7.2f} "
                         f"{s.get('sam_masks', 0):>6.2f} {rpw:>6.2f} {row['per_frame_min_s']:>8.2f} "
                         f"{poses.get('poses_per_frame_s', float('nan')):>7.2f} "
                         f"{row.get('segment_over_poses', float('nan')):>9.2f}")
        if poses:
            lines.append(f"{'':<10} poses: {poses['poses_seconds']:.1f} s for {poses['frames']} frames "
                         f"({poses['registered']} registered, {poses['colmap_seconds']:.1f} s in pycolmap)")
    lines += ["", "seconds per frame, the least over the timed frames (first frame excluded; the sizes "
              "run round robin); r+p+w: read the photo, paint and write the label PNG; provider: " +
              ", ".join(sorted({r['provider'] for e in report['sizes'] for r in e['segment']}))]
    if any(r["unusable"] for e in report["sizes"] for r in e["segment"]):
        lines.append("* models marked UNUSABLE for real segmentation (random weights): the cost is the real "
                     "architecture's, the masks are noise")
    if "true masks" in marks:
        lines.append("boxes: from the scene's true masks (a random-weight detector finds none)")
    return "\n".join(lines)
