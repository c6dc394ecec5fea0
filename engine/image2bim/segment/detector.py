"""YOLO-World boxes: letterbox in, decode, class-specific thresholds, merge (paper, Algorithm 1).

The model is YOLO-World v2 exported by ultralytics after ``set_classes``: input ``images``
``[1, 3, 640, 640]`` RGB in 0..1; output ``[1, 4 + nc, N]``: per anchor ``cx, cy, w, h`` in input
pixels, then one score per class, with no NMS. The class names come from the model's ``names``
metadata; names other than ``wall``, ``window`` and ``door`` (or their plurals) are ignored.

Decoding follows ultralytics: each anchor keeps its best class and counts when that score exceeds
the class's threshold (``wall_confidence`` for walls, lower to raise recall; ``opening_confidence``
for windows and doors). Then, per class, boxes whose IoU exceeds ``merge_iou`` are *merged*, not
suppressed: every connected group of overlapping boxes (transitively) becomes one box, repeated
until no two boxes of a class overlap by more than ``merge_iou``. The merged box is the
confidence-weighted mean of the members' corners (``merge_box="weighted"``, the default: YOLO's
raw anchors scatter around the object, and their union would grow with every stray anchor) or their
union (``"union"``). Its confidence is the highest member's.

Coordinates: boxes are ``x1, y1, x2, y2`` in continuous image pixels (pixel ``i`` spans
``[i, i + 1)``), the convention of OpenCV's resize, so the letterbox maps them back exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import InputError
from ..labels import DOOR, WALL, WINDOW

INPUT_SIZE = 640
PAD_VALUE = 114
_CLASS_WORDS = {"wall": WALL, "walls": WALL, "window": WINDOW, "windows": WINDOW, "door": DOOR,
                "doors": DOOR}


@dataclass(frozen=True)
class Letterbox:
    """How an image of ``width x height`` sits in the square detector input.

    ``scale_x`` / ``scale_y``: input pixels per image pixel (equal up to rounding of the resized
    size); ``pad_left`` / ``pad_top``: input pixels of grey before the image.
    """

    width: int
    height: int
    scale_x: float
    scale_y: float
    pad_left: int
    pad_top: int
    size: int = INPUT_SIZE

    def to_input(self, boxes) -> np.ndarray:
        """(n, 4) boxes x1, y1, x2, y2 in image pixels -> detector input pixels."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        scale = np.array([self.scale_x, self.scale_y] * 2)
        return b * scale + np.array([self.pad_left, self.pad_top] * 2)

    def to_image(self, boxes) -> np.ndarray:
        """(n, 4) boxes in detector input pixels -> image pixels (not clipped)."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        scale = np.array([self.scale_x, self.scale_y] * 2)
        return (b - np.array([self.pad_left, self.pad_top] * 2)) / scale


def letterbox(image_rgb: np.ndarray, size: int = INPUT_SIZE, pad_value: int = PAD_VALUE):
    """Resize keeping the aspect ratio, centre on a grey square: ultralytics' LetterBox.

    image_rgb : (h, w, 3) uint8. Returns the input tensor (1, 3, size, size) float32 in 0..1 and the
    ``Letterbox`` that maps boxes between the two.
    """
    h, w = image_rgb.shape[:2]
    r = min(size / h, size / w)
    new_w, new_h = int(round(w * r)), int(round(h * r))
    dw, dh = (size - new_w) / 2, (size - new_h) / 2
    # ultralytics' rounding: the odd pixel of padding goes right and bottom
    left, top = int(round(dw - 0.1)), int(round(dh - 0.1))
    resized = image_rgb if (new_w, new_h) == (w, h) else cv2.resize(
        image_rgb, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    canvas = np.full((size, size, 3), pad_value, dtype=np.uint8)
    canvas[top:top + new_h, left:left + new_w] = resized
    tensor = canvas.transpose(2, 0, 1)[None].astype(np.float32) / 255.0
    return tensor, Letterbox(w, h, new_w / w, new_h / h, left, top, size)


@dataclass(frozen=True)
class Detection:
    """One box: class id (``labels.py``), class name, confidence 0..1, image pixels, members merged."""

    class_id: int
    label: str
    confidence: float
    box: tuple[float, float, float, float]
    merged: int = 1

    def to_dict(self) -> dict:
        return {"class_id": self.class_id, "label": self.label, "confidence": round(self.confidence, 5),
                "box": [round(v, 3) for v in self.box], "merged": self.merged}


def column_classes(names: dict[int, str], source="detector") -> dict[int, int]:
    """Score column -> class id for the names we know; InputError when none is known."""
    columns = {col: _CLASS_WORDS[name.strip().lower()] for col, name in names.items()
               if name.strip().lower() in _CLASS_WORDS}
    if not columns:
        raise InputError(f"{source}: detector classes {sorted(names.values())} include none of "
                         f"wall, window, door (export it with --classes wall,window,door)")
    return columns


def class_thresholds(options) -> dict[int, float]:
    return {WALL: options.wall_confidence, WINDOW: options.opening_confidence,
            DOOR: options.opening_confidence}


def decode(output: np.ndarray, columns: dict[int, int], names: dict[int, str], lb: Letterbox,
           thresholds: dict[int, float], max_candidates: int = 1000) -> list[Detection]:
    """Raw ``[1, 4 + nc, N]`` output -> detections above their class's threshold, image pixels.

    Unknown-name columns take part in the argmax (an anchor that is best a "tree" is no wall) but
    are never kept. Boxes are clipped to the image; empty ones are dropped.
    """
    pred = np.asarray(output, dtype=np.float64)[0].T  # (N, 4 + nc)
    if pred.shape[1] != 4 + len(names):
        raise InputError(f"detector output has {pred.shape[1]} rows per anchor, expected "
                         f"4 + {len(names)} classes")
    scores = pred[:, 4:]
    best = scores.argmax(axis=1)
    conf = scores[np.arange(len(pred)), best]
    cx, cy, bw, bh = pred[:, 0], pred[:, 1], pred[:, 2], pred[:, 3]
    boxes = lb.to_image(np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], axis=1))
    boxes[:, [0, 2]] = boxes[:, [0, 2]].clip(0, lb.width)
    boxes[:, [1, 3]] = boxes[:, [1, 3]].clip(0, lb.height)
    out = []
    for col, class_id in columns.items():
        keep = np.flatnonzero((best == col) & (conf > thresholds[class_id])
                              & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1]))
        keep = keep[np.argsort(-conf[keep], kind="stable")][:max_candidates]
        out += [Detection(class_id, names[col], float(conf[i]), tuple(float(v) for v in boxes[i]))
                for i in keep]
    return out


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 4) x (m, 4) boxes x1, y1, x2, y2 -> (n, m) intersection over union."""
    a, b = np.asarray(a, float).reshape(-1, 4), np.asarray(b, float).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area_a = np.prod(a[:, 2:] - a[:, :2], axis=1)
    area_b = np.prod(b[:, 2:] - b[:, :2], axis=1)
    union = area_a[:, None] + area_b[None, :] - inter
    return np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)


def merge_boxes(detections: list[Detection], iou_threshold: float = 0.5,
                mode: str = "weighted") -> list[Detection]:
    """Merge each class's boxes whose IoU exceeds ``iou_threshold`` into one (see module docstring).

    Returns the merged detections, most confident first; no two of one class overlap by more
    than ``iou_threshold`` afterwards.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    if mode not in ("weighted", "union"):
        raise InputError(f"merge_box: unknown mode {mode!r} (weighted or union)")
    out = []
    for class_id in sorted({d.class_id for d in detections}):
        group = [d for d in detections if d.class_id == class_id]
        label = group[0].label
        boxes = np.array([d.box for d in group], dtype=np.float64)
        conf = np.array([d.confidence for d in group])
        weight = conf * np.array([d.merged for d in group])  # a merged box weighs as its members
        count = np.array([d.merged for d in group])
        while len(boxes) > 1:
            adjacent = box_iou(boxes, boxes) > iou_threshold
            n_groups, member = connected_components(csr_matrix(adjacent), directed=False)
            if n_groups == len(boxes):
                break
            new_boxes, new_conf, new_weight, new_count = [], [], [], []
            for g in range(n_groups):
                idx = np.flatnonzero(member == g)
                if mode == "union":
                    new_boxes.append(np.r_[boxes[idx, :2].min(0), boxes[idx, 2:].max(0)])
                else:
                    w = weight[idx] if weight[idx].sum() > 0 else np.ones(len(idx))
                    new_boxes.append((boxes[idx] * w[:, None]).sum(0) / w.sum())
                new_conf.append(conf[idx].max())
                new_weight.append(weight[idx].sum())
                new_count.append(count[idx].sum())
            boxes, conf = np.array(new_boxes), np.array(new_conf)
            weight, count = np.array(new_weight), np.array(new_count)
        out += [Detection(class_id, label, float(c), tuple(float(v) for v in b), int(k))
                for b, c, k in zip(boxes, conf, count)]
    return sorted(out, key=lambda d: -d.confidence)


class Detector:
    """A checked YOLO-World ONNX model with the stage's thresholds; ``detect(image)`` does it all."""

    def __init__(self, model, options):
        from .models import parse_class_names

        self.model = model
        self.options = options
        self.names = parse_class_names(model, getattr(options, "class_names", None))
        self.columns = column_classes(self.names, str(model.path))
        rows = next(iter(model.outputs.values()))[1]
        if rows is not None and rows != 4 + len(self.names):
            raise InputError(f"{model.path}: detector output has {rows} rows per anchor but its "
                             f"names list {len(self.names)} classes (expected 4 + {len(self.names)})")
        self.thresholds = class_thresholds(options)

    def raw_detections(self, image_rgb: np.ndarray) -> list[Detection]:
        """Thresholded detections before merging."""
        tensor, lb = letterbox(image_rgb)
        output = next(iter(self.model.run({"images": tensor}).values()))
        return decode(output, self.columns, self.names, lb, self.thresholds, self.options.max_candidates)

    def detect(self, image_rgb: np.ndarray) -> list[Detection]:
        """(h, w, 3) uint8 RGB -> merged detections, image pixels, most confident first."""
        return merge_boxes(self.raw_detections(image_rgb), self.options.merge_iou, self.options.merge_box)
