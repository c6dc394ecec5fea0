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
3. incremental mapping; the model with the most registered images is kept as ``ws.sfm/0``, with
   the other models joined onto it where the points they share agree (``join.py``: a walk through
   a doorway can leave each room a model of its own), and the frames still left over registered in
   a second pass with settings for weak views. When that model contradicts strongly matched pairs
   (``consistency.py``), matching and mapping run again with other fixed seeds (``retries``) and
   the model contradicting the fewest is kept (``_retried``).

Cameras: with known intrinsics (``PosesOptions.camera`` = fx, fy, cx, cy, from ``--camera``) every
frame shares one PINHOLE camera whose parameters stay fixed. Without them, frames of one size share a
SIMPLE_RADIAL camera starting at focal = ``prior_focal_factor`` x max(width, height) and the principal
point at the image centre; bundle adjustment refines focal length and the radial term k.

``ws.poses_json`` and ``ws.sfm/0`` are written through ``artifacts.sfm`` (pinhole intrinsics and
``cam_from_world`` per registered frame; distortion beside them, for phone and drone video |k| is
small and for the synthetic scenes 0; ``artifacts.sfm.load_reconstruction`` for exact projections).

The package: ``database.py`` (cameras, images, features and matches into the COLMAP database),
``pairs.py`` (which pairs to match), ``matching.py`` (matching them, in one process or several),
``mapping.py`` (incremental mapping and the model's views),
``join.py`` (models joined through their shared points), ``consistency.py`` (strongly matched pairs
the model contradicts: ``contradicted_pairs`` in the record, where a block of frames may be placed
wrongly).

Runs repeat bit for bit (same input, same machine, any ``feature_threads`` or ``match_processes``):
the cameras, rigs, frames and images are written into the database in frame order before pycolmap
extracts, so image ids no longer follow the order in which extraction threads finish (they did: on 11 photos the ids
of neighbouring frames swapped between runs, every pair's geometry was verified the other way round,
and the model had one 3D point more or less); matching runs one pycolmap worker per process (with two,
the raw matches of some pairs changed from run to run), and several processes write their matches back
in the pairs' order (``matching.py``); every two-view RANSAC has the same seed and the mapper
runs on ``num_threads=1`` with a fixed ``seed``. Features and matches are kept in
the database and reused when only the mapping options change (``sfm/database.json`` records what they
were made with), and the features alone when only the pairs or the seed change (a retry's case).
Too few registered images (below ``min_registered`` or ``min_registered_fraction``)
raise ``StageError("poses: only 3 of 56 images registered; ...")``. The result and the stage record
give ``colmap_seconds``, the time spent inside pycolmap, which the bench compares with the rest.
"""


from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..artifacts.frames import load_frames
from ..artifacts.sfm import load_views, model_dir, write_views
from ..errors import Cancelled, InputError, StageError
from ..geometry.camera import View
from ..options import PosesOptions
from ..progress import Progress
from ..stages import file_signature, is_fresh, options_dict, read_record, record_stage
from ..workspace import Workspace
from .consistency import contradicted_pairs
from .database import common_folder, features_and_matches, image_root, resolve_device
from .mapping import cancel_watch, colmap_log, incremental_map, view_of, write_model

STAGE = "poses"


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
    unregistered: list[str] = field(default_factory=list)
    """Frames the model could not place (frame order); the run went on without them."""
    counts: dict = field(default_factory=dict)
    """The stage record's counts: features, device, camera prior, pairs, seconds per step."""


def check_options(options: PosesOptions) -> None:
    """InputError naming the option when a value cannot work, before any work starts."""
    choices = {"features": ("auto", "opencv", "pycolmap"), "device": ("auto", "cpu", "cuda"),
               "matcher": ("auto", "sequential", "exhaustive")}
    for name, allowed in choices.items():
        if getattr(options, name) not in allowed:
            raise InputError(f"--{name.replace('_', '-')}: {getattr(options, name)!r} is not "
                             f"{', '.join(allowed[:-1])} or {allowed[-1]}")
    for name, low, high in (("max_image_size", 0, 100_000), ("max_num_features", 0, 65_536),
                            ("features_per_megapixel", 1, 100_000), ("min_num_features", 1, 65_536),
                            ("weak_view_min_inliers", 6, 10_000), ("match_cache_images", 1, 100_000),
                            ("check_min_inliers", 1, 1_000_000), ("join_min_inliers", 3, 1_000_000),
                            ("join_rounds", 1, 20)):
        value = getattr(options, name)
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise InputError(f"--{name.replace('_', '-')}: expected an integer {low}..{high}, got {value!r}")
    if 0 < options.max_image_size < 64:
        raise InputError(f"--max-image-size: {options.max_image_size} px is too small for features (0: full size)")
    if not 0.0 <= options.join_min_inlier_ratio <= 1.0:
        raise InputError(f"poses: join_min_inlier_ratio must be in 0..1, got {options.join_min_inlier_ratio!r}")
    if not 0.0 < options.join_max_reproj_px <= 100.0:
        raise InputError(f"poses: join_max_reproj_px must be in (0, 100], got {options.join_max_reproj_px!r}")
    if not 0.0 < options.check_max_rotation_deg <= 180.0:
        raise InputError(f"poses: check_max_rotation_deg must be in (0, 180], got {options.check_max_rotation_deg!r}")
    if not 0.0 <= options.min_pair_similarity <= 1.0 or not 0.0 < options.sift_contrast_threshold < 1.0:
        raise InputError("poses: min_pair_similarity must be in 0..1 and sift_contrast_threshold in (0, 1)")


def estimate_poses(ws: Workspace, options: PosesOptions = PosesOptions(),
                   progress: Progress | None = None) -> PosesResult:
    """Register the frames of ``ws`` with pycolmap and write ``ws.sfm`` and ``ws.poses_json``."""
    import pycolmap

    t0 = time.perf_counter()
    progress = progress or Progress()
    check_options(options)
    frames = load_frames(ws)
    image_dir, names = image_root(frames)
    device = resolve_device(options.device)
    opts = options_dict(options)
    # They change no result:
    for no_effect in ("verbose", "feature_threads", "match_cache_images", "match_processes"):
        opts.pop(no_effect, None)
    opts["device"] = device  # what "auto" became: a CPU and a GPU run differ
    fingerprint = {
        "options": opts,
        "device": device,
        "pycolmap": pycolmap.__version__,
        "frames": [{"name": f.name, "focal_px": f.focal_px, **file_signature(f.path)} for f in frames],
    }
    if is_fresh(ws, STAGE, fingerprint, [ws.poses_json, model_dir(ws)]):
        views = load_views(ws)
        counts = (read_record(ws, STAGE) or {}).get("counts", {})
        return PosesResult(views, len(views), len(frames), int(counts.get("points3D", 0)), 0.0, True, True,
                           time.perf_counter() - t0, model_dir(ws), list(counts.get("unregistered", [])), counts)

    ws.sfm.mkdir(parents=True, exist_ok=True)
    token = pycolmap.CancellationToken()
    name_of = dict(zip(names, (f.name for f in frames)))

    def attempt(o: PosesOptions, features_from: Path | None = None):
        if hasattr(pycolmap, "set_random_seed"):
            pycolmap.set_random_seed(o.seed)
        m = features_and_matches(ws, frames, o, fingerprint, progress, token, features_from)
        progress.update(0.5, None, "mapping")

        def checker(model):
            return contradicted_pairs(m.database, model, name_of, o.check_min_inliers, o.check_max_rotation_deg)

        return m, incremental_map(ws, m.database, image_dir, frames, o, progress, token, checker), checker

    try:
        with cancel_watch(progress, token), colmap_log(pycolmap, options.verbose):
            match, mapped, contradicted, retries, retry_seconds = _retried(ws, attempt, options)
    except InterruptedError as exc:  # how pycolmap reports a cancelled token
        raise Cancelled("cancelled during poses") from exc
    progress.check_cancelled()
    colmap_seconds = (0.0 if match.reused else match.colmap_seconds) + mapped.seconds + retry_seconds
    rec = mapped.model

    registered = rec.num_reg_images() if rec is not None else 0
    need = max(options.min_registered, int(np.ceil(options.min_registered_fraction * len(frames))))
    if registered < need:
        raise StageError(STAGE, (
            f"only {registered} of {len(frames)} images registered (need {need}); the frames may overlap "
            "too little or show too little texture: take more frames (a slower walk, --video-frames), "
            "give the camera with --camera fx,fy,cx,cy, or try matcher 'exhaustive'"))

    order = {f.name: i for i, f in enumerate(frames)}
    views, distortion = [], {}
    for image in rec.images.values():
        if not image.has_pose:
            continue
        name = name_of.get(image.name, Path(image.name).stem)
        view, dist = view_of(name, image, rec.cameras[image.camera_id])
        views.append(view)
        distortion[name] = dist
    views.sort(key=lambda v: order.get(v.name, len(order)))
    placed = {v.name for v in views}
    unregistered = [f.name for f in frames if f.name not in placed]

    # ``contradicted``: the pairs the kept model contradicts, checked before anything is written (the
    # record names them; beyond the retries, they change nothing).
    write_model(ws, rec)
    write_views(ws, views, distortion)
    seconds = time.perf_counter() - t0
    counts = {"images": len(frames), "registered": registered, "unregistered": unregistered,
              "points3D": rec.num_points3D(),
              "mean_reprojection_error_px": round(float(rec.compute_mean_reprojection_error()), 4),
              "colmap_seconds": round(colmap_seconds, 4), "matches_reused": match.reused,
              "features_reused": match.reused or match.features_reused,
              "features": match.extractor, "device": match.device, "camera_prior": match.camera_prior,
              "feature_size": match.feature_size, "features_per_image": match.features_per_image,
              "feature_workers": match.workers, "pairs_tried": match.pairs_tried,
              "pairs_verified": match.pairs_verified, "pairs_skipped": match.pairs_skipped,
              "contradicted_pairs": contradicted, "retries": retries,
              "second_pass_rejected": mapped.second_pass_rejected or [],
              "registered_first_pass": mapped.first_pass, "registered_joined": mapped.joined_images,
              "joined_models": [j.as_dict() for j in mapped.joined], "join_set_aside": list(mapped.join_set_aside),
              "registered_second_pass": mapped.second_pass,
              "seconds_extraction": 0.0 if match.reused else round(match.extraction_seconds, 4),
              "seconds_matching": 0.0 if match.reused else round(match.matching_seconds, 4),
              "seconds_mapping": round(mapped.seconds, 4)}
    record_stage(ws, STAGE, fingerprint, [ws.poses_json, model_dir(ws)], seconds, counts)
    return PosesResult(views, registered, len(frames), rec.num_points3D(), colmap_seconds, match.reused, False,
                       seconds, model_dir(ws), unregistered, counts)


def _retried(ws, attempt, options: PosesOptions) -> tuple[object, object, list[dict], list[dict], float]:
    """``attempt(options, features_from)`` (features, matches and mapping: ``(match, mapping, checker)``),
    again with seeds ``seed + 1`` .. ``seed + retries`` while the model contradicts strongly matched pairs
    (``checker``, ``consistency.contradicted_pairs``); returns the kept match and mapping (the model
    contradicting the fewest pairs, then registering the most frames, the earlier at a tie), the
    pairs its model contradicts, what each retry gave, and the seconds pycolmap spent in the
    attempts not kept.

    Incremental mapping can hang a block of frames on a weak link and place it turned: seed 150's
    apartment had frames 7-9 turned 107-114 degrees against pairs of up to 882 inliers, one room
    missing and a 9 m wall (IoU 0.55). Mapping again on the same matches with other seeds did not
    change that (8 pairs contradicted each time); the matches verified with another seed (its
    two-view RANSAC) gave models that contradicted none (IoU 0.995 and 0.998, every window and door).
    A run whose model contradicts nothing runs once, as before; the retries' seeds are fixed, so a
    rerun repeats them exactly. Each attempt's database is kept aside under its seed until one is
    chosen, which is put back as ``sfm/database.db``; a retry copies the features of the one before
    (``features_from``: only the verification and mapping depend on the seed)."""
    match, mapped, checker = attempt(options)
    pairs = checker(mapped.model) if mapped.model is not None else []
    if not pairs or options.retries <= 0:
        return match, mapped, pairs, [], 0.0

    def score(run, contradicted):
        return (len(contradicted), -(run.model.num_reg_images() if run.model is not None else 0))

    def seconds(m, run):
        return (0.0 if m.reused else m.colmap_seconds) + run.seconds

    kinds = ("db", "db-wal", "db-shm", "json")  # SQLite's journal files go with their database

    def aside(seed):
        return [ws.sfm / f"database.seed{seed}.{ext}" for ext in kinds]

    files = [ws.sfm / f"database.{ext}" for ext in kinds]
    best = (match, mapped, pairs, options.seed)
    tries, spent = [], seconds(match, mapped)
    for k in range(1, options.retries + 1):
        for f, g in zip(files, aside(options.seed + k - 1)):  # the last attempt's, kept aside
            if f.exists():
                os.replace(f, g)
        seed = options.seed + k
        m, run, chk = attempt(replace(options, seed=seed), aside(seed - 1)[0])
        contradicted = chk(run.model) if run.model is not None else []
        tries.append({"seed": seed, "registered": run.model.num_reg_images() if run.model is not None else 0,
                      "contradicted_pairs": len(contradicted), "seconds": round(seconds(m, run), 3)})
        spent += seconds(m, run)
        if run.model is not None and score(run, contradicted) < score(best[1], best[2]):
            best = (m, run, contradicted, seed)
        if not contradicted:
            break
    if best[3] != seed:  # put the kept attempt's database back; the others go
        for f in files:
            f.unlink(missing_ok=True)
        for f, g in zip(files, aside(best[3])):
            if g.exists():
                os.replace(g, f)
    for s in range(options.seed, seed + 1):
        for g in aside(s):
            g.unlink(missing_ok=True)
    return best[0], best[1], best[2], tries, spent - seconds(best[0], best[1])


__all__ = ["PosesResult", "check_options", "common_folder", "estimate_poses"]
