"""Incremental mapping of a poses run, and the registered views of the model it keeps.

``incremental_map`` runs pycolmap's incremental mapper (``num_threads`` and ``seed`` from the
options: one thread and a fixed seed make it repeat exactly), keeps the model with the most
registered images, joins the other models onto it (``poses.join``) and registers the frames left
over into it in a second pass; ``write_model``
puts it in place as ``sfm/0`` by renaming a complete folder. ``colmap_log`` quiets pycolmap's INFO lines, ``cancel_watch`` forwards a job's cancel to pycolmap.
"""

from __future__ import annotations

import os
import shutil
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from ..artifacts.sfm import MODEL, model_dir
from ..errors import Cancelled
from ..geometry.camera import Intrinsics, Pose, View
from ..progress import Progress
from ..workspace import Workspace
from .join import join_models


@contextmanager
def colmap_log(pycolmap, verbose: bool):
    """pycolmap logs hundreds of INFO lines per run; show warnings and errors only unless verbose."""
    before = pycolmap.logging.minloglevel
    pycolmap.logging.minloglevel = 0 if verbose else 1
    try:
        yield
    finally:
        pycolmap.logging.minloglevel = before


@contextmanager
def cancel_watch(progress: Progress, token):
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


def mapping_options(options, weak: bool = False):
    """pycolmap's mapping options for a poses run; ``weak``: those of the second pass, which takes a
    view with half the inliers COLMAP asks for (15 of a third, against 30 of a quarter) and tries
    each view more often, for frames that show mostly blank wall and a little floor or furniture."""
    import pycolmap

    pipeline = pycolmap.IncrementalPipelineOptions()
    pipeline.num_threads = options.num_threads
    pipeline.random_seed = options.seed
    pipeline.ba_global_frames_ratio = options.ba_global_ratio
    pipeline.ba_global_points_ratio = options.ba_global_ratio
    pipeline.min_model_size = max(2, options.min_registered)
    pipeline.mapper.ba_global_ignore_redundant_points3D = bool(options.ba_skip_redundant_points)
    known = options.camera is not None
    pipeline.ba_refine_focal_length = not known
    pipeline.ba_refine_extra_params = not known
    pipeline.ba_refine_principal_point = False
    pipeline.mapper.abs_pose_refine_focal_length = not known
    pipeline.mapper.abs_pose_refine_extra_params = not known
    if weak:
        pipeline.multiple_models = False
        pipeline.mapper.abs_pose_min_num_inliers = options.weak_view_min_inliers
        pipeline.mapper.abs_pose_min_inlier_ratio = 0.15
        pipeline.mapper.max_reg_trials = 10
    return pipeline


@dataclass
class MappingRun:
    model: object
    """The kept pycolmap Reconstruction, or None."""
    first_pass: int
    """Images the first pass registered into the kept model."""
    second_pass: int
    """Images the second pass added to it."""
    seconds: float
    second_pass_rejected: list | None = None
    """The strongly matched pairs a second pass contradicted (``poses.consistency``), when its model
    was set aside for the first pass's for that reason; else None."""
    joined: tuple = ()
    """The other models of the first pass joined onto the kept one (``poses.join.Join``)."""
    join_set_aside: tuple = ()
    """Those that could not be joined: ``{"images": n, "reason": ...}``."""

    @property
    def joined_images(self) -> int:
        return sum(j.images for j in self.joined)


def incremental_map(ws, database, image_dir, frames, options, progress, token, check=None) -> MappingRun:
    """Incremental mapping, keeping the model with the most registered images, with the other models
    joined onto it where their shared points agree (``options.join_models``, ``poses.join``); then,
    when frames are left over and ``options.second_pass``, a second pass that registers them into
    that model with the weak-view settings (``mapping_options(weak=True)``).

    ``check(model)``: the strongly matched pairs a model contradicts (``poses.consistency``). The
    weak settings can place a block of frames turned as a whole on a dozen points (a walk through a
    doorway: the first pass had started it as a model of its own); when the grown model contradicts
    pairs the first pass's does not, the first pass's is kept (``keep_first_pass``) and its
    left-over frames stay unregistered, named by the stage."""
    import tempfile

    import pycolmap

    t0 = time.perf_counter()
    registered = [0]

    def next_image():
        registered[0] += 1
        try:
            progress.update(0.5 + 0.5 * min(registered[0], len(frames)) / len(frames), None, "mapping")
        except Cancelled:
            token.cancel()

    with tempfile.TemporaryDirectory(dir=ws.sfm, prefix="mapping.") as out:
        models = pycolmap.incremental_mapping(database, image_dir, out, options=mapping_options(options),
                                              next_image_callback=next_image, cancellation_token=token)
        if token.is_cancelled:
            raise Cancelled("cancelled during poses")
        if not models:
            return MappingRun(None, 0, 0, time.perf_counter() - t0)
        best = max(models.values(), key=lambda r: (r.num_reg_images(), r.num_points3D()))
        first = best.num_reg_images()
        joins, set_aside = [], []
        if options.join_models and len(models) > 1 and first < len(frames):
            best, joins, set_aside = join_models(best, [m for m in models.values() if m is not best], database,
                                                 image_dir, mapping_options(options), options, out, check, token)
            if token.is_cancelled:
                raise Cancelled("cancelled during poses")
        done = dict(joined=tuple(joins), join_set_aside=tuple(set_aside))
        placed = best.num_reg_images()
        if not options.second_pass or placed >= len(frames):
            return MappingRun(best, first, 0, time.perf_counter() - t0, **done)
        start = os.path.join(out, "second-pass-input")
        os.mkdir(start)
        best.write(start)
        again = pycolmap.incremental_mapping(database, image_dir, os.path.join(out, "second-pass"),
                                             options=mapping_options(options, weak=True), input_path=start,
                                             next_image_callback=next_image, cancellation_token=token)
        if token.is_cancelled:
            raise Cancelled("cancelled during poses")
        grown = max(again.values(), key=lambda r: (r.num_reg_images(), r.num_points3D()), default=None)
        if grown is not None and grown.num_reg_images() > placed:
            introduced = keep_first_pass(check(best), check(grown)) if check is not None else None
            if introduced:
                return MappingRun(best, first, 0, time.perf_counter() - t0, introduced, **done)
            return MappingRun(grown, first, grown.num_reg_images() - placed, time.perf_counter() - t0, **done)
        return MappingRun(best, first, 0, time.perf_counter() - t0, **done)


def keep_first_pass(first: list[dict], grown: list[dict]) -> list[dict] | None:
    """The pairs the grown model contradicts and the first pass's model does not, when there are
    any (then the first pass's model is kept); else None. Pairs are ``consistency.contradicted_pairs``'
    entries; a pair is its two frame names."""
    before = {tuple(sorted(p["frames"])) for p in first}
    introduced = [p for p in grown if tuple(sorted(p["frames"])) not in before]
    return introduced or None


def write_model(ws: Workspace, rec) -> None:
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


def view_of(name: str, image, camera) -> tuple[View, dict | None]:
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
