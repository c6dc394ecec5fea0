"""SAM 2.1 masks from box prompts: one encoder pass per image, one decoder pass per box.

The models are SAM 2.1 split into an encoder and a decoder, as the common ONNX exports do
(``image2bim models export`` writes them): encoder input ``image`` ``[1, 3, 1024, 1024]``,
ImageNet-normalised RGB, outputs ``high_res_feats_0`` ``[1, 32, 256, 256]``, ``high_res_feats_1``
``[1, 64, 128, 128]``, ``image_embed`` ``[1, 256, 64, 64]``; decoder inputs those three plus
``point_coords`` ``[n, k, 2]`` (pixels of the 1024 frame), ``point_labels`` ``[n, k]``,
``mask_input`` ``[n, 1, 256, 256]``, ``has_mask_input`` ``[1]``; outputs ``masks``
``[n, 3, r, r]`` logits (r = 256; 1024 is accepted) and ``iou_predictions`` ``[n, 3]``.

How the image fills the 1024 frame (``SegmentOptions.sam_resize``): SAM 2.1's own predictor
(``SAM2Transforms``) and the common ONNX exports *stretch* the image to 1024 x 1024, not keeping the
aspect ratio, and scale prompt coordinates by ``1024 / width`` and ``1024 / height``; that is the
default. ``pad`` is SAM 1's convention: longest side to 1024, zeros right and bottom (after
normalisation). Whichever it is, ``SamFrame`` maps prompts in and masks out with the same scales.

A box is two points, its top-left corner labelled 2 and its bottom-right corner labelled 3; no
previous mask (``mask_input`` zeros, ``has_mask_input`` 0). Of the three masks the one with the
highest predicted IoU is kept, resampled to the image (bilinear on the logits, each image pixel
centre looked up at its exact place in the mask) and thresholded at ``mask_threshold``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import InputError

SAM_SIZE = 1024
IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
BOX_TOP_LEFT, BOX_BOTTOM_RIGHT = 2, 3
_NORMALISE = ((np.arange(256, dtype=np.float32)[None, :] / 255.0 - IMAGENET_MEAN[:, None])
              / IMAGENET_STD[:, None]).astype(np.float32)


@dataclass(frozen=True)
class SamFrame:
    """An image of ``width x height`` in the 1024 frame: ``scale_x``/``scale_y`` frame px per image px.

    The image's top-left corner is the frame's (both modes); pixel ``i`` spans ``[i, i + 1)``.
    """

    width: int
    height: int
    scale_x: float
    scale_y: float
    size: int = SAM_SIZE

    def to_frame(self, points) -> np.ndarray:
        """(..., 2) image pixels x, y -> 1024-frame pixels."""
        return np.asarray(points, dtype=np.float64) * [self.scale_x, self.scale_y]


def sam_input(image_rgb: np.ndarray, mode: str = "stretch", size: int = SAM_SIZE):
    """(h, w, 3) uint8 RGB -> encoder tensor (1, 3, size, size) float32 and its ``SamFrame``."""
    h, w = image_rgb.shape[:2]
    if mode == "stretch":
        new_w, new_h = size, size
    elif mode == "pad":
        s = size / max(w, h)
        new_w, new_h = min(size, int(w * s + 0.5)), min(size, int(h * s + 0.5))
    else:
        raise InputError(f"sam_resize: unknown mode {mode!r} (stretch or pad)")
    resized = cv2.resize(image_rgb, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    tensor = np.zeros((1, 3, size, size), dtype=np.float32)
    for c in range(3):  # a table per channel: the same numbers as (x/255 - mean)/std, 3x faster
        tensor[0, c, :new_h, :new_w] = _NORMALISE[c][resized[:, :, c]]
    return tensor, SamFrame(w, h, new_w / w, new_h / h, size)


def box_prompts(boxes, frame: SamFrame):
    """(n, 4) boxes x1, y1, x2, y2 in image pixels -> point_coords (n, 2, 2), point_labels (n, 2)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    coords = frame.to_frame(b.reshape(-1, 2, 2)).astype(np.float32)
    labels = np.tile(np.array([[BOX_TOP_LEFT, BOX_BOTTOM_RIGHT]], dtype=np.float32), (len(b), 1))
    return coords, labels


def mask_to_image(logits: np.ndarray, frame: SamFrame) -> np.ndarray:
    """(r, r) mask logits over the 1024 frame -> (height, width) float32 logits over the image.

    Image pixel x's centre ``x + 0.5`` is frame coordinate ``(x + 0.5) * scale_x``, which is mask
    pixel index ``(x + 0.5) * scale_x * r / size - 0.5``; the logits are interpolated there, which
    undoes the stretch or the padding exactly (no crop-then-resize rounding).
    """
    logits = np.asarray(logits, dtype=np.float32)
    r_y, r_x = logits.shape
    map_x = ((np.arange(frame.width) + 0.5) * frame.scale_x * r_x / frame.size - 0.5).astype(np.float32)
    map_y = ((np.arange(frame.height) + 0.5) * frame.scale_y * r_y / frame.size - 0.5).astype(np.float32)
    mx = np.broadcast_to(map_x[None, :], (frame.height, frame.width))
    my = np.broadcast_to(map_y[:, None], (frame.height, frame.width))
    return cv2.remap(logits, np.ascontiguousarray(mx), np.ascontiguousarray(my), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


@dataclass
class BoxMask:
    """The kept mask of one box prompt: (h, w) bool, its predicted IoU and which of the 3 it was."""

    mask: np.ndarray
    score: float
    index: int


class SamSegmenter:
    """Checked SAM 2.1 encoder and decoder; ``segment(image, boxes)`` gives one mask per box."""

    def __init__(self, encoder, decoder, options):
        self.encoder = encoder
        self.decoder = decoder
        self.options = options
        batch = decoder.inputs["point_coords"][0]
        # Exports with a fixed prompt batch of 1 get one box per call; others up to 16 at once.
        self.batch = batch if batch is not None else 16
        mask_in = decoder.inputs["mask_input"]
        self.mask_input_hw = (mask_in[2] or 256, mask_in[3] or 256)

    def encode(self, image_rgb: np.ndarray):
        tensor, frame = sam_input(image_rgb, self.options.sam_resize)
        return self.encoder.run({"image": tensor}), frame

    def segment(self, image_rgb: np.ndarray, boxes) -> list[BoxMask]:
        """(h, w, 3) uint8 RGB and (n, 4) image-pixel boxes -> n masks, in the boxes' order."""
        boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
        if len(boxes) == 0:
            return []
        features, frame = self.encode(image_rgb)
        coords, labels = box_prompts(boxes, frame)
        out = []
        for start in range(0, len(boxes), self.batch):
            c, lab = coords[start:start + self.batch], labels[start:start + self.batch]
            n = len(c)
            res = self.decoder.run({
                "image_embed": features["image_embed"],
                "high_res_feats_0": features["high_res_feats_0"],
                "high_res_feats_1": features["high_res_feats_1"],
                "point_coords": c, "point_labels": lab,
                "mask_input": np.zeros((n, 1, *self.mask_input_hw), dtype=np.float32),
                "has_mask_input": np.zeros(1, dtype=np.float32),
            })
            masks, iou = res["masks"], res["iou_predictions"]
            if masks.ndim != 4 or masks.shape[0] != n or masks.shape[2] != masks.shape[3]:
                raise InputError(f"{self.decoder.path}: SAM decoder returned masks of shape "
                                 f"{list(masks.shape)} for {n} prompts, expected [{n}, 3, r, r]")
            for k in range(n):
                best = int(np.argmax(iou[k]))
                logits = mask_to_image(masks[k, best], frame)
                out.append(BoxMask(logits > self.options.mask_threshold, float(iou[k, best]), best))
        return out
