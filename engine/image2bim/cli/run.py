"""``image2bim run IMAGES --out OUT``: the whole pipeline, resumable."""

from __future__ import annotations

import json
import sys
from dataclasses import replace

from ..errors import InputError


def register(sub) -> None:
    p = sub.add_parser("run", help="images (or a video) and label masks -> bim.json",
                       description="Run the pipeline on IMAGES (a folder of images or a video file) "
                                   "into the workspace OUT. A second run resumes and skips what is done.")
    add_run_arguments(p)
    p.set_defaults(func=main)


def add_run_arguments(p) -> None:
    p.add_argument("images", help="folder of images, or a video file (frames taken evenly)")
    p.add_argument("--out", required=True, help="workspace folder (created; reused to resume)")
    p.add_argument("--masks", help="folder with one label PNG per image, same stem")
    p.add_argument("--labels", default="ids",
                   help="how masks encode classes: ids (0 bg, 1 wall, 2 window, 3 door, 4 floor, "
                        "5 ceiling), paper-exterior, paper-interior, or a PALETTE.json")
    p.add_argument("--camera", help="known pinhole intrinsics fx,fy,cx,cy in pixels")
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--scale", type=float, help="metres per reconstruction unit")
    scale.add_argument("--door-height", type=float, metavar="M",
                       help="the doors are M metres tall: scale = M / median measured door height")
    p.add_argument("--preset", default="default", help="named option set: default, indoor-walk, drone-survey")
    p.add_argument("--openings", dest="opening_method", choices=["lift", "dbscan"],
                   help="how windows and doors are found (default: lift)")
    p.add_argument("--backend", choices=["sparse", "nerf", "auto"],
                   help="labelled reconstruction: sparse SfM points (default), a semantic NeRF, or auto "
                        "(nerf when a CUDA GPU is present)")
    p.add_argument("--nerf-preset", choices=["gpu", "cpu-test"],
                   help="NeRF option set: gpu (the defaults) or cpu-test (a tiny model, seconds on a CPU)")
    p.add_argument("--nerf-steps", type=int, metavar="N", help="NeRF training iterations")
    p.add_argument("--video-frames", type=int, help="frames taken from a video input")
    p.add_argument("--cloud", metavar="PLY",
                   help="a labelled point cloud (e.g. from ns-export pointcloud) used instead of the "
                        "cloud stage; labels from its label field or, with --labels, its colours")
    p.add_argument("--dataparser-transforms", metavar="JSON",
                   help="with --cloud: nerfstudio's dataparser_transforms.json, to undo its re-orientation")
    p.add_argument("--json", action="store_true", help="print the run report as JSON")
    try:
        from ..segment.cli_args import add_segment_arguments
    except ImportError:  # segmentation not installed in this build
        return
    add_segment_arguments(p)


def options_from_args(args):
    from ..options import PRESETS, NerfOptions
    from ..poses import parse_camera

    if args.preset not in PRESETS:
        raise InputError(f"--preset: unknown preset {args.preset!r} (one of {', '.join(PRESETS)})")
    opts = PRESETS[args.preset]
    frames = replace(opts.frames, label_format=args.labels)
    if args.video_frames:
        frames = replace(frames, video_frames=args.video_frames)
    poses = replace(opts.poses, camera=parse_camera(args.camera))
    if args.scale is not None and args.scale <= 0:
        raise InputError(f"--scale must be positive, got {args.scale}")
    if args.door_height is not None and args.door_height <= 0:
        raise InputError(f"--door-height must be positive, got {args.door_height}")
    orient = replace(opts.orient, scale=args.scale, door_height_m=args.door_height)
    openings = replace(opts.openings, method=args.opening_method) if args.opening_method else opts.openings
    opts = replace(opts, frames=frames, poses=poses, orient=orient, openings=openings)
    if args.backend:
        opts = replace(opts, backend=args.backend)
    nerf = NerfOptions.preset(args.nerf_preset) if getattr(args, "nerf_preset", None) else opts.nerf
    if getattr(args, "nerf_steps", None):
        if args.nerf_steps <= 0:
            raise InputError(f"--nerf-steps must be positive, got {args.nerf_steps}")
        nerf = replace(nerf, steps=args.nerf_steps)
    opts = replace(opts, nerf=nerf)
    if hasattr(args, "detector"):
        from ..segment.cli_args import segment_options_from_args

        opts = replace(opts, segment=segment_options_from_args(args, opts.segment))
    return opts


def stage_table(result) -> str:
    """The per-stage table printed at the end of a run (fits 80 columns)."""
    rows = [f"{'stage':<10}{'seconds':>9}  {'status':<8}"]
    for s in result.stages:
        rows.append(f"{s.name:<10}{s.seconds:>9.2f}  {'skipped' if s.skipped else 'done':<8}")
    rows.append(f"{'total':<10}{result.seconds:>9.2f}")
    return "\n".join(rows)


def result_summary(result) -> str:
    doc = json.loads(result.bim_json.read_text(encoding="utf-8"))
    scale = doc["source"]["scale"]
    return (f"walls {len(doc['walls'])}, windows {len(doc['windows'])}, doors {len(doc['doors'])}; "
            f"{doc['source']['registered_images']}/{doc['source']['image_count']} images registered; "
            f"scale {scale['method']} ({scale['factor']:.4g} m/unit, "
            f"+-{100 * scale['relative_uncertainty']:.1f}%); backend {result.backend}\n"
            f"bim.json: {result.bim_json}")


def main(args) -> int:
    from ..pipeline import run_pipeline
    from ..progress import TerminalProgress

    opts = options_from_args(args)
    result = run_pipeline(args.images, args.out, masks=args.masks, options=opts,
                          progress=TerminalProgress(), cloud=args.cloud,
                          dataparser_transforms=args.dataparser_transforms)
    if args.json:
        print(result.workspace.report_json.read_text(encoding="utf-8"))
    else:
        print(stage_table(result))
        print(result_summary(result))
    return 0
