"""The COLMAP database of a poses run: cameras, images, SIFT features and verified matches.

``features_and_matches`` builds ``ws.sfm/database.db`` under a temporary name (a killed run leaves
nothing that looks complete) or reuses it when ``sfm/database.json`` says it was made from the same
frames with the same feature and matching options. The cameras, rigs, frames and images are written
first, in frame order (``register_images``), so that image ids do not depend on the order in which
extraction finishes; then the features (OpenCV's in worker processes, ``features.py``, or COLMAP's
own), then the pairs of ``pairs.py`` are matched and verified by pycolmap (``matching.py``: in one
process or, with the same result, in several).

Matching runs in blocks of pairs (``match_block``): pycolmap looks at its cancellation token only
between blocks, and its default block (1,225 pairs) made a cancelled job run on for 10 s; but its
feature cache holds only a block's worth of images, so a block of 16 pairs reloaded an image for most
pairs that reach back to another pass. The block is as many pairs as images, within ``MATCH_BLOCK``
and ``PosesOptions.match_cache_images``.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..artifacts.frames import Frame
from ..atomic import write_json
from ..cpus import cores
from ..errors import Cancelled, InputError, StageError
from ..options import PosesOptions
from .matching import match_in_processes, match_pairs, match_processes, write_pairs
from .pairs import candidate_pairs

STAGE = "poses"
#: Options that change the cameras or the features written into the database.
_FEATURE_FIELDS = ("camera", "prior_focal_factor", "max_num_features", "features", "max_image_size",
                   "features_per_megapixel", "min_num_features", "sift_contrast_threshold")
#: Options that change which pairs are matched (the seed, too, changes their verification).
_PAIR_FIELDS = ("matcher", "exhaustive_max", "sequential_overlap", "retrieval_neighbors", "retrieval_words",
                "min_pair_similarity")
#: Options that change features or matches; the others only change mapping.
_MATCHING_FIELDS = _FEATURE_FIELDS + _PAIR_FIELDS
MATCH_BLOCK = 16
"""The fewest pairs per pycolmap matching block (``match_block``)."""


def match_block(images: int, options: PosesOptions) -> int:
    """Pairs per pycolmap matching block, and so images in its feature cache: one per image, at least
    ``MATCH_BLOCK`` and at most ``options.match_cache_images``. A cancel waits for one block: about
    1 s of CPU at 640x480, about 8 s for 100 photos of 12 MP (8,064 features each: 1,431 pairs in
    15 blocks, 120 s)."""
    return max(MATCH_BLOCK, min(int(images), int(options.match_cache_images)))


@dataclass
class MatchRun:
    """What ``features_and_matches`` did (or, when reused, what the run that made the database did)."""

    database: Path
    reused: bool
    """The matches (and so the features) came from an earlier run's database, as they were."""
    extractor: str
    """``opencv`` or ``pycolmap``."""
    device: str
    """``cpu`` or ``cuda``: where pycolmap's SIFT (when it extracted) and matching ran."""
    camera_prior: str
    """``given`` (--camera), ``exif`` (the photos' focal length), ``image size`` (prior_focal_factor),
    or a mix of the last two with their counts."""
    feature_size: list[int]
    """Width and height at which the largest frame was searched for features."""
    features_per_image: float
    workers: int
    extraction_seconds: float
    matching_seconds: float
    colmap_seconds: float
    """The part of the two that ran inside pycolmap."""
    pairs_tried: int
    pairs_verified: int
    pairs_skipped: int = 0
    """Candidate pairs left out because their bags of words were too unlike (``min_pair_similarity``)."""
    notes: list[str] = field(default_factory=list)
    features_reused: bool = False
    """The cameras, images and features were copied from a database made with the same ones, and only
    the matching ran (another seed or other pairs): ``extraction_seconds`` is then 0."""

    def stats(self) -> dict:
        d = asdict(self)
        d.pop("database")
        d.pop("reused")
        d.pop("features_reused")
        return d


def image_root(frames: list[Frame]) -> tuple[Path, list[str]]:
    """The folder pycolmap reads the images from and each frame's name under it (frame order).

    One folder: its file names. Frames from several folders (photos beside the upright copies the
    frames stage makes of HEIC or rotated photos) are named by their path under the common folder.
    """
    if not frames:
        raise StageError(STAGE, "the frame list is empty")
    folders = {f.path.parent for f in frames}
    if len(folders) == 1:
        return folders.pop(), [f.path.name for f in frames]
    root = Path(os.path.commonpath([str(f.path) for f in frames]))
    return root, [f.path.relative_to(root).as_posix() for f in frames]


def common_folder(frames: list[Frame]) -> Path:
    return image_root(frames)[0]


def resolve_device(requested: str) -> str:
    """``cpu`` or ``cuda`` for ``PosesOptions.device``; InputError when cuda is asked for and absent."""
    import pycolmap

    if requested == "cpu":
        return "cpu"
    usable, why = cuda_usable(pycolmap)
    if requested == "cuda":
        if not usable:
            raise InputError(f"--device cuda: {why}")
        return "cuda"
    if requested == "auto":
        return "cuda" if usable else "cpu"
    raise InputError(f"--device: {requested!r} is not auto, cpu or cuda")


def cuda_usable(pycolmap) -> tuple[bool, str]:
    """Whether pycolmap was built with CUDA and the driver sees a device (and if not, why)."""
    if not getattr(pycolmap, "has_cuda", False):
        return False, "this pycolmap has no CUDA build (pip uninstall pycolmap; pip install 'image2bim[cuda]')"
    try:
        import ctypes

        cuda = ctypes.CDLL("libcuda.so.1")
        count = ctypes.c_int(0)
        if cuda.cuInit(0) != 0 or cuda.cuDeviceGetCount(ctypes.byref(count)) != 0 or count.value < 1:
            return False, "the CUDA driver sees no GPU"
    except OSError:
        return False, "no CUDA driver (libcuda.so.1) on this machine"
    return True, ""


def resolve_extractor(features: str, device: str) -> str:
    if features == "auto":
        return "pycolmap" if device == "cuda" else "opencv"
    if features in ("opencv", "pycolmap"):
        return features
    raise InputError(f"--features: {features!r} is not auto, opencv or pycolmap")


def record_of(database: Path) -> Path:
    """The record beside a database: what it was made with and its ``MatchRun`` stats
    (``database.db`` -> ``database.json``, ``database.seed3.db`` -> ``database.seed3.json``)."""
    return database.with_suffix(".json")


def _made_with(database: Path) -> tuple[dict | None, dict]:
    """The record of ``database``: (made_with, stats), or (None, {}) when it or the record is missing or unreadable."""
    record = record_of(database)
    if not (database.exists() and record.exists()):
        return None, {}
    try:
        doc = json.loads(record.read_text(encoding="utf-8"))
        return doc["made_with"], dict(doc["stats"])
    except (ValueError, TypeError, KeyError):
        return None, {}


def _features_part(made_with: dict) -> dict:
    """What of ``made_with`` the cameras, images and features depend on (not the pairs or the seed)."""
    return {**made_with, "options": {k: made_with["options"].get(k) for k in _FEATURE_FIELDS}, "seed": None}


def features_and_matches(ws, frames, options: PosesOptions, fingerprint, progress, token,
                         features_from: Path | None = None) -> MatchRun:
    """Build (or reuse) ``sfm/database.db``.

    Reused as it is when ``sfm/database.json`` says it was made from the same frames with the same
    feature and matching options and seed. When only the pairs or the seed differ, its cameras,
    images and features are copied, its matches dropped and the pairs matched again
    (``MatchRun.features_reused``); so is ``features_from``'s (a database kept aside by the retries,
    with its own record beside it), which is looked at first. Extraction is a sixth of the poses stage
    on 12 MP photos (33-37 of 210-250 s on 100), and features never depend on the seed."""
    import pycolmap

    from . import features as opencv_features

    database = ws.sfm / "database.db"
    record = record_of(database)
    device = fingerprint["device"]
    extractor = resolve_extractor(options.features, device)
    made_with = {"options": {k: fingerprint["options"][k] for k in _MATCHING_FIELDS},
                 "device": device, "seed": options.seed, "pycolmap": fingerprint["pycolmap"],
                 "frames": fingerprint["frames"]}
    made_with = json.loads(json.dumps(made_with))
    before, stats = _made_with(database)
    if before == made_with:
        return MatchRun(database, True, **stats)
    candidates = ([(features_from, *_made_with(features_from))] if features_from is not None else []) + \
        [(database, before, stats)]
    source = None
    for candidate, had, had_stats in candidates:
        if had is not None and _features_part(had) == _features_part(made_with):
            source, stats = candidate, had_stats
            break
    # Built under a temporary name: a killed run leaves no database that looks complete.
    tmp = ws.sfm / "database.tmp.db"
    for stale in (tmp,) if source == database else (tmp, record):
        if stale.exists():
            stale.unlink()

    root, names = image_root(frames)
    sizes = {(f.width, f.height) for f in frames}
    if options.camera is not None and len(sizes) != 1:
        raise InputError(f"{root}: --camera gives one camera but the images have {len(sizes)} sizes")
    cameras, prior = cameras_for(frames, options), camera_prior(frames, options)
    threads = options.feature_threads if options.feature_threads > 0 else cores()
    jobs = [opencv_features.job_for(f, options) for f in frames]
    largest = max(frames, key=lambda f: f.width * f.height)
    run = MatchRun(database, False, extractor, device, prior,
                   list(opencv_features.feature_size(largest.width, largest.height, options.max_image_size)),
                   0.0, 1, 0.0, 0.0, 0.0, 0, 0)

    def check_cancelled(done, total):
        progress.update(0.25 * done / total, None, f"features {done}/{total}")

    try:
        t = time.perf_counter()
        if source is not None:
            _copy_features(source, tmp)
            run.features_reused = True
            for k in ("workers", "features_per_image", "camera_prior", "feature_size"):
                if k in stats:
                    setattr(run, k, stats[k])
        else:
            register_images(tmp, cameras, names)
            if extractor == "opencv":
                try:
                    res = opencv_features.extract_features(tmp, list(range(1, len(frames) + 1)), jobs, threads,
                                                           check_cancelled)
                except OSError as exc:
                    raise InputError(str(exc)) from None
                run.workers, run.features_per_image = res.workers, round(res.features / len(frames), 1)
                run.extraction_seconds = time.perf_counter() - t
            else:
                _colmap_extract(tmp, root, names, frames, options, device, threads, token)
                run.extraction_seconds = run.colmap_seconds = time.perf_counter() - t
                run.workers = threads
                run.features_per_image = round(_count_keypoints(tmp) / len(frames), 1)
        if token.is_cancelled:
            raise Cancelled("cancelled during poses")
        progress.update(0.25, None, "pairs")

        t = time.perf_counter()
        pairs, skipped = candidate_pairs(tmp, names, options)
        run.pairs_tried, run.pairs_skipped = len(pairs), skipped
        matched = _match(ws, tmp, pairs, options, device, token, progress)
        run.matching_seconds = time.perf_counter() - t
        run.colmap_seconds += matched
        if token.is_cancelled:
            raise Cancelled("cancelled during poses")
        run.pairs_verified = _count_verified(tmp)
        if record.exists():  # the record goes first: a database without one is never reused
            record.unlink()
        os.replace(tmp, database)
    finally:
        if tmp.exists():  # a cancelled or failed build leaves nothing behind
            tmp.unlink()
    write_json(record, {"made_with": made_with, "stats": run.stats()})
    return run


def _copy_features(source: Path, target: Path) -> None:
    """``source``'s cameras, images and features into a new database ``target``, with no matches.

    SQLite's own backup copies it (with what its journal still holds); the matches and two-view
    geometries are then dropped, so matching writes them as into a fresh database."""
    import sqlite3

    import pycolmap

    src, dst = sqlite3.connect(str(source)), sqlite3.connect(str(target))
    try:
        src.backup(dst)
    finally:
        dst.close()
        src.close()
    db = pycolmap.Database.open(str(target))
    try:
        db.clear_matches()
        db.clear_two_view_geometries()
    finally:
        db.close()


def _colmap_extract(database, root, names, frames, options, device, threads, token) -> None:
    import pycolmap

    from .features import feature_count

    reader = pycolmap.ImageReaderOptions()  # only read for images not in the database: none
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.num_threads = threads  # an explicit count also avoids pycolmap's "all threads" warning
    extraction.max_image_size = options.max_image_size if options.max_image_size > 0 else -1
    extraction.sift.max_num_features = max(feature_count(f.width, f.height, options) for f in frames)
    extraction.use_gpu = device == "cuda"
    sizes = {(f.width, f.height) for f in frames}
    camera_mode = pycolmap.CameraMode.SINGLE if len(sizes) == 1 else pycolmap.CameraMode.PER_IMAGE
    pycolmap.extract_features(database, root, image_names=names, camera_mode=camera_mode,
                              reader_options=reader, extraction_options=extraction,
                              device=pycolmap.Device.cuda if device == "cuda" else pycolmap.Device.cpu,
                              cancellation_token=token)


def _match(ws, database, pairs, options, device, token, progress) -> float:
    """Match and verify ``pairs`` (names) with pycolmap, in ``match_processes`` processes; the seconds
    inside pycolmap."""
    if not pairs:
        return 0.0
    block = match_block(len({name for pair in pairs for name in pair}), options)
    processes = match_processes(len(pairs), options.match_processes, cores(), device)
    where = f" in {processes} processes" if processes > 1 else ""
    progress.update(0.25, None, f"matching {len(pairs)} pairs{where}")
    t = time.perf_counter()
    pairs_file = write_pairs(ws.sfm / "pairs.txt", pairs)  # the record of what was matched, either way
    if processes == 1:
        match_pairs(database, pairs_file, block, options.seed, device, token)
    else:
        match_in_processes(database, pairs, processes, block, options.seed, device, token, options.verbose)
    return time.perf_counter() - t


def _count_verified(database: Path) -> int:
    import pycolmap

    db = pycolmap.Database.open(str(database))
    try:
        pair_ids, _ = db.read_two_view_geometry_num_inliers()
        return len(pair_ids)
    finally:
        db.close()


def _count_keypoints(database: Path) -> int:
    import pycolmap

    db = pycolmap.Database.open(str(database))
    try:
        return int(db.num_keypoints())
    finally:
        db.close()


def cameras_for(frames: list[Frame], options: PosesOptions) -> list[tuple[object, list[int]]]:
    """The pycolmap cameras of the frames, each with the indices of the frames it takes.

    Known intrinsics (``options.camera``): one fixed PINHOLE camera. Else SIMPLE_RADIAL cameras with
    the principal point at the centre and the focal length from the photo's EXIF (``Frame.focal_px``)
    or ``prior_focal_factor`` x max(width, height), as a prior that bundle adjustment refines. Frames
    of one size and one EXIF focal length share a camera; frames of several sizes without one get a
    camera each, without the prior flag (COLMAP's own rule when a focal length is guessed).
    """
    import pycolmap

    def camera(model, params, w, h, prior):
        cam = pycolmap.Camera.create_from_model_name(1, model, float(params[0]), int(w), int(h))
        cam.params = [float(v) for v in params]
        cam.has_prior_focal_length = prior
        return cam

    sizes = {(f.width, f.height) for f in frames}
    if options.camera is not None:
        (w, h), = sizes
        return [(camera("PINHOLE", options.camera, w, h, True), list(range(len(frames))))]
    groups: dict[tuple, list[int]] = {}
    for i, fr in enumerate(frames):
        focal = fr.focal_px
        key = (fr.width, fr.height, round(focal, 1) if focal else None)
        if key[2] is None and len(sizes) > 1:
            key = key + (i,)  # a guessed focal length per image
        groups.setdefault(key, []).append(i)
    cameras = []
    for key, members in groups.items():
        w, h, focal = key[:3]
        guessed = focal is None
        f = options.prior_focal_factor * max(w, h) if guessed else float(focal)
        prior = not guessed or len(sizes) == 1
        cameras.append((camera("SIMPLE_RADIAL", (f, w / 2.0, h / 2.0, 0.0), w, h, prior), members))
    cameras.sort(key=lambda cm: cm[1][0])
    return cameras


def camera_prior(frames: list[Frame], options: PosesOptions) -> str:
    """Which prior the cameras' focal lengths start from (``MatchRun.camera_prior``)."""
    if options.camera is not None:
        return "given"
    exif = sum(1 for f in frames if f.focal_px is not None)
    if exif == len(frames):
        return "exif"
    if exif == 0:
        return "image size"
    return f"exif for {exif}, image size for {len(frames) - exif}"


def register_images(database: Path, cameras, names: list[str]) -> None:
    """Write cameras, their rigs, one frame per image and the images into a new database, ids in
    frame order (1, 2, ...), as pycolmap's extraction would but in an order no thread can change.
    Extraction then only adds keypoints and descriptors to these images.
    """
    import pycolmap

    db = pycolmap.Database.open(str(database))
    try:
        for camera_id, (cam, members) in enumerate(cameras, start=1):
            cam.camera_id = camera_id
            db.write_camera(cam, use_camera_id=True)
            rig = pycolmap.Rig(rig_id=camera_id)
            rig.add_ref_sensor(cam.sensor_id)
            db.write_rig(rig, use_rig_id=True)
            for i in members:
                image_id = i + 1
                image = pycolmap.Image(name=names[i], camera_id=camera_id, image_id=image_id)
                db.write_image(image, use_image_id=True)
                frame = pycolmap.Frame(frame_id=image_id, rig_id=camera_id)
                frame.add_data_id(image.data_id)
                db.write_frame(frame, use_frame_id=True)
    finally:
        db.close()

