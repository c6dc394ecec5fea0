"""Stage "cloud": the sparse SfM points, each labelled by a vote of the masks that saw it.

``build_labelled_cloud(ws)`` reads the model of stage "poses" (``ws.sfm/0``) and the label-id masks
of stage "frames" (``ws.masks``). Every observation of a 3D point (a keypoint of one image in the
point's track) votes for the class of the mask pixel under that keypoint; the point takes the class
with the most votes and ``confidence`` = that class's share of the votes (ties go to the lower class
id). Images without a mask do not vote; a point no mask saw is background with confidence 0.

Points seen in fewer than ``CloudOptions.min_track_length`` images, or with a mean reprojection
error above ``max_reprojection_error_px``, are dropped. Colours are pycolmap's point colours (the
mean of the observing pixels). The result is ``ws.cloud`` (``artifacts.cloud``, sfm frame,
arbitrary scale: the orient stage makes it metres, z up).

Points and observations are read as arrays (``artifacts.sfm.read_points``, ``read_observations``),
so the vote costs a few numpy operations per image and no Python code per observation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .artifacts.cloud import LabelledCloud, write_cloud
from .artifacts.masks import read_masks
from .artifacts.sfm import INVALID_POINT3D_ID, model_dir, model_files, read_observations, read_points
from .errors import StageError
from .labels import CLASS_NAMES
from .options import CloudOptions
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, read_record, record_stage
from .workspace import Workspace

STAGE = "cloud"
NUM_CLASSES = max(CLASS_NAMES) + 1


@dataclass
class CloudResult:
    points: int
    """Points written to ``ws.cloud``."""
    dropped_track: int
    """SfM points dropped for a track shorter than ``min_track_length``."""
    dropped_error: int
    """SfM points dropped for a reprojection error above ``max_reprojection_error_px``."""
    label_counts: dict[str, int] = field(default_factory=dict)
    """Points per class name."""
    mean_confidence: float = 0.0
    skipped: bool = False
    seconds: float = 0.0


def build_labelled_cloud(ws: Workspace, options: CloudOptions = CloudOptions(),
                         progress: Progress | None = None) -> CloudResult:
    """Label the SfM points of ``ws.sfm/0`` by mask votes and write ``ws.cloud``."""
    t0 = time.perf_counter()
    progress = progress or Progress()
    model = model_dir(ws)
    files = model_files(ws)
    masks = sorted(ws.masks.glob("*.png")) if ws.masks.is_dir() else []
    fingerprint = {"options": options_dict(options),
                   "model": [file_signature(p) for p in files],
                   "masks": [file_signature(p) for p in masks]}
    rec = read_record(ws, STAGE) or {}
    # ws.cloud is shared with the nerf and external-cloud stages: fresh only if it is still ours.
    ours = ws.cloud.exists() and rec.get("counts", {}).get("cloud") == file_signature(ws.cloud)
    if ours and is_fresh(ws, STAGE, fingerprint, [ws.cloud]):
        counts = rec.get("counts", {})
        return CloudResult(int(counts.get("points", 0)), int(counts.get("dropped_track", 0)),
                           int(counts.get("dropped_error", 0)), dict(counts.get("labels", {})),
                           float(counts.get("mean_confidence", 0.0)), True, time.perf_counter() - t0)
    if not masks:
        raise StageError(STAGE, f"{ws.masks} has no label masks; give --masks (or run the segment stage)")

    ids, xyz, colors, errors, track_lengths = read_points(model)
    votes = _votes(ws, model, ids, progress)

    keep = (track_lengths >= options.min_track_length) & (errors <= options.max_reprojection_error_px)
    dropped_track = int(np.sum(track_lengths < options.min_track_length))
    dropped_error = int(np.sum((track_lengths >= options.min_track_length)
                               & (errors > options.max_reprojection_error_px)))
    votes = votes[keep]
    total = votes.sum(axis=1)
    labels = np.argmax(votes, axis=1).astype(np.uint8)
    confidence = np.where(total > 0, votes.max(axis=1) / np.maximum(total, 1), 0.0).astype(np.float32)
    cloud = LabelledCloud(xyz[keep], colors[keep], labels, confidence)
    write_cloud(ws.cloud, cloud)

    label_counts = {CLASS_NAMES[c]: int(np.sum(labels == c)) for c in range(NUM_CLASSES)}
    mean_conf = float(confidence.mean()) if len(confidence) else 0.0
    seconds = time.perf_counter() - t0
    record_stage(ws, STAGE, fingerprint, [ws.cloud], seconds, {
        "points": len(cloud), "dropped_track": dropped_track, "dropped_error": dropped_error,
        "labels": label_counts, "mean_confidence": round(mean_conf, 4), "cloud": file_signature(ws.cloud)})
    return CloudResult(len(cloud), dropped_track, dropped_error, label_counts, mean_conf, False, seconds)


def _votes(ws: Workspace, model: Path, point_ids: np.ndarray, progress: Progress) -> np.ndarray:
    """(n, NUM_CLASSES) int64 votes of the masks for the points ``point_ids`` (sorted)."""
    observations = [(name, obs[obs["point3D_id"] != INVALID_POINT3D_ID]) for name, obs in read_observations(model)]
    observations = [(name, obs) for name, obs in observations if len(obs)]
    votes = np.zeros(len(point_ids) * NUM_CLASSES, dtype=np.int64)
    masks = read_masks(ws, ((Path(name).stem, None) for name, _ in observations))
    for i, ((name, obs), mask) in enumerate(zip(observations, masks)):
        progress.update(i + 1, len(observations), "votes")
        if mask is None:
            continue
        h, w = mask.shape
        # Keypoints have the image corner at (0, 0) and pixel centres at +0.5: the pixel is floor().
        u = np.clip(np.floor(obs["x"]).astype(np.int64), 0, w - 1)
        v = np.clip(np.floor(obs["y"]).astype(np.int64), 0, h - 1)
        label = np.minimum(mask[v, u], NUM_CLASSES - 1).astype(np.int64)
        index = np.searchsorted(point_ids, obs["point3D_id"])
        index = np.minimum(index, len(point_ids) - 1)
        found = point_ids[index] == obs["point3D_id"]
        votes += np.bincount(index[found] * NUM_CLASSES + label[found], minlength=len(votes))
    return votes.reshape(len(point_ids), NUM_CLASSES)
