"""``image2bim demo --out DIR``: render the default interior scene, run the pipeline, evaluate."""

from __future__ import annotations

import json


def register(sub) -> None:
    p = sub.add_parser("demo", help="render a synthetic room, run the pipeline on it and evaluate",
                       description="Renders the built-in interior scene into DIR/scene, runs the "
                                   "pipeline into DIR/run with the true masks, intrinsics and door "
                                   "height, and prints the paper's metrics against the ground truth.")
    p.add_argument("--out", default="demo", help="folder for the scene and the run (default: ./demo)")
    p.add_argument("--kind", default="room", help="scene kind (see `image2bim synth --help`)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--images", type=int, default=None, help="frames to render (default: the kind's)")
    p.add_argument("--json", action="store_true", help="print metrics and run report as JSON")
    p.set_defaults(func=main)


def main(args) -> int:
    from pathlib import Path

    from ..bench import run_scene

    out = Path(args.out)
    scene_run = run_scene(args.kind, out / "scene", out / "run", seed=args.seed, images=args.images,
                          progress_bars=True)
    if args.json:
        print(json.dumps(scene_run.to_dict(), indent=2))
        return 0
    from ..evaluate import format_table
    from .run import result_summary, stage_table

    print(stage_table(scene_run.run))
    print()
    print(format_table(scene_run.metrics))
    print()
    print(result_summary(scene_run.run))
    return 0
