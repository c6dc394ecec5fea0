"""The pipeline: chains the stages, nothing else.

    frames -> [segment] -> poses -> cloud | nerf -> orient -> walls -> openings -> export

Every stage reads its inputs from the workspace and writes its outputs there, so a second run with
the same inputs and options skips what is done, and a changed option reruns that stage and the ones
after it (each stage compares its recorded fingerprint, see ``stages.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError
from .options import RunOptions
from .progress import Progress
from .workspace import Workspace


@dataclass
class StageRun:
    name: str
    seconds: float
    skipped: bool
    result: object = None


@dataclass
class RunResult:
    workspace: Workspace
    stages: list[StageRun] = field(default_factory=list)
    backend: str = "sparse"
    backend_reason: str = ""

    @property
    def bim_json(self) -> Path:
        return self.workspace.bim_json

    @property
    def seconds(self) -> float:
        return sum(s.seconds for s in self.stages)


def choose_backend(requested: str) -> tuple[str, str]:
    """``auto`` takes the NeRF backend when a CUDA GPU is present, else the sparse one; says why."""
    if requested in ("sparse", "nerf"):
        return requested, f"--backend {requested}"
    if requested != "auto":
        raise InputError(f"--backend: unknown backend {requested!r} (sparse, nerf or auto)")
    try:
        import torch  # noqa: F401  (optional extra)

        if torch.cuda.is_available():
            return "nerf", f"auto: CUDA GPU {torch.cuda.get_device_name(0)} present"
        return "sparse", "auto: torch installed but no CUDA GPU"
    except ImportError:
        return "sparse", "auto: torch not installed (pip install 'image2bim[nerf]')"


def run_pipeline(images, out, masks=None, options: RunOptions | None = None,
                 progress: Progress | None = None, cloud: str | None = None,
                 dataparser_transforms: str | None = None) -> RunResult:
    """Run every stage for ``images`` (a folder or a video) into the workspace ``out``.

    ``masks``: a folder of label masks (one PNG per image, same stem); without it the segment stage
    makes them from the models in ``options.segment``. ``cloud``: an external labelled point cloud
    (e.g. from ``ns-export pointcloud``) that replaces the cloud stage; its labels come from a
    ``label`` field or, through ``options.frames.label_format``, from its colours. Poses are still
    needed (the normals point toward the cameras, and "lift" projects the masks); without masks the
    openings fall back to the paper's DBSCAN on the cloud's labelled points.
    ``dataparser_transforms``: nerfstudio's file, to map its re-oriented points back onto our poses.
    """
    from . import export, frames, openings, orient, poses, walls

    options = options or RunOptions()
    progress = progress or Progress()
    ws = Workspace(out).create()
    if cloud is not None:
        backend, reason = "external", f"--cloud {cloud}"
        if masks is None and options.openings.method == "lift":
            from dataclasses import replace

            options = replace(options, openings=replace(options.openings, method="dbscan"))
            reason += " (no masks: openings by dbscan on the cloud)"
    else:
        backend, reason = choose_backend(options.backend)
    result = RunResult(ws, backend=backend, backend_reason=reason)

    def stage(name, fn, *args):
        progress.start_stage(name)
        t0 = time.perf_counter()
        res = fn(*args)
        seconds = time.perf_counter() - t0
        skipped = bool(getattr(res, "skipped", False))
        result.stages.append(StageRun(name, seconds, skipped, res))
        progress.end_stage("skipped" if skipped else None)
        return res

    stage("frames", frames.prepare_frames, ws, images, masks, options.frames, progress)
    if masks is None and cloud is None:
        from .segment.stage import segment_frames

        stage("segment", segment_frames, ws, options.segment, progress)
    stage("poses", poses.estimate_poses, ws, options.poses, progress)
    if backend == "external":
        from .nerf.external import import_external_cloud

        stage("cloud", import_external_cloud, ws, cloud, options.frames.label_format,
              options.frames.palette_tolerance, dataparser_transforms)
    elif backend == "nerf":
        from .nerf.stage import build_nerf_cloud

        stage("nerf", build_nerf_cloud, ws, options.nerf, progress)
    else:
        from . import cloud as sparse_cloud

        stage("cloud", sparse_cloud.build_labelled_cloud, ws, options.cloud, progress)
    stage("orient", orient.orient_and_scale, ws, options.orient, progress)
    stage("walls", walls.extract_walls, ws, options.walls, progress)
    stage("openings", openings.extract_openings, ws, options.openings, progress)
    run_info = {"backend": backend, "backend_reason": reason,
                "stage_seconds": {s.name: round(s.seconds, 3) for s in result.stages}}
    stage("export", export.export_bim, ws, run_info, progress)
    return result
