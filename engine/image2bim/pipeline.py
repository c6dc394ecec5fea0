"""The pipeline: chains the stages, nothing else.

    frames -> [segment] -> poses -> cloud | nerf -> orient -> walls -> openings -> layout -> export

A point cloud alone (``--cloud`` without images: a laser scan) skips what needs views:

    cloud (ingest: read, metres, voxels, labels) -> orient -> walls -> openings (holes) -> layout -> export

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


def _stage_runner(result: RunResult, progress: Progress):
    """``stage(name, fn, *args)``: run one stage, timed, recorded in ``result`` and shown in ``progress``."""

    def stage(name, fn, *args):
        progress.start_stage(name)
        t0 = time.perf_counter()
        res = fn(*args)
        skipped = bool(getattr(res, "skipped", False))
        result.stages.append(StageRun(name, time.perf_counter() - t0, skipped, res))
        progress.end_stage("skipped" if skipped else None)
        return res

    return stage


def _from_cloud_on(stage, ws: Workspace, options: RunOptions, result: RunResult, run_info: dict,
                   progress: Progress) -> RunResult:
    """The stages after the cloud, whichever way it came: orient to openings; with a door height,
    the doors' heights measured on the walls (``door-height``), and orient, walls and openings once more
    with them when they move the scale by more than its error;
    layout and export; then the rescale by known lengths (they are measured on the walls, so they
    rescale a finished run: orient, walls, openings and export once more; seconds)."""
    from . import export, layout, openings, orient, walls
    from .rescale import lifted_doors, lifted_memo, measures_lifted

    # A door cue measured on the walls by an earlier run of these stages (``rescale.lifted_doors``).
    lifted, measured = lifted_memo(ws, options.orient, options.walls, options.openings)
    stage("orient", orient.orient_and_scale, ws, options.orient, progress, lifted)
    stage("walls", walls.extract_walls, ws, options.walls, progress)
    stage("openings", openings.extract_openings, ws, options.openings, progress)
    if measures_lifted(options.orient, options.openings) and not measured:
        stage("door-height", lifted_doors, ws, options.orient, options.walls, options.openings, progress)
    stage("layout", layout.arrange_layout, ws, options.layout, progress)
    run_info = dict(run_info, stage_seconds={s.name: round(s.seconds, 3) for s in result.stages})
    stage("export", export.export_bim, ws, run_info, progress)
    if options.orient.known_lengths or options.orient.known_distances:
        from .rescale import rescale

        t0 = time.perf_counter()
        res = rescale(ws, {}, progress, options.walls, options.openings)
        result.stages.append(StageRun("rescale", time.perf_counter() - t0, False, res))
    return result


def run_pipeline(images, out, masks=None, options: RunOptions | None = None,
                 progress: Progress | None = None, cloud: str | None = None,
                 dataparser_transforms: str | None = None) -> RunResult:
    """Run every stage for ``images`` (a folder or a video) into the workspace ``out``.

    ``images`` None with a ``cloud``: the cloud alone (any format ``ingest`` reads, in
    ``options.ingest.units``); see ``cloud_only_options`` for what changes.

    ``masks``: a folder of label masks (one PNG per image, same stem); without it the segment stage
    makes them from the models in ``options.segment``. ``cloud``: an external labelled point cloud
    (e.g. from ``ns-export pointcloud``) that replaces the cloud stage; its labels come from a
    ``label`` field or, through ``options.frames.label_format``, from its colours. Poses are still
    needed (the normals point toward the cameras, and "lift" projects the masks); without masks the
    openings fall back to the paper's DBSCAN on the cloud's labelled points.
    ``dataparser_transforms``: nerfstudio's file, to map its re-oriented points back onto our poses.
    """
    from . import frames, poses

    options = options or RunOptions()
    progress = progress or Progress()
    if images is None:
        if cloud is None:
            raise InputError("run: give IMAGES (a folder or a video), or --cloud FILE for a point cloud alone")
        return _run_cloud_only(out, cloud, cloud_only_options(options), progress)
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

    stage = _stage_runner(result, progress)

    stage("frames", frames.prepare_frames, ws, images, masks, options.frames, progress)
    if masks is None and cloud is None:
        from .segment.stage import segment_frames

        stage("segment", segment_frames, ws, options.segment, progress)
    stage("poses", poses.estimate_poses, ws, options.poses, progress)
    if backend == "external":
        from .ingest.external import import_external_cloud

        stage("cloud", import_external_cloud, ws, cloud, options.frames.label_format,
              options.frames.palette_tolerance, dataparser_transforms)
    elif backend == "nerf":
        from .nerf.stage import build_nerf_cloud

        stage("nerf", build_nerf_cloud, ws, options.nerf, progress)
    else:
        from . import cloud as sparse_cloud

        stage("cloud", sparse_cloud.build_labelled_cloud, ws, options.cloud, progress)
    return _from_cloud_on(stage, ws, options, result, {"backend": backend, "backend_reason": reason}, progress)


def run_warnings(ws) -> str:
    """The run's warning lines, each ending in a newline (empty when there are none): the poses'
    (``pose_warnings``) and what no photo showed whole (``extent_warnings``). The CLI prints them last,
    the service puts them in a finished job's summary and Import from images shows them."""
    return pose_warnings(ws) + extent_warnings(ws)


def extent_warnings(ws) -> str:
    """Lines naming the walls whose top no view saw and the openings with an edge no view measured:
    their sizes are lower bounds (the highest wall the photos showed; the envelope of the views that
    saw the opening cut). A walk that looks down at a blank room leaves its walls 0.5-0.9 m short
    without a word otherwise."""
    from .artifacts.openings import load_openings
    from .artifacts.walls import load_walls

    out = ""
    if ws.walls_json.exists():
        low = [w for w in load_walls(ws) if w.height_from == "wall_top"]
        if low:
            out += (f"WARNING: no photo shows the top of {len(low)} wall(s) ({', '.join(w.id for w in low[:4])}"
                    f"{' ...' if len(low) > 4 else ''}): their heights, {min(w.height for w in low):.2f}-"
                    f"{max(w.height for w in low):.2f} m, are the highest the photos show (photograph where the "
                    "walls meet the ceiling or the roof, or give the heights in Revit)\n")
    if ws.openings_json.exists():
        found = load_openings(ws)
        cut = [o for o in found.windows + found.doors if o.get("edges_measured", 4) < 4]
        if cut:
            out += (f"WARNING: no photo shows {len(cut)} opening(s) whole ({', '.join(o['id'] for o in cut[:4])}"
                    f"{' ...' if len(cut) > 4 else ''}): the edges no photo shows are where the photos stop "
                    "(their sizes are lower bounds)\n")
    return out


def pose_warnings(ws) -> str:
    """Lines naming the strongly matched photo pairs the model contradicts (``poses.consistency``),
    the frames left out because placing them did (``poses.mapping``), and the models of frames that
    could not be joined to the rest (``poses.join``), each ending in a newline; empty when there are
    none."""
    from .stages import read_record

    counts = (read_record(ws, "poses") or {}).get("counts", {})

    def named(pairs):
        return ", ".join(f"{p['frames'][0]} / {p['frames'][1]} ({p['off_deg']:.0f} deg, {p['inliers']} inliers)"
                         for p in pairs[:3])

    out = ""
    pairs = counts.get("contradicted_pairs") or []
    if pairs:
        out += (f"WARNING: the camera poses contradict {len(pairs)} strongly matched photo pair(s): {named(pairs)}; "
                "part of the model may be placed wrongly there (take more photos where the walk passes "
                "between them; report.json, stages: poses)\n")
    rejected = counts.get("second_pass_rejected") or []
    if rejected:
        left = counts.get("unregistered") or []
        out += (f"WARNING: {len(left)} frame(s) were left out ({', '.join(left[:3])}{' ...' if len(left) > 3 else ''}): "
                f"placing them contradicted {len(rejected)} strongly matched photo pair(s): {named(rejected)} "
                "(take more photos where the walk passes between them)\n")
    # A model set aside whose frames the second pass then placed one by one left nothing out.
    for aside in (counts.get("join_set_aside") or []) if counts.get("unregistered") else []:
        out += (f"WARNING: {aside['images']} frame(s) mapped as a model of their own could not be joined to the "
                f"rest: {aside['reason']} (take more photos where the walk passes between them)\n")
    return out


def cloud_only_options(options: RunOptions) -> RunOptions:
    """A cloud without views: openings by holes (``lift`` needs masks; ``dbscan`` stays when asked),
    door heights from the points alone, and, with no scale cue given, the scale "given" as 1: the
    ingest stage has already turned ``--units`` into metres, so orient only levels and centres."""
    from dataclasses import replace

    o = options.orient
    method = "holes" if options.openings.method == "lift" else options.openings.method
    cued = any(v is not None for v in (o.scale, o.door_height_m, o.ceiling_height_m, o.marker_size_m, o.metric_poses))
    orient = replace(o, door_from_masks=False, use_gps=False,
                     scale=o.scale if cued or o.known_lengths or o.known_distances else 1.0)
    return replace(options, orient=orient, openings=replace(options.openings, method=method))


def _run_cloud_only(out, cloud, options: RunOptions, progress: Progress) -> RunResult:
    from .ingest import ingest_cloud

    ws = Workspace(out).create()
    result = RunResult(ws, backend="external", backend_reason=f"--cloud {cloud} without images "
                                                              f"(openings by {options.openings.method})")
    stage = _stage_runner(result, progress)
    stage("cloud", ingest_cloud, ws, cloud, options.ingest, progress)
    return _from_cloud_on(stage, ws, options, result,
                          {"backend": "external", "backend_reason": result.backend_reason, "input": "cloud"}, progress)
