"""``image2bim bench``: accuracy, time per stage, pycolmap share and peak memory, per scene."""

from __future__ import annotations

import json

DEFAULT_SCENES = "room,l-room,angled-room,facade"


def register(sub) -> None:
    p = sub.add_parser("bench", help="render the benchmark scenes, run, evaluate, time and measure",
                       description="For each scene: render it (cached in OUT/KIND/scene), run the "
                                   "pipeline in a child process (so its peak memory is its own), "
                                   "evaluate against the truth, and print the metrics, each stage's "
                                   "wall time, pycolmap's time against everything else, and peak memory.")
    p.add_argument("--out", default="bench-out", help="working folder (scenes are cached there)")
    p.add_argument("--scenes", default=DEFAULT_SCENES, help=f"comma-separated kinds (default {DEFAULT_SCENES})")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--images", type=int, default=None, help="frames per scene (default: the kind's)")
    p.add_argument("--openings", default="lift,dbscan",
                   help="opening methods to compare (comma-separated; the first is the main run)")
    p.add_argument("--mask-noise", default=None, metavar="LEVELS",
                   help="also rerun with degraded true masks at these noise levels, e.g. 0.1,0.2,0.3")
    p.add_argument("--backends", default="sparse", help="reconstruction backends to compare: sparse,nerf")
    p.add_argument("--nerf-preset", choices=["gpu", "cpu-test"], help="NeRF option set for --backends nerf")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..bench import bench, format_bench

    report = bench(out=args.out, scenes=[s for s in args.scenes.split(",") if s], seed=args.seed,
                   images=args.images, openings=[m for m in args.openings.split(",") if m],
                   mask_noise=[float(v) for v in args.mask_noise.split(",")] if args.mask_noise else [],
                   backends=[b for b in args.backends.split(",") if b], nerf_preset=args.nerf_preset)
    print(json.dumps(report, indent=2) if args.json else format_bench(report))
    return 0
