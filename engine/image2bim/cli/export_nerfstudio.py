"""``image2bim export-nerfstudio OUT``: a nerfstudio dataset from a workspace that ran the poses stage.

Writes ``OUT/nerfstudio/transforms.json`` (or ``--dest DIR``) with our poses in nerfstudio's OpenGL
camera convention and the images; ``--colour-labels paper-interior|paper-exterior`` also writes the
masks as the paper's colour-coded label images with their own ``transforms_labels.json``. See
``image2bim.nerf.nerfstudio`` for the ns-train / ns-export commands that follow.
"""

from __future__ import annotations

import json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export-nerfstudio", help="write a nerfstudio dataset (transforms.json, images) from a workspace",
        description="From a workspace OUT that ran the poses stage, write a nerfstudio dataset: "
                    "transforms.json (OpenGL camera-to-world poses, sfm frame), images/ and optionally "
                    "the paper's colour-coded label images.")
    p.add_argument("out", metavar="OUT", help="workspace folder of an earlier 'image2bim run'")
    p.add_argument("--dest", metavar="DIR", help="dataset folder (default: OUT/nerfstudio)")
    p.add_argument("--colour-labels", choices=["paper-interior", "paper-exterior"],
                   help="also write the masks as colour-coded label images in this palette")
    p.add_argument("--link", action="store_true", help="symlink the images instead of copying them")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from ..errors import InputError
    from ..nerf.nerfstudio import write_nerfstudio_dataset
    from ..workspace import Workspace

    if not Path(args.out).is_dir():
        raise InputError(f"{args.out}: no such workspace folder")
    ws = Workspace(args.out)
    if not ws.poses_json.exists():
        raise InputError(f"{ws.poses_json}: missing; run 'image2bim run' (poses stage) on this workspace first")
    res = write_nerfstudio_dataset(ws, args.dest, args.colour_labels, args.link)
    if args.json:
        print(json.dumps({"dest": str(res.dest), "transforms": str(res.transforms), "frames": res.frames,
                          "camera_model": res.camera_model,
                          "labels_transforms": str(res.labels_transforms) if res.labels_transforms else None}))
        return 0
    print(f"{res.frames} frames ({res.camera_model}) -> {res.transforms}")
    if res.labels_transforms:
        print(f"colour-coded labels -> {res.labels_transforms}")
    print(f"next: ns-train nerfacto --data {res.dest} nerfstudio-data --orientation-method none "
          "--center-method none --auto-scale-poses False")
    return 0
