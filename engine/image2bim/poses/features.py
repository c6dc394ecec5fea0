"""OpenCV SIFT features (RootSIFT descriptors) for the COLMAP database, extracted by parallel workers.

``extract_features`` decodes each frame in a worker (one image per worker at a time, never the whole
set), downscales it so that its long side is ``PosesOptions.max_image_size`` (a JPEG is decoded at
1/2, 1/4 or 1/8 scale by libjpeg's own DCT scaling when that is still at least that size: about half
the decode time of a 12 MP photo), runs OpenCV's SIFT on one thread, and hands back the keypoints in
full-resolution COLMAP pixels (origin at the image corner, so a pixel centre is at +0.5) and the
descriptors as COLMAP stores SIFT: L1-normalised, square-rooted (RootSIFT, Arandjelovic and Zisserman
2012, COLMAP's own ``L1_ROOT``) and quantised as 512 x value, clipped to 255. They are written into
the database in frame order, so the bytes do not depend on the number of workers or on which one
finished first; each worker runs OpenCV's single-threaded SIFT, whose keypoint order is fixed (the
threaded one gathers keypoints per thread), and the keypoints are sorted strongest first.

Downscaling is exact: a keypoint at (u, v) in the w x h image is at ((u + 0.5) W / w, (v + 0.5) H / h)
in the W x H frame (OpenCV's area resampling and libjpeg's scaling both map pixel corners to
corners), so the cameras stay at full resolution and ``--camera`` given for the full image holds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_JPEG = (".jpg", ".jpeg")
_MAX_FEATURES = 8192
"""The most features any image gets when they are sized to it (COLMAP's own default)."""


@dataclass(frozen=True)
class FeatureJob:
    """What one worker needs for one frame (plain values: it crosses a process boundary)."""

    path: str
    width: int
    height: int
    max_image_size: int
    num_features: int
    contrast_threshold: float


def feature_size(width: int, height: int, max_image_size: int) -> tuple[int, int]:
    """The (w, h) at which an image of ``width`` x ``height`` is searched for features."""
    long_side = max(width, height)
    if max_image_size <= 0 or long_side <= max_image_size:
        return int(width), int(height)
    s = max_image_size / long_side
    return max(1, int(round(width * s))), max(1, int(round(height * s)))


def feature_count(width: int, height: int, options) -> int:
    """Features asked of an image: ``max_num_features``, or sized to the feature resolution."""
    if options.max_num_features > 0:
        return int(options.max_num_features)
    w, h = feature_size(width, height, options.max_image_size)
    wanted = options.features_per_megapixel * w * h / 1e6
    return int(min(_MAX_FEATURES, max(options.min_num_features, round(wanted))))


def job_for(frame, options) -> FeatureJob:
    return FeatureJob(str(frame.path), int(frame.width), int(frame.height), int(options.max_image_size),
                      feature_count(frame.width, frame.height, options), float(options.sift_contrast_threshold))


def load_gray(job: FeatureJob):
    """The frame in grey at its feature size, and the factors (sx, sy) from its pixels to the frame's."""
    import cv2

    tw, th = feature_size(job.width, job.height, job.max_image_size)
    img, base = None, 1
    if Path(job.path).suffix.lower() in _JPEG:
        for d, flag in ((8, cv2.IMREAD_REDUCED_GRAYSCALE_8), (4, cv2.IMREAD_REDUCED_GRAYSCALE_4),
                        (2, cv2.IMREAD_REDUCED_GRAYSCALE_2)):
            if math.ceil(job.width / d) >= tw and math.ceil(job.height / d) >= th:
                img = cv2.imread(job.path, flag | cv2.IMREAD_IGNORE_ORIENTATION)
                # libjpeg's scaled output is ceil(W / d) wide with a pixel per d x d block; anything
                # else (a decoder that resized by itself) is decoded again in full.
                if img is not None and img.shape[:2] == (math.ceil(job.height / d), math.ceil(job.width / d)):
                    base = d
                else:
                    img = None
                break
    if img is None:
        img = cv2.imread(job.path, cv2.IMREAD_GRAYSCALE | cv2.IMREAD_IGNORE_ORIENTATION)
        if img is None:
            raise OSError(f"{job.path}: cannot read this image")
        if img.shape[:2] != (job.height, job.width):
            raise OSError(f"{job.path}: is {img.shape[1]}x{img.shape[0]}, the frame list says "
                          f"{job.width}x{job.height}")
    if img.dtype != np.uint8:  # 16-bit PNG or TIFF
        img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    h0, w0 = img.shape[:2]
    if (w0, h0) != (tw, th):
        img = cv2.resize(img, (tw, th), interpolation=cv2.INTER_AREA)
    return img, (base * w0 / tw, base * h0 / th)


def sift(job: FeatureJob) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints (n, 2) float32 in the frame's COLMAP pixels and RootSIFT descriptors (n, 128) uint8,
    strongest first."""
    import cv2

    img, (sx, sy) = load_gray(job)
    detector = cv2.SIFT_create(nfeatures=job.num_features, contrastThreshold=job.contrast_threshold)
    keypoints, desc = detector.detectAndCompute(img, None)
    if not keypoints:
        return np.zeros((0, 2), np.float32), np.zeros((0, 128), np.uint8)
    xy = np.array([k.pt for k in keypoints], dtype=np.float64)
    response = np.array([k.response for k in keypoints], dtype=np.float64)
    size = np.array([k.size for k in keypoints], dtype=np.float64)
    # Strongest first, ties by position and size: one order whatever OpenCV's internal one was.
    order = np.lexsort((size, xy[:, 0], xy[:, 1], -response))
    xy, desc = xy[order], np.asarray(desc, dtype=np.float32)[order]
    points = np.empty((len(xy), 2), np.float32)
    points[:, 0] = (xy[:, 0] + 0.5) * sx
    points[:, 1] = (xy[:, 1] + 0.5) * sy
    return points, root_sift_bytes(desc)


def root_sift_bytes(desc: np.ndarray) -> np.ndarray:
    """OpenCV's SIFT descriptors as COLMAP stores SIFT: RootSIFT, 512 x value rounded, at most 255."""
    desc = np.asarray(desc, dtype=np.float32)
    l1 = np.maximum(np.abs(desc).sum(axis=1, keepdims=True), 1e-12)
    root = np.sqrt(desc / l1)
    return np.minimum(np.round(512.0 * root), 255.0).astype(np.uint8)


def _run(job: FeatureJob):
    try:
        return sift(job)
    except OSError as exc:
        return str(exc)


@dataclass
class ExtractionResult:
    seconds: float
    workers: int
    features: int
    """Features written, all images together."""


def extract_features(database: Path, image_ids: list[int], jobs: list[FeatureJob], workers: int,
                     check_cancelled) -> ExtractionResult:
    """Extract ``jobs`` (one per image id, frame order) with ``workers`` threads and write each image's
    keypoints and descriptors into ``database`` in that order. ``check_cancelled(done, total)`` is
    called after every image and raises to stop (the images not started are dropped).

    A frame that cannot be decoded raises ``OSError`` naming it.
    """
    import pycolmap

    t0 = time.perf_counter()
    workers = max(1, min(int(workers), len(jobs)))
    total = 0
    db = pycolmap.Database.open(str(database))
    try:
        for i, result in enumerate(_results(jobs, workers)):
            if isinstance(result, str):
                raise OSError(result)
            points, desc = result
            db.write_keypoints(image_ids[i], points)
            db.write_descriptors(image_ids[i], pycolmap.FeatureDescriptors(pycolmap.FeatureExtractorType.SIFT, desc))
            total += len(points)
            check_cancelled(i + 1, len(jobs))
    finally:
        db.close()
        release_freed_memory()
    return ExtractionResult(time.perf_counter() - t0, workers, total)


def release_freed_memory() -> None:
    """Give the memory this process has freed back to the system (glibc's ``malloc_trim``; elsewhere
    nothing). Each extraction thread's malloc arena kept its decoded photos' pages: after 100 photos
    of 12 MP the process held 738 MB, 109 MB once trimmed, and it held them through matching and
    mapping, beside the matching processes (``matching.py``) with their own caches."""
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc (musl has no malloc_trim)
        pass


def _results(jobs: list[FeatureJob], workers: int):
    """Each job's result in job order, with at most ``2 x workers`` images in flight.

    Worker threads: OpenCV releases the GIL while it decodes and runs SIFT, so threads use every
    core as processes would, without a process's start-up (half a second to import numpy and cv2)
    or spawn's re-import of the caller's main script. OpenCV runs on one thread meanwhile (its
    setting is per process), so each image's SIFT is the single-threaded one, whose keypoint order
    is fixed: the bytes are the same for any number of workers.
    """
    import cv2
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    pool = ThreadPoolExecutor(workers, thread_name_prefix="sift") if workers > 1 else None
    pending: deque = deque()
    try:
        if pool is None:
            for job in jobs:
                yield _run(job)
            return
        it = iter(jobs)
        for job in it:
            pending.append(pool.submit(_run, job))
            if len(pending) >= 2 * workers:
                break
        while pending:
            result = pending.popleft().result()
            nxt = next(it, None)
            if nxt is not None:
                pending.append(pool.submit(_run, nxt))
            yield result
    finally:
        if pool is not None:
            # A cancel drops the queued images and does not wait for the running ones (at most one
            # per worker): they touch nothing but their own arrays.
            pool.shutdown(wait=not pending, cancel_futures=True)
        cv2.setNumThreads(before)
