"""Stage "cloud": the sparse SfM points, each labelled by a vote of the masks that saw it.

``build_labelled_cloud(ws)`` reads the model of stage "poses" (``ws.sfm/0``) and the label-id masks
of stage "frames" (``ws.masks``). Every observation of a 3D point (a keypoint of one image in the
point's track) votes for the class of the mask pixel under that keypoint; the point takes the class
with the most votes and ``confidence`` = that class's share of the votes (ties go to the lower class
id). Images without a mask do not vote; a point no mask saw is background with confidence 0.

Points seen in fewer than ``CloudOptions.min_track_length`` images, or with a mean reprojection
error above ``max_reprojection_error_px``, are dropped. Colours are pycolmap's point colours (the
mean of the observing pixels). The result is ``ws.cloud`` (``cloud_io.write_cloud``, sfm frame,
arbitrary scale: the orient stage makes it metres, z up).

Points and observations are read as arrays from the model's ``points3D.bin`` and ``images.bin``,
so the vote costs a few numpy operations per image and no Python code per observation.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .cloud_io import LabelledCloud, write_cloud
from .errors import StageError
from .labels import CLASS_NAMES
from .options import CloudOptions
from .poses import model_dir
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, read_record, record_stage
from .workspace import Workspace

STAGE = "cloud"
NUM_CLASSES = max(CLASS_NAMES) + 1
_INVALID_POINT3D_ID = np.uint64(2 ** 64 - 1)
_POINT2D = np.dtype([("x", "<f8"), ("y", "<f8"), ("point3D_id", "<u8")])
_POINT3D_HEADER = np.dtype([("id", "<u8"), ("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("r", "u1"), ("g", "u1"),
                            ("b", "u1"), ("error", "<f8"), ("track_length", "<u8")])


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
    model_files = sorted(p for p in model.glob("*") if p.is_file()) if model.is_dir() else []
    if not model_files:
        raise StageError(STAGE, f"{model} holds no sparse model; run the poses stage first")
    masks = sorted(ws.masks.glob("*.png")) if ws.masks.is_dir() else []
    fingerprint = {"options": options_dict(options),
                   "model": [file_signature(p) for p in model_files],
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


def read_points(model: Path):
    """The model's 3D points sorted by id: ids (n,) uint64, xyz (n, 3) float sfm frame, colours (n, 3)
    uint8, mean reprojection error (n,) px, track length (n,).

    Read from ``points3D.bin`` (COLMAP's binary layout) as arrays; pycolmap's objects otherwise.
    """
    path = Path(model) / "points3D.bin"
    if path.exists():
        parsed = _parse_points3d_bin(path.read_bytes())
        if parsed is not None:
            return parsed
    import pycolmap

    items = sorted(pycolmap.Reconstruction(str(model)).points3D.items())
    n = len(items)
    ids = np.fromiter((pid for pid, _ in items), dtype=np.uint64, count=n)
    xyz = np.array([p.xyz for _, p in items], dtype=float).reshape(n, 3)
    colors = np.array([p.color for _, p in items], dtype=np.uint8).reshape(n, 3)
    errors = np.fromiter((p.error for _, p in items), dtype=float, count=n)
    track = np.fromiter((p.track.length() for _, p in items), dtype=np.int64, count=n)
    return ids, xyz, colors, errors, track


def _parse_points3d_bin(buf: bytes):
    """COLMAP ``points3D.bin``: per point id, xyz, rgb, error, track length, then (image id, idx) pairs."""
    try:
        count, = struct.unpack_from("<Q", buf, 0)
        offsets = np.empty(count, dtype=np.int64)
        off, track_at = 8, _POINT3D_HEADER.fields["track_length"][1]
        unpack = struct.Struct("<Q").unpack_from
        for i in range(count):  # only the offsets: each track's length decides where the next point starts
            offsets[i] = off
            off += _POINT3D_HEADER.itemsize + 8 * unpack(buf, off + track_at)[0]
        if off != len(buf):
            return None
        raw = np.frombuffer(buf, dtype=np.uint8)
        rows = raw[offsets[:, None] + np.arange(_POINT3D_HEADER.itemsize)]
        head = rows.copy().view(_POINT3D_HEADER).reshape(count)
    except (struct.error, ValueError, IndexError):
        return None
    order = np.argsort(head["id"], kind="stable")
    head = head[order]
    xyz = np.stack([head["x"], head["y"], head["z"]], axis=1).astype(float)
    colors = np.stack([head["r"], head["g"], head["b"]], axis=1).astype(np.uint8)
    return (head["id"].astype(np.uint64), xyz, colors, head["error"].astype(float),
            head["track_length"].astype(np.int64))


def _votes(ws: Workspace, model: Path, point_ids: np.ndarray, progress: Progress) -> np.ndarray:
    """(n, NUM_CLASSES) int64 votes of the masks for the points ``point_ids`` (sorted)."""
    import cv2

    observations = read_observations(model)
    votes = np.zeros(len(point_ids) * NUM_CLASSES, dtype=np.int64)
    for i, (name, obs) in enumerate(observations):
        progress.update(i + 1, len(observations), "votes")
        mask_path = ws.mask_path(Path(name).stem)
        obs = obs[obs["point3D_id"] != _INVALID_POINT3D_ID]
        if not len(obs) or not mask_path.exists():
            continue
        mask = cv2.imread(str(mask_path), cv2.IMREAD_UNCHANGED)
        if mask is None or mask.ndim != 2:
            raise StageError(STAGE, f"{mask_path}: not a single-channel label-id mask")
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


def read_observations(model: Path, rec=None) -> list[tuple[str, np.ndarray]]:
    """Per registered image: its name and its keypoints as a structured array (x, y, point3D_id).

    Read straight from the model's ``images.bin`` (COLMAP's binary layout) so that no Python code runs
    per keypoint; falls back to pycolmap's objects when the file is absent or not in that layout.
    """
    path = Path(model) / "images.bin"
    if path.exists():
        parsed = _parse_images_bin(path.read_bytes())
        if parsed is not None and (rec is None or len(parsed) == rec.num_images()):
            return parsed
    if rec is None:
        import pycolmap

        rec = pycolmap.Reconstruction(str(model))
    out = []
    for image in rec.images.values():
        if not image.has_pose:
            continue
        pts = image.points2D
        arr = np.empty(len(pts), dtype=_POINT2D)
        arr["x"] = [p.xy[0] for p in pts]
        arr["y"] = [p.xy[1] for p in pts]
        arr["point3D_id"] = [p.point3D_id for p in pts]
        out.append((image.name, arr))
    return out


def _parse_images_bin(buf: bytes) -> list[tuple[str, np.ndarray]] | None:
    """COLMAP ``images.bin``: per image id, pose, camera id, name, then (x, y, point3D_id) keypoints."""
    try:
        count, = struct.unpack_from("<Q", buf, 0)
        off, out = 8, []
        for _ in range(count):
            off += 4 + 8 * 7 + 4  # image id, qvec, tvec, camera id
            end = buf.index(b"\0", off)
            name = buf[off:end].decode("utf-8")
            off = end + 1
            m, = struct.unpack_from("<Q", buf, off)
            off += 8
            arr = np.frombuffer(buf, dtype=_POINT2D, count=m, offset=off)
            off += _POINT2D.itemsize * m
            out.append((name, arr))
        return out if off == len(buf) else None
    except (struct.error, ValueError, UnicodeDecodeError):
        return None
