"""``image2bim synth KIND --out DIR``: render a synthetic building (test and bench data).

Writes images/, masks/, depth/, poses.json, gt_bim.json and scene.json into DIR (see
``image2bim.synth.render``). The scene's ``camera_arg`` and ``door_height_m`` feed straight into
``image2bim run DIR/images --masks DIR/masks --camera FX,FY,CX,CY --door-height M``.
"""

from __future__ import annotations

import json


def _size(text: str) -> tuple[int, int]:
    import argparse

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}") from None
    return w, h


def register(subparsers) -> None:
    from ..synth.buildings import KINDS
    from ..synth.render import MASK_FORMATS

    p = subparsers.add_parser("synth", help="render a synthetic building: images, masks, true poses and bim.json",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("kind", choices=KINDS, metavar="KIND", help=f"scene kind: {', '.join(KINDS)}")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives the same bytes")
    p.add_argument("--images", type=int, default=None, help="number of frames (default: rooms 40, facade 150)")
    p.add_argument("--size", type=_size, default=(640, 480), help="image size WxH in pixels (default 640x480)")
    p.add_argument("--mask-format", choices=MASK_FORMATS, default="ids",
                   help="masks as uint8 class ids (default) or RGB in one of the paper's palettes")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..progress import TerminalProgress
    from ..synth import render_scene

    res = render_scene(args.kind, args.out, seed=args.seed, images=args.images, size=args.size,
                       mask_format=args.mask_format, progress=TerminalProgress())
    summary = {"out": str(res.out_dir), "kind": args.kind, "seed": args.seed, **res.counts,
               "camera_arg": res.camera_arg, "door_height_m": res.door_height_m}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        c = res.counts
        print(f"{args.kind} (seed {args.seed}): {c['images']} frames, {c['walls']} walls, "
              f"{c['windows']} windows, {c['doors']} doors -> {res.out_dir}")
        print(f"  run it: image2bim run {res.out_dir / 'images'} --masks {res.out_dir / 'masks'} "
              f"--camera {res.camera_arg} --door-height {res.door_height_m:.3f}"
              + ("" if args.mask_format == "ids" else f" --labels {args.mask_format}"))
    return 0
