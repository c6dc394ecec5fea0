"""Stage "segment": label masks for every frame from the detector and SAM (paper, Algorithm 1).

Reads ``frames.json`` (``{"frames": [{"name", "path", "width", "height"}]}``; a relative path is
relative to the workspace), and for each frame: YOLO-World boxes (thresholded per class, merged),
one SAM mask per box, painted walls first and openings on top. Writes per frame, each atomically:

* ``masks/NAME.png``: uint8 class ids (1 wall, 2 window, 3 door, 0 elsewhere);
* ``segment/NAME.json``: the boxes and scores, the seconds of each step (``timing``: read, detect,
  SAM encode, decode, masks, paint, write), and the fingerprint (model files, options, image) that
  made them; written last, so it marks the frame as done;
* ``segment/NAME.png`` when ``preview_palette`` is set: the paper's colour-coded image.

Resume: a frame whose mask exists and whose ``segment/NAME.json`` carries the current fingerprint
is skipped, so a killed run restarts where it stopped and a changed model or threshold redoes every
frame. The models are loaded only when some frame needs them. The result and ``stages/segment.json``
say which onnxruntime provider ran (``CUDAExecutionProvider`` or ``CPUExecutionProvider``).

A model file marked unusable (``image2bim models export --random-weights``: random weights or
stand-in class text embeddings) still runs, for timing and checks, but every frame's record, the
stage record, the result's ``unusable`` and each progress message say so.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..artifacts.frames import load_frames
from ..artifacts.masks import write_mask
from ..atomic import write_json, write_png
from ..errors import InputError, StageError
from ..labels import CLASS_NAMES
from ..progress import Progress
from ..stages import file_signature, options_dict, record_stage
from ..workspace import Workspace

STAGE = "segment"
#: Options that change how, not what, is computed; they stay out of the fingerprint.
_UNUSABLE_NOTE = "models marked UNUSABLE for real segmentation: masks are noise"
_NOT_FINGERPRINTED = ("detector", "sam_encoder", "sam_decoder", "models_config", "sam_size", "provider")


@dataclass
class SegmentResult:
    """What the stage did: frames in total, newly segmented, resumed; detections per class.

    ``unusable``: one line per model file marked unusable for real segmentation (empty: none).
    """

    frames: int
    segmented: int
    resumed: int
    provider: str | None
    detections: dict = field(default_factory=dict)
    seconds: float = 0.0
    unusable: list = field(default_factory=list)

    @property
    def skipped(self) -> bool:
        """True when every frame was already done (the pipeline reports the stage as skipped)."""
        return self.segmented == 0


def read_rgb(path: Path) -> np.ndarray:
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{path}: cannot read the image (missing or not an image file)")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


class Segmenter:
    """The three checked models with the options: ``label_map(image) -> (labels, detections, masks)``."""

    def __init__(self, paths, options):
        from .detector import Detector
        from .models import OnnxModel
        from .sam import SamSegmenter

        self.options = options
        det = OnnxModel(paths.detector, "detector", options.provider)
        enc = OnnxModel(paths.sam_encoder, "sam_encoder", options.provider)
        dec = OnnxModel(paths.sam_decoder, "sam_decoder", options.provider)
        self.detector = Detector(det, options)
        self.sam = SamSegmenter(enc, dec, options)
        self.provider = det.provider
        self.unusable = [f"{m.path}: {m.unusable}" for m in (det, enc, dec) if m.unusable]

    def label_map(self, image_rgb: np.ndarray, timing: dict | None = None):
        """Labels, detections and their masks; ``timing`` receives each step's seconds."""
        from .paint import paint_labels

        timing = {} if timing is None else timing
        t0 = time.perf_counter()
        detections = self.detector.detect(image_rgb)
        timing["detect"] = time.perf_counter() - t0
        masks = self.sam.segment(image_rgb, [d.box for d in detections], timing)
        t0 = time.perf_counter()
        labels = paint_labels(image_rgb.shape, [(d.class_id, m.mask, d.confidence)
                                                for d, m in zip(detections, masks)])
        timing["paint"] = time.perf_counter() - t0
        return labels, detections, masks


def _fingerprint(paths, options) -> dict:
    import onnxruntime

    from .models import model_signature

    opts = {k: v for k, v in options_dict(options).items() if k not in _NOT_FINGERPRINTED}
    return {"models": model_signature(paths), "options": opts, "onnxruntime": onnxruntime.__version__}


def _frame_done(ws: Workspace, name: str, fingerprint: dict, image_sig: dict) -> bool:
    det_path = ws.detections_path(name)
    if not (ws.mask_path(name).exists() and det_path.exists()):
        return False
    try:
        rec = json.loads(det_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    # The mask's own signature: a mask written since by someone else (``run --masks``) is not ours.
    mask_sig = json.loads(json.dumps(file_signature(ws.mask_path(name))))
    return (rec.get("fingerprint") == fingerprint and rec.get("image") == image_sig
            and rec.get("mask") == mask_sig)


def _written(write, *args) -> None:
    """``write(*args)``, a file that cannot be written a StageError naming it."""
    try:
        write(*args)
    except OSError as exc:
        raise StageError(STAGE, str(exc)) from exc


def segment_frames(ws: Workspace, options, progress: Progress | None = None) -> SegmentResult:
    """Segment every frame of ``ws.frames_json`` into ``ws.mask_path(name)``; resumes per frame.

    ``options``: SegmentOptions (a RunOptions is accepted and its ``segment`` used). Raises
    InputError when the models are missing or do not fit, StageError when no frame list exists.
    """
    from .models import resolve_model_paths
    from .paint import colour_labels

    options = getattr(options, "segment", options)
    progress = progress or Progress()
    t0 = time.perf_counter()
    paths = resolve_model_paths(options).require()
    frames = load_frames(ws)
    if not frames:
        raise StageError(STAGE, f"{ws.frames_json} lists no frames")
    fingerprint = json.loads(json.dumps(_fingerprint(paths, options), default=str))
    ws.masks.mkdir(parents=True, exist_ok=True)
    ws.segment.mkdir(parents=True, exist_ok=True)
    segmenter, provider, unusable = None, None, []
    counts = {CLASS_NAMES[c]: 0 for c in (1, 2, 3)}
    segmented = resumed = 0
    for i, frame in enumerate(frames):
        name = frame.name
        progress.update(i, len(frames), f"{name} ({_UNUSABLE_NOTE})" if unusable else name)
        image_sig = json.loads(json.dumps(file_signature(frame.path) if frame.path.exists()
                                          else {"path": str(frame.path)}))
        if _frame_done(ws, name, fingerprint, image_sig):
            rec = json.loads(ws.detections_path(name).read_text(encoding="utf-8"))
            provider = provider or rec.get("provider")
            unusable = unusable or rec.get("unusable", [])
            for d in rec.get("detections", []):
                counts[d["label_class"]] = counts.get(d["label_class"], 0) + 1
            resumed += 1
            continue
        if segmenter is None:
            segmenter = Segmenter(paths, options)
            provider, unusable = segmenter.provider, segmenter.unusable
            if unusable:  # known only once loaded; say it before this frame's work, not after
                progress.update(i, len(frames), f"{name} ({_UNUSABLE_NOTE})")
        t_frame = time.perf_counter()
        image = read_rgb(frame.path)
        timing = {"read": time.perf_counter() - t_frame}
        labels, detections, masks = segmenter.label_map(image, timing)
        t_write = time.perf_counter()
        _written(write_mask, ws, name, labels)
        if options.preview_palette:
            import cv2

            _written(write_png, ws.segment_preview_path(name),
                     cv2.cvtColor(colour_labels(labels, options.preview_palette), cv2.COLOR_RGB2BGR))
        dets = []
        for d, m in zip(detections, masks):
            item = d.to_dict()
            item.update(label_class=CLASS_NAMES[d.class_id], mask_pixels=int(m.mask.sum()),
                        mask_score=round(m.score, 5))
            dets.append(item)
            counts[item["label_class"]] += 1
        timing["write"] = time.perf_counter() - t_write
        record = {
            "frame": name, "width": int(image.shape[1]), "height": int(image.shape[0]),
            "provider": segmenter.provider, "seconds": round(time.perf_counter() - t_frame, 4),
            "timing": {k: round(v, 4) for k, v in timing.items()},
            "detections": dets, "image": image_sig, "fingerprint": fingerprint,
            "mask": json.loads(json.dumps(file_signature(ws.mask_path(name)))),
        }
        if unusable:
            record["unusable"] = unusable
        write_json(ws.detections_path(name), record)
        segmented += 1
    done = f"{segmented} segmented, {resumed} resumed"
    progress.update(len(frames), len(frames), f"{done} ({_UNUSABLE_NOTE})" if unusable else done)
    seconds = time.perf_counter() - t0
    result = SegmentResult(len(frames), segmented, resumed, provider, counts, seconds, list(unusable))
    if segmented or not ws.stage_record(STAGE).exists():
        extra = {"unusable_models": list(unusable)} if unusable else {}
        record_stage(ws, STAGE, {**fingerprint, "frames": [f.name for f in frames]},
                     [ws.mask_path(f.name) for f in frames], seconds,
                     counts={"frames": len(frames), "segmented": segmented, "resumed": resumed,
                             "provider": provider, **{f"{k}_boxes": v for k, v in counts.items()}, **extra})
    return result


__all__ = ["SegmentResult", "segment_frames", "Segmenter"]
