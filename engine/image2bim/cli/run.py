"""``image2bim run IMAGES --out OUT``: the whole pipeline, resumable."""

from __future__ import annotations

import json

from ..pipeline import run_warnings  # the run's last lines (the service's job summary has them too)


def register(sub) -> None:
    p = sub.add_parser("run", help="images (or a video) and label masks, or a point cloud -> bim.json",
                       description="Run the pipeline on IMAGES (a folder of images or a video file), or on "
                                   "a point cloud alone (--cloud without IMAGES), into the workspace OUT. "
                                   "A second run resumes and skips what is done.")
    add_run_arguments(p)
    p.set_defaults(func=main)


def add_run_arguments(p) -> None:
    p.add_argument("images", nargs="?", help="folder of images, or a video file (frames taken evenly); "
                                             "leave out with --cloud for a point cloud alone")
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
    add_scale_arguments(p)
    p.add_argument("--preset", default="default", help="named option set: default, indoor-walk, drone-survey")
    p.add_argument("--openings", dest="opening_method", choices=["lift", "dbscan", "holes"],
                   help="how windows and doors are found (default: lift; a cloud alone: holes)")
    p.add_argument("--backend", choices=["sparse", "nerf", "auto"],
                   help="labelled reconstruction: sparse SfM points (default), a semantic NeRF, or auto "
                        "(nerf when a CUDA GPU is present)")
    p.add_argument("--nerf-preset", choices=["gpu", "cpu-test"],
                   help="NeRF option set: gpu (the defaults) or cpu-test (a tiny model, seconds on a CPU)")
    p.add_argument("--nerf-steps", type=int, metavar="N", help="NeRF training iterations")
    p.add_argument("--video-frames", type=int, help="frames taken from a video input")
    p.add_argument("--max-frames", type=int, metavar="N",
                   help="use at most N frames (a larger folder keeps N evenly spaced images; a video at most N)")
    p.add_argument("--max-image-pixels", type=int, metavar="N",
                   help="refuse an image or video frame whose header declares more pixels (default 100000000)")
    p.add_argument("--damaged-input", choices=["stop", "skip"],
                   help="a truncated image or video cut short: stop naming it (default), or leave it out and warn")
    p.add_argument("--max-image-size", type=int, metavar="PX",
                   help="long side at which features are found (default 1600; 0: full size); the cameras, "
                        "--camera and the masks stay at full resolution")
    p.add_argument("--features", choices=["auto", "opencv", "pycolmap"],
                   help="feature extractor: opencv (OpenCV SIFT, parallel), pycolmap (COLMAP's SIFT), auto "
                        "(COLMAP's on a CUDA GPU, else OpenCV's; the default)")
    p.add_argument("--max-features", type=int, metavar="N",
                   help="SIFT features per image (default: sized to the image, 8,064 at 1600x1200)")
    p.add_argument("--device", choices=["auto", "cpu", "cuda"],
                   help="where COLMAP's SIFT and matching run (auto: cuda with pycolmap's CUDA build and a GPU)")
    p.add_argument("--seed", type=int, metavar="N",
                   help="seed of every random choice (pycolmap's RANSAC and mapping, the wall RANSAC runs); "
                        "the same input and seed give the same bim.json, byte for byte (default 0)")
    p.add_argument("--threads", type=int, metavar="N",
                   help="threads for feature extraction and processes for matching (default: every "
                        "core); the result does not depend on it")
    p.add_argument("--no-mask-walls", action="store_true",
                   help="measure walls from the labelled points alone, not also from where the masks' walls "
                        "meet the floor and the ceiling (WallOptions.boundaries)")
    p.add_argument("--sloping-ground", action="store_true",
                   help="the ground under the walls slopes: without floor points, take up from the walls "
                        "alone, not from the plane the walls' feet stand on (OrientOptions.level_from_ground)")
    p.add_argument("--cloud", metavar="FILE",
                   help="a point cloud used instead of the cloud stage. With IMAGES: a labelled PLY (e.g. "
                        "from ns-export pointcloud). Alone: a scan or export as E57, LAS, LAZ, PLY, PCD or "
                        "XYZ; labels from its label field, with --labels from its colours, else by geometry")
    p.add_argument("--units", choices=["m", "cm", "mm", "ft", "in"],
                   help="with --cloud alone: the cloud's length unit (default m; the scale is then given, "
                        "and --scale multiplies after it)")
    p.add_argument("--ifc", nargs="?", const="", metavar="OUT.ifc",
                   help="also write the result as IFC4 (default OUT/bim.ifc; needs image2bim[ifc])")
    p.add_argument("--dataparser-transforms", metavar="JSON",
                   help="with --cloud: nerfstudio's dataparser_transforms.json, to undo its re-orientation")
    p.add_argument("--json", action="store_true", help="print the run report as JSON")
    from .segment_args import add_segment_arguments

    add_segment_arguments(p)


def add_scale_arguments(p) -> None:
    """The scale cues besides --scale and --door-height (``image2bim run`` and ``image2bim rescale``)."""
    g = p.add_argument_group("scale cues (fused: each with its own error; one that disagrees is dropped and named)")
    g.add_argument("--ceiling-height", type=float, metavar="M", help="the floor-to-ceiling height is M metres")
    g.add_argument("--marker-size", type=float, metavar="M",
                   help="printed square markers (ArUco/AprilTag) of edge M metres are in the photos")
    g.add_argument("--marker-dict", metavar="DICT", help="their OpenCV aruco dictionary (default DICT_4X4_50)")
    g.add_argument("--known-length", action="append", default=[], metavar="W=M",
                   help="wall W (an id as printed and drawn in plan.png, e.g. w3) is M metres long; repeatable")
    g.add_argument("--known-distance", action="append", default=[], metavar="A,B=M",
                   help="the parallel faces of walls A and B are M metres apart; repeatable")
    g.add_argument("--metric-poses", metavar="JSON",
                   help="a capture app's transforms.json (Polycam, Record3D, ARKit; nerfstudio format) with metric poses")
    g.add_argument("--no-gps", action="store_true", help="ignore GPS positions in the photos' EXIF")


def options_from_args(args):
    """``RunOptions`` from the flags of ``add_run_arguments`` (checked by ``RunOptions.from_values``)."""
    from ..options import RunOptions

    segment = {}
    if hasattr(args, "detector"):
        from .segment_args import segment_values

        segment = segment_values(args)
    opts = RunOptions.from_values(
        preset=args.preset, labels=args.labels, camera=args.camera, scale=args.scale, door_height=args.door_height,
        openings=args.opening_method, backend=args.backend, nerf_preset=getattr(args, "nerf_preset", None),
        nerf_steps=getattr(args, "nerf_steps", None), video_frames=args.video_frames,
        seed=getattr(args, "seed", None), threads=getattr(args, "threads", None), segment=segment,
        ceiling_height=args.ceiling_height, marker_size=args.marker_size, marker_dict=args.marker_dict,
        metric_poses=args.metric_poses, known_lengths=args.known_length, known_distances=args.known_distance,
        gps=False if args.no_gps else None, units=getattr(args, "units", None),
        mask_walls=False if getattr(args, "no_mask_walls", False) else None,
        sloping_ground=True if getattr(args, "sloping_ground", False) else None)
    return capture_flags(opts, args)


def capture_flags(opts, args):
    """The frames and poses flags of issue 15 on ``opts``, checked before any work."""
    from dataclasses import replace

    from ..errors import InputError
    from ..poses import check_options

    frames, poses = {}, {}
    if getattr(args, "max_frames", None) is not None:
        if args.max_frames < 1:
            raise InputError(f"--max-frames must be at least 1, got {args.max_frames}")
        frames["max_frames"] = args.max_frames
    if getattr(args, "max_image_pixels", None) is not None:
        if args.max_image_pixels < 1:
            raise InputError(f"--max-image-pixels must be at least 1, got {args.max_image_pixels}")
        frames["max_image_pixels"] = args.max_image_pixels
    if getattr(args, "damaged_input", None) is not None:
        frames["damaged_input"] = args.damaged_input
    for flag, name in (("max_image_size", "max_image_size"), ("features", "features"),
                       ("max_features", "max_num_features"), ("device", "device")):
        if getattr(args, flag, None) is not None:
            poses[name] = getattr(args, flag)
    opts = replace(opts, frames=replace(opts.frames, **frames), poses=replace(opts.poses, **poses))
    check_options(opts.poses)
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
    src = doc["source"]
    images = (f"{src['registered_images']}/{src['image_count']} images registered" if src["image_count"]
              else "a point cloud alone")
    return (f"walls {len(doc['walls'])}, windows {len(doc['windows'])}, doors {len(doc['doors'])}; {images}; "
            f"backend {result.backend}\n" + run_warnings(result.workspace) + scale_lines(result.workspace)
            + f"\nbim.json: {result.bim_json}")


def scale_lines(ws) -> str:
    """What the scale is and where it came from; an unscaled result says so on its own line."""
    from ..artifacts.alignment import load_alignment

    a = load_alignment(ws)
    lines = list(a.messages)
    if a.scaled:
        used = [c for c in a.cues if c.get("used")]
        cues = ", ".join(f"{c['name'].replace('_', ' ')} {c['factor']:.6g} +-{100 * c['relative_uncertainty']:.2g} %"
                         for c in used)
        lines.append(f"scale {a.scale_method}: {a.scale_factor:.6g} m/unit +-{100 * a.relative_uncertainty:.2g} %"
                     + (f" ({cues})" if len(used) > 1 else ""))
    else:
        lines.append("UNSCALED: bim.json is in reconstruction units, not metres")
    return "\n".join(lines)


def check_out(out: str) -> None:
    """``--out`` made (or reused) as a writable folder, or InputError saying what is wrong with it,
    before any work: a file there, a file on its way, a folder that cannot be written."""
    import os
    import tempfile
    from pathlib import Path

    from ..errors import InputError

    path = Path(out).expanduser().absolute()
    for part in [path, *path.parents]:
        if part.exists() and not part.is_dir():
            where = "is a file" if part == path else f"lies under the file {part}"
            raise InputError(f"--out: {path} {where}; give a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"--out: {path}: cannot write there ({exc.strerror or exc})") from None


def main(args) -> int:
    from ..pipeline import run_pipeline
    from ..progress import TerminalProgress

    from ..errors import InputError

    opts = options_from_args(args)
    if args.images is None and args.cloud is None:
        raise InputError("run: give IMAGES (a folder or a video), or --cloud FILE for a point cloud alone")
    if args.units and args.images is not None:
        raise InputError("--units: only for a point cloud alone (--cloud without IMAGES)")
    check_out(args.out)
    if args.ifc is not None:
        from ..ifc import require_ifcopenshell

        require_ifcopenshell()
    result = run_pipeline(args.images, args.out, masks=args.masks, options=opts,
                          progress=TerminalProgress(), cloud=args.cloud,
                          dataparser_transforms=args.dataparser_transforms)
    ifc_path = None
    if args.ifc is not None:
        from pathlib import Path

        from ..ifc import write_ifc

        ifc_path = Path(args.ifc) if args.ifc else result.workspace.root / "bim.ifc"
        write_ifc(result.bim_json, ifc_path)
    if args.json:
        print(result.workspace.report_json.read_text(encoding="utf-8"))
    else:
        print(stage_table(result))
        for s in result.stages:  # what the ingest stage noticed (implausible units, pseudo-stations)
            for line in getattr(s.result, "messages", None) or []:
                print(line)
        print(result_summary(result))
        if ifc_path is not None:
            print(f"IFC: {ifc_path}")
    return 0
