"""Stage "poses": camera poses and a sparse model with pycolmap (in-process, CPU).

``estimate_poses(ws)`` reads the frame list of stage "frames" and runs, with pycolmap:

1. SIFT extraction (``PosesOptions.max_num_features`` per image) into ``ws.sfm/database.db``;
2. matching: every pair for small sets, or each frame with its ``sequential_overlap`` successors
   (plus quadratic jumps 2, 4, 8, ... that help close loops) for ordered frames. ``matcher="auto"``
   matches exhaustively up to ``exhaustive_max`` images. Pairs follow the frames' natural order
   (``img2`` before ``img10``), which COLMAP's own sequential matcher, sorting by name, would not.
   Sequential pairs are joined by each frame's ``retrieval_neighbors`` most similar frames (tf-idf
   bags of SIFT words, vocabulary clustered from the frames themselves): on the synthetic facade's
   150 drone frames, sequential pairs alone registered 67 (14 partial models split at the
   building's corners); with retrieval all 150 register in one model;
3. incremental mapping; the model with the most registered images is kept as ``ws.sfm/0``.

Cameras: with known intrinsics (``PosesOptions.camera`` = fx, fy, cx, cy, from ``--camera``) every
frame shares one PINHOLE camera whose parameters stay fixed. Without them, frames of one size share a
SIMPLE_RADIAL camera starting at focal = ``prior_focal_factor`` x max(width, height) and the principal
point at the image centre; bundle adjustment refines focal length and the radial term k.

``ws.poses_json`` (``geometry.camera.views_to_json``, frame "sfm") holds, per registered frame, the
pinhole intrinsics fx, fy, cx, cy and ``cam_from_world``. Distortion is not carried into the pinhole
intrinsics: a SIMPLE_RADIAL camera's k is written beside them as ``"distortion": {"model":
"SIMPLE_RADIAL", "k": ...}`` and later stages that project with the pinhole model ignore it (for
phone and drone video, |k| is small; for the synthetic scenes it is 0). Consumers that need exact
projections should use ``load_reconstruction(ws)``.

``num_threads=1`` (mapping) and a fixed ``seed`` make a run repeat; extraction and matching use
``feature_threads`` (all cores by default): every RANSAC is seeded, so only the order in which pairs
reach the database varies, which moved camera centres by under a millimetre in a 4 m room (set
``feature_threads=1`` for bit-identical runs). Features and matches are kept in
the database and reused when only the mapping options change (``sfm/database.json`` records what they
were made with). Too few registered images (below ``min_registered`` or ``min_registered_fraction``)
raise ``StageError("poses: only 3 of 56 images registered; ...")``. The result and the stage record
give ``colmap_seconds``, the time spent inside pycolmap, which the bench compares with the rest.
"""

from __future__ import annotations

import json
import os
import shutil
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import write_json
from .errors import Cancelled, InputError, StageError
from .frames import Frame, load_frames
from .geometry.camera import Intrinsics, Pose, View, views_from_json, views_to_json
from .options import PosesOptions
from .progress import Progress
from .stages import file_signature, is_fresh, options_dict, read_record, record_stage
from .workspace import Workspace

STAGE = "poses"
MODEL = "0"
"""Sub-folder of ``ws.sfm`` holding the kept (largest) model."""

#: Options that change features or matches; the others only change mapping.
_MATCHING_FIELDS = ("camera", "prior_focal_factor", "matcher", "exhaustive_max", "sequential_overlap",
                    "max_num_features", "retrieval_neighbors", "retrieval_words")
_BOW_DESCRIPTORS = 1000
"""Descriptors per frame that go into its bag of words (a random subset: enough to rank frames)."""
_VOCAB_SAMPLE = 100
"""Descriptors per frame that the vocabulary is clustered from."""
_KMEANS_ITERATIONS = 5


@dataclass
class PosesResult:
    views: list[View]
    """Registered frames in frame order, ``cam_from_world`` in the sfm frame."""
    registered: int
    images: int
    points3D: int
    colmap_seconds: float
    """Seconds spent inside pycolmap in this call (0 when skipped)."""
    matches_reused: bool
    """True when features and matches came from an earlier run's database (only mapping ran)."""
    skipped: bool
    seconds: float
    model_dir: Path


def model_dir(ws: Workspace) -> Path:
    return ws.sfm / MODEL


def estimate_poses(ws: Workspace, options: PosesOptions = PosesOptions(),
                   progress: Progress | None = None) -> PosesResult:
    """Register the frames of ``ws`` with pycolmap and write ``ws.sfm`` and ``ws.poses_json``."""
    import pycolmap

    t0 = time.perf_counter()
    progress = progress or Progress()
    frames = load_frames(ws)
    image_dir = _common_folder(frames)
    opts = options_dict(options)
    for no_effect in ("verbose", "feature_threads"):  # they change no result
        opts.pop(no_effect, None)
    fingerprint = {
        "options": opts,
        "pycolmap": pycolmap.__version__,
        "frames": [{"name": f.name, **file_signature(f.path)} for f in frames],
    }
    if is_fresh(ws, STAGE, fingerprint, [ws.poses_json, model_dir(ws)]):
        views = load_views(ws)
        counts = (read_record(ws, STAGE) or {}).get("counts", {})
        return PosesResult(views, len(views), len(frames), int(counts.get("points3D", 0)), 0.0, True, True,
                           time.perf_counter() - t0, model_dir(ws))

    if hasattr(pycolmap, "set_random_seed"):
        pycolmap.set_random_seed(options.seed)
    ws.sfm.mkdir(parents=True, exist_ok=True)
    token = pycolmap.CancellationToken()
    colmap_seconds = 0.0
    try:
        with _cancel_watch(progress, token), _colmap_log(pycolmap, options.verbose):
            database, colmap_seconds, reused = _features_and_matches(
                ws, frames, image_dir, options, fingerprint, progress, token)
            progress.update(0.5, None, "mapping")
            t = time.perf_counter()
            rec = _map(ws, database, image_dir, frames, options, progress, token)
            colmap_seconds += time.perf_counter() - t
    except InterruptedError as exc:  # how pycolmap reports a cancelled token
        raise Cancelled("cancelled during poses") from exc
    progress.check_cancelled()

    registered = rec.num_reg_images() if rec is not None else 0
    need = max(options.min_registered, int(np.ceil(options.min_registered_fraction * len(frames))))
    if registered < need:
        raise StageError(STAGE, (
            f"only {registered} of {len(frames)} images registered (need {need}); the frames may overlap "
            "too little or show too little texture: take more frames (a slower walk, --video-frames), "
            "give the camera with --camera fx,fy,cx,cy, or try matcher 'exhaustive'"))

    name_of = {f.path.name: f.name for f in frames}
    order = {f.name: i for i, f in enumerate(frames)}
    views, distortion = [], {}
    for image in rec.images.values():
        if not image.has_pose:
            continue
        name = name_of.get(image.name, Path(image.name).stem)
        view, dist = _view(name, image, rec.cameras[image.camera_id])
        views.append(view)
        distortion[name] = dist
    views.sort(key=lambda v: order.get(v.name, len(order)))

    _write_model(ws, rec)
    doc = views_to_json(views, frame="sfm")
    for entry in doc["views"]:
        if distortion[entry["name"]] is not None:
            entry["distortion"] = distortion[entry["name"]]
    doc["model"] = str(model_dir(ws).relative_to(ws.root))
    write_json(ws.poses_json, doc)
    seconds = time.perf_counter() - t0
    counts = {"images": len(frames), "registered": registered, "points3D": rec.num_points3D(),
              "mean_reprojection_error_px": round(float(rec.compute_mean_reprojection_error()), 4),
              "colmap_seconds": round(colmap_seconds, 4), "matches_reused": reused}
    record_stage(ws, STAGE, fingerprint, [ws.poses_json, model_dir(ws)], seconds, counts)
    return PosesResult(views, registered, len(frames), rec.num_points3D(), colmap_seconds, reused, False,
                       seconds, model_dir(ws))


def load_views(ws: Workspace) -> list[View]:
    """The registered views of ``ws.poses_json``: intrinsics (pinhole) and ``cam_from_world``, sfm frame."""
    if not ws.poses_json.exists():
        raise StageError(STAGE, f"{ws.poses_json} does not exist; run the poses stage first")
    try:
        return views_from_json(json.loads(ws.poses_json.read_text(encoding="utf-8")))
    except (ValueError, KeyError, TypeError) as exc:
        raise StageError(STAGE, f"{ws.poses_json} is not a valid poses file ({exc})") from exc


def load_reconstruction(ws: Workspace):
    """The kept pycolmap ``Reconstruction`` (``ws.sfm/0``): cameras with distortion, images, 3D points."""
    import pycolmap

    path = model_dir(ws)
    if not (path / "images.bin").exists() and not (path / "images.txt").exists():
        raise StageError(STAGE, f"{path} holds no sparse model; run the poses stage first")
    return pycolmap.Reconstruction(str(path))


def parse_camera(text: str | None) -> tuple[float, float, float, float] | None:
    """``"fx,fy,cx,cy"`` (pixels) to ``PosesOptions.camera``; None passes through."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(np.isfinite(v) and v > 0 for v in values):
        raise InputError(f"--camera: expected four positive numbers fx,fy,cx,cy in pixels, got {text!r}")
    return values


@contextmanager
def _colmap_log(pycolmap, verbose: bool):
    """pycolmap logs hundreds of INFO lines per run; show warnings and errors only unless verbose."""
    before = pycolmap.logging.minloglevel
    pycolmap.logging.minloglevel = 0 if verbose else 1
    try:
        yield
    finally:
        pycolmap.logging.minloglevel = before


@contextmanager
def _cancel_watch(progress: Progress, token):
    """Forward the job's cancel event to pycolmap's token while pycolmap runs."""
    event = progress.cancel_event
    done = threading.Event()

    def watch():
        while not done.is_set():
            if event.wait(0.2):
                token.cancel()
                return

    thread = threading.Thread(target=watch, daemon=True) if event is not None else None
    if thread is not None:
        thread.start()
    try:
        yield
    finally:
        done.set()
        if thread is not None:
            thread.join()


def _common_folder(frames: list[Frame]) -> Path:
    if not frames:
        raise StageError(STAGE, "the frame list is empty")
    folders = {f.path.parent for f in frames}
    if len(folders) != 1:
        raise StageError(STAGE, f"frames come from {len(folders)} folders; pycolmap needs one image folder")
    return folders.pop()


def _features_and_matches(ws, frames, image_dir, options, fingerprint, progress, token):
    """Build (or reuse) ``sfm/database.db``; returns its path, the pycolmap seconds and whether reused."""
    import pycolmap

    database = ws.sfm / "database.db"
    record = ws.sfm / "database.json"
    made_with = {"options": {k: fingerprint["options"][k] for k in _MATCHING_FIELDS},
                 "seed": options.seed, "pycolmap": fingerprint["pycolmap"],
                 "frames": fingerprint["frames"]}
    made_with = json.loads(json.dumps(made_with))
    if database.exists() and record.exists():
        try:
            if json.loads(record.read_text(encoding="utf-8")) == made_with:
                return database, 0.0, True
        except ValueError:
            pass
    # Built under a temporary name: a killed run leaves no database that looks complete.
    tmp = ws.sfm / "database.tmp.db"
    for stale in (tmp, record):
        if stale.exists():
            stale.unlink()

    reader = pycolmap.ImageReaderOptions()
    sizes = {(f.width, f.height) for f in frames}
    if options.camera is not None:
        if len(sizes) != 1:
            raise InputError(f"{image_dir}: --camera gives one camera but the images have {len(sizes)} sizes")
        reader.camera_model = "PINHOLE"
        reader.camera_params = ",".join(repr(float(v)) for v in options.camera)
        camera_mode = pycolmap.CameraMode.SINGLE
    elif len(sizes) == 1:
        (w, h), = sizes
        reader.camera_model = "SIMPLE_RADIAL"
        reader.camera_params = f"{options.prior_focal_factor * max(w, h)!r},{w / 2.0!r},{h / 2.0!r},0.0"
        camera_mode = pycolmap.CameraMode.SINGLE
    else:
        reader.camera_model = "SIMPLE_RADIAL"
        reader.default_focal_length_factor = options.prior_focal_factor
        camera_mode = pycolmap.CameraMode.PER_IMAGE

    extraction = pycolmap.FeatureExtractionOptions()
    threads = options.feature_threads if options.feature_threads > 0 else _cores()
    extraction.num_threads = threads  # an explicit count also avoids pycolmap's "all threads" warning
    extraction.sift.max_num_features = options.max_num_features
    matching = pycolmap.FeatureMatchingOptions()
    matching.num_threads = threads
    verification = pycolmap.TwoViewGeometryOptions()
    verification.ransac.random_seed = options.seed  # per pair, so any thread gives the same result
    names = [f.path.name for f in frames]

    try:
        t = time.perf_counter()
        pycolmap.extract_features(tmp, image_dir, image_names=names, camera_mode=camera_mode,
                                  reader_options=reader, extraction_options=extraction,
                                  device=pycolmap.Device.cpu, cancellation_token=token)
        seconds = time.perf_counter() - t
        progress.update(0.25, None, "matching")

        pairs = _pairs(names, options)
        if pairs is not None and options.retrieval_neighbors > 0:
            pairs = sorted(set(pairs) | set(_retrieval_pairs(tmp, names, options)),
                           key=lambda ab: (names.index(ab[0]), names.index(ab[1])))
        if pairs is None:
            t = time.perf_counter()
            pycolmap.match_exhaustive(tmp, matching_options=matching, verification_options=verification,
                                      device=pycolmap.Device.cpu, cancellation_token=token)
        else:
            pairs_file = ws.sfm / "pairs.txt"
            pairs_file.write_text("".join(f"{a} {b}\n" for a, b in pairs), encoding="utf-8")
            pairing = pycolmap.ImportedPairingOptions()
            pairing.match_list_path = str(pairs_file)
            t = time.perf_counter()
            pycolmap.match_image_pairs(tmp, matching_options=matching, pairing_options=pairing,
                                       verification_options=verification, device=pycolmap.Device.cpu,
                                       cancellation_token=token)
        seconds += time.perf_counter() - t
        if token.is_cancelled:
            raise Cancelled("cancelled during poses")
        os.replace(tmp, database)
    finally:
        if tmp.exists():  # a cancelled or failed build leaves nothing behind
            tmp.unlink()
    write_json(record, made_with)
    return database, seconds, False


def _cores() -> int:
    """CPU cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _pairs(names: list[str], options: PosesOptions) -> list[tuple[str, str]] | None:
    """Image pairs to match in frame order, or None for every pair (exhaustive)."""
    matcher = options.matcher
    if matcher == "auto":
        matcher = "exhaustive" if len(names) <= options.exhaustive_max else "sequential"
    if matcher == "exhaustive":
        return None
    if matcher != "sequential":
        raise InputError(f"poses matcher: {options.matcher!r} is not auto, sequential or exhaustive")
    pairs = set()
    for i in range(len(names)):
        steps = set(range(1, options.sequential_overlap + 1))
        steps |= {2 ** k for k in range(1, 31) if 2 ** k < len(names)}  # COLMAP's quadratic overlap
        pairs |= {(i, i + s) for s in steps if i + s < len(names)}
    return [(names[a], names[b]) for a, b in sorted(pairs)]


def _retrieval_pairs(database: Path, names: list[str], options: PosesOptions) -> list[tuple[str, str]]:
    """Each frame with its ``retrieval_neighbors`` most similar frames, in frame order.

    Similarity is the cosine of tf-idf bags of visual words (Sivic and Zisserman's video retrieval),
    with a small vocabulary clustered from the frames' own SIFT descriptors, so nothing is
    downloaded. It links what sequential pairs miss: passes at other heights, a walk's loop.
    """
    import pycolmap

    rng = np.random.default_rng(options.seed)
    db = pycolmap.Database.open(str(database))
    try:
        ids = {image.name: image.image_id for image in db.read_all_images()}
        descriptors = []
        for name in names:
            d = np.asarray(db.read_descriptors(ids[name]).data, dtype=np.float32)
            if len(d) > _BOW_DESCRIPTORS:
                d = d[np.sort(rng.choice(len(d), _BOW_DESCRIPTORS, replace=False))]
            descriptors.append(d)
    finally:
        db.close()
    sample = np.concatenate([d[:_VOCAB_SAMPLE] for d in descriptors if len(d)])
    k = min(options.retrieval_words, len(sample))
    if k < 2:
        return []
    words = sample[rng.choice(len(sample), k, replace=False)]
    for _ in range(_KMEANS_ITERATIONS):  # Lloyd's k-means, a few rounds are enough for retrieval
        nearest = _nearest_word(sample, words)
        sums = np.zeros_like(words)
        np.add.at(sums, nearest, sample)
        counts = np.bincount(nearest, minlength=k)
        filled = counts > 0
        words[filled] = sums[filled] / counts[filled, None]
    bags = np.zeros((len(names), k))
    for i, d in enumerate(descriptors):
        if len(d):
            bags[i] = np.bincount(_nearest_word(d, words), minlength=k)
    idf = np.log(len(names) / np.maximum((bags > 0).sum(axis=0), 1))
    vectors = bags * idf
    vectors /= np.maximum(np.linalg.norm(vectors, axis=1, keepdims=True), 1e-12)
    similarity = vectors @ vectors.T
    np.fill_diagonal(similarity, -np.inf)
    pairs = set()
    for i in range(len(names)):
        for j in np.argsort(-similarity[i], kind="stable")[:options.retrieval_neighbors]:
            pairs.add((min(i, int(j)), max(i, int(j))))
    return [(names[a], names[b]) for a, b in sorted(pairs)]


def _nearest_word(descriptors: np.ndarray, words: np.ndarray) -> np.ndarray:
    """Index of the nearest word (squared Euclidean distance) for each descriptor row."""
    return np.argmin((words ** 2).sum(axis=1)[None, :] - 2.0 * descriptors @ words.T, axis=1)


def _map(ws, database, image_dir, frames, options, progress, token):
    """Incremental mapping; the model with the most registered images, or None."""
    import tempfile

    import pycolmap

    pipeline = pycolmap.IncrementalPipelineOptions()
    pipeline.num_threads = options.num_threads
    pipeline.random_seed = options.seed
    pipeline.min_model_size = max(2, options.min_registered)
    known = options.camera is not None
    pipeline.ba_refine_focal_length = not known
    pipeline.ba_refine_extra_params = not known
    pipeline.ba_refine_principal_point = False
    pipeline.mapper.abs_pose_refine_focal_length = not known
    pipeline.mapper.abs_pose_refine_extra_params = not known
    registered = [0]

    def next_image():
        registered[0] += 1
        try:
            progress.update(0.5 + 0.5 * min(registered[0], len(frames)) / len(frames), None, "mapping")
        except Cancelled:
            token.cancel()

    with tempfile.TemporaryDirectory(dir=ws.sfm, prefix="mapping.") as out:
        models = pycolmap.incremental_mapping(database, image_dir, out, options=pipeline,
                                              next_image_callback=next_image, cancellation_token=token)
    if token.is_cancelled:
        raise Cancelled("cancelled during poses")
    if not models:
        return None
    return max(models.values(), key=lambda r: (r.num_reg_images(), r.num_points3D()))


def _write_model(ws: Workspace, rec) -> None:
    """Write the kept model as ``sfm/0`` by renaming a complete folder into place."""
    final = model_dir(ws)
    tmp = ws.sfm / f"{MODEL}.tmp"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    rec.write(str(tmp))
    if final.exists():
        shutil.rmtree(final)  # our own previous model, replaced by the new one
    os.replace(tmp, final)


def _view(name: str, image, camera) -> tuple[View, dict | None]:
    """Pinhole ``View`` of a pycolmap image, and the distortion left out of it (None if none)."""
    w, h = int(camera.width), int(camera.height)
    intr = Intrinsics(float(camera.focal_length_x), float(camera.focal_length_y),
                      float(camera.principal_point_x), float(camera.principal_point_y), w, h)
    model = camera.model.name if hasattr(camera.model, "name") else str(camera.model)
    extra = [float(camera.params[i]) for i in camera.extra_params_idxs()]
    dist = None
    if extra:
        dist = {"model": model, "params": extra}
        if model in ("SIMPLE_RADIAL", "RADIAL"):
            dist["k"] = extra[0]
    cam_from_world = image.cam_from_world()
    R = np.asarray(cam_from_world.rotation.matrix(), dtype=float)
    t = np.asarray(cam_from_world.translation, dtype=float)
    return View(name, intr, Pose(R, t)), dist
