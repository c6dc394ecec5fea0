"""``image2bim models``: make the segmentation models (``export``) and check model files (``check``).

``image2bim models export --out DIR [--classes wall,window,door]`` needs a network and the ``export``
extra (``pip install 'image2bim[export]'``: ultralytics, sam2, onnx, and torch). It writes

* ``DIR/detector.onnx``: YOLO-World v2 (``--yolo``, default ``yolov8x-worldv2.pt``, the paper's) after
  ``set_classes(classes)``, exported by ultralytics at 640 x 640 with the class names in its metadata;
* ``DIR/sam_encoder.onnx`` and ``DIR/sam_decoder.onnx``: SAM 2.1 (``--sam``, default
  ``facebook/sam2.1-hiera-large``, fetched from the Hugging Face hub by sam2) split the common way
  (see ``image2bim.segment.sam``): the encoder with the decoder's high-resolution projections
  folded in, the decoder taking box prompts and returning three low-resolution masks;
* ``DIR/models.json``: the three paths, usable as ``--models-config`` or copied to
  ``~/.config/image2bim/models.json``.

Each file is checked against the signature the segment stage expects before the command succeeds.
The SAM wrappers follow sam2's module layout (``image_encoder``, ``sam_mask_decoder``,
``sam_prompt_encoder``); they are not run in CI (no network, no weights there).

``image2bim models check`` resolves the model paths as ``image2bim run`` would (options, environment,
config file), loads each with onnxruntime, checks its inputs and outputs and prints the detector's
classes and the provider that runs them.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from ..errors import Image2BimError, InputError

DEFAULT_CLASSES = "wall,window,door"
DEFAULT_YOLO = "yolov8x-worldv2.pt"
DEFAULT_SAM = "facebook/sam2.1-hiera-large"


def register(sub) -> None:
    p = sub.add_parser("models", help="export or check the segmentation models (YOLO-World, SAM 2.1)",
                       description="Export YOLO-World v2 and SAM 2.1 to ONNX (needs a network and "
                                   "`pip install 'image2bim[export]'`), or check model files.")
    msub = p.add_subparsers(dest="models_command", metavar="ACTION")
    e = msub.add_parser("export", help="export the three ONNX models into --out",
                        description="Export YOLO-World v2 (after set_classes) and SAM 2.1 encoder/decoder "
                                    "to ONNX with the names and shapes `image2bim run` expects.")
    e.add_argument("--out", required=True, help="folder for detector.onnx, sam_encoder.onnx, sam_decoder.onnx")
    e.add_argument("--classes", default=DEFAULT_CLASSES,
                   help=f"comma-separated detector vocabulary (default {DEFAULT_CLASSES})")
    e.add_argument("--yolo", default=DEFAULT_YOLO, help=f"YOLO-World v2 weights (default {DEFAULT_YOLO})")
    e.add_argument("--sam", default=DEFAULT_SAM, help=f"SAM 2.1 Hugging Face model id (default {DEFAULT_SAM})")
    e.add_argument("--opset", type=int, default=17, help="ONNX opset (default 17)")
    e.add_argument("--json", action="store_true", help="print the written paths as JSON")
    e.set_defaults(func=export_main)
    c = msub.add_parser("check", help="load the models and check their inputs and outputs",
                        description="Resolve the model paths like `image2bim run` (options, "
                                    "IMAGE2BIM_* variables, models config) and check each file.")
    from ..segment.cli_args import add_segment_arguments

    add_segment_arguments(c)
    c.add_argument("--json", action="store_true", help="print the check as JSON")
    c.set_defaults(func=check_main)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def check_main(args) -> int:
    from ..options import SegmentOptions
    from ..segment.cli_args import segment_options_from_args
    from ..segment.detector import Detector
    from ..segment.models import ROLE_TITLES, ROLES, OnnxModel, resolve_model_paths

    opts = segment_options_from_args(args, SegmentOptions())
    paths = resolve_model_paths(opts).require()
    report = {}
    for role in ROLES:
        model = OnnxModel(getattr(paths, role), role, opts.provider)
        entry = {"path": str(model.path), "from": paths.sources.get(role), "provider": model.provider,
                 "inputs": {n: list(s) for n, s in model.inputs.items()}}
        if role == "detector":
            det = Detector(model, opts)
            entry["classes"] = {str(c): n for c, n in det.names.items()}
            entry["used"] = sorted({det.names[c] for c in det.columns})
        report[role] = entry
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    for role in ROLES:
        e = report[role]
        print(f"{ROLE_TITLES[role]:<20} ok  {e['path']}  ({e['provider']}, from {e['from']})")
    print(f"detector classes: {', '.join(report['detector']['classes'].values())}; "
          f"painted: {', '.join(report['detector']['used'])}")
    return 0


def _require_export_packages() -> None:
    import importlib.util

    missing = []
    for module in ("torch", "onnx", "ultralytics", "sam2"):
        # find_spec, not import: torch alone takes seconds to import
        blocked = module in sys.modules and sys.modules[module] is None
        if blocked or importlib.util.find_spec(module) is None:
            missing.append(module)
    if missing:
        raise Image2BimError(
            f"models export needs {', '.join(missing)} (not installed): pip install 'image2bim[export]' "
            f"on a machine with a network; or export elsewhere and pass --detector/--sam-encoder/--sam-decoder")


def export_main(args) -> int:
    from ..segment.models import OnnxModel

    classes = [c.strip() for c in args.classes.split(",") if c.strip()]
    if not classes:
        raise InputError("--classes: give at least one class name, e.g. wall,window,door")
    _require_export_packages()
    out = Path(args.out).expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)
    paths = {"detector": out / "detector.onnx", "sam_encoder": out / "sam_encoder.onnx",
             "sam_decoder": out / "sam_decoder.onnx"}
    print(f"exporting YOLO-World {args.yolo} with classes {classes} ...", file=sys.stderr)
    export_detector(paths["detector"], classes, args.yolo)
    print(f"exporting SAM 2.1 {args.sam} ...", file=sys.stderr)
    export_sam(paths["sam_encoder"], paths["sam_decoder"], args.sam, args.opset)
    for role, path in paths.items():
        OnnxModel(path, role, "cpu")  # refuses a file whose signature is not the stage's
    from ..atomic import write_json

    write_json(out / "models.json", {k: str(v) for k, v in paths.items()})
    if args.json:
        print(json.dumps({k: str(v) for k, v in paths.items()}, indent=2))
    else:
        for role, path in paths.items():
            print(f"{role:<12} {path}")
        print(f"config: {out / 'models.json'} (use --models-config, or copy to ~/.config/image2bim/)")
    return 0


def export_detector(path: Path, classes, weights: str) -> None:
    """YOLO-World v2 with the given vocabulary -> ONNX ``images [1,3,640,640] -> [1, 4+nc, N]``."""
    from ultralytics import YOLOWorld

    model = YOLOWorld(weights)
    model.set_classes(list(classes))
    exported = model.export(format="onnx", imgsz=640, simplify=False, dynamic=False)
    shutil.move(str(exported), str(path))


def _onnx_export(module, inputs, path, input_names, output_names, dynamic_axes, opset):
    import inspect

    import torch

    kwargs = dict(input_names=input_names, output_names=output_names, dynamic_axes=dynamic_axes,
                  opset_version=opset)
    if "dynamo" in inspect.signature(torch.onnx.export).parameters:
        kwargs["dynamo"] = False  # the TorchScript exporter honours dynamic_axes as written
    import warnings

    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the legacy exporter's notice
        torch.onnx.export(module, inputs, str(path), **kwargs)


def export_sam(encoder_path: Path, decoder_path: Path, model_id: str, opset: int = 17) -> None:
    """SAM 2.1 -> encoder and decoder ONNX files with the signatures of ``image2bim.segment.models``."""
    from sam2.build_sam import build_sam2_hf

    export_sam_model(build_sam2_hf(model_id, device="cpu").eval(), encoder_path, decoder_path, opset)


def export_sam_model(sam, encoder_path: Path, decoder_path: Path, opset: int = 17) -> None:
    """An already built sam2 ``SAM2Base`` -> the encoder and decoder ONNX files."""
    import torch

    encoder, decoder = _sam_wrappers(sam)
    image = torch.randn(1, 3, 1024, 1024)
    _onnx_export(encoder, (image,), encoder_path, ["image"],
                 ["high_res_feats_0", "high_res_feats_1", "image_embed"], None, opset)
    with torch.no_grad():
        hr0, hr1, embed = encoder(image)
    prompts = (embed, hr0, hr1, torch.tensor([[[100.0, 100.0], [600.0, 500.0]]]), torch.tensor([[2.0, 3.0]]),
               torch.zeros(1, 1, 256, 256), torch.zeros(1))
    _onnx_export(decoder, prompts, decoder_path,
                 ["image_embed", "high_res_feats_0", "high_res_feats_1", "point_coords", "point_labels",
                  "mask_input", "has_mask_input"], ["masks", "iou_predictions"],
                 {"point_coords": {0: "n", 1: "k"}, "point_labels": {0: "n", 1: "k"}, "mask_input": {0: "n"},
                  "masks": {0: "n"}, "iou_predictions": {0: "n"}}, opset)


def _sam_wrappers(sam):
    """torch modules: encoder image -> (hr0, hr1, embed); decoder 7 inputs -> (masks, iou)."""
    import torch
    from torch import nn

    class Encoder(nn.Module):
        def __init__(self):
            super().__init__()
            self.sam = sam

        def forward(self, image):
            out = self.sam.image_encoder(image)
            # the decoder's projections of the two high-resolution levels, done once per image
            fpn = list(out["backbone_fpn"])
            fpn[0] = self.sam.sam_mask_decoder.conv_s0(fpn[0])
            fpn[1] = self.sam.sam_mask_decoder.conv_s1(fpn[1])
            embed = fpn[-1] + self.sam.no_mem_embed.reshape(1, -1, 1, 1)
            return fpn[0], fpn[1], embed

    class Decoder(nn.Module):
        def __init__(self):
            super().__init__()
            self.sam = sam
            self.prompt = sam.sam_prompt_encoder
            self.mask_decoder = sam.sam_mask_decoder

        def forward(self, image_embed, high_res_feats_0, high_res_feats_1, point_coords, point_labels,
                    mask_input, has_mask_input):
            # SAM's _embed_points without in-place masked writes (they do not export): +0.5 to the
            # pixel centre, a padding point labelled -1, label embeddings added by multiplication.
            coords = point_coords + 0.5
            coords = torch.cat([coords, torch.zeros_like(coords[:, :1])], dim=1)
            labels = torch.cat([point_labels, -torch.ones_like(point_labels[:, :1])], dim=1)
            pe = self.prompt.pe_layer._pe_encoding(coords / self.sam.image_size)
            lab = labels.unsqueeze(-1)
            sparse = pe * (lab != -1) + self.prompt.not_a_point_embed.weight * (lab == -1)
            for i in range(self.prompt.num_point_embeddings):
                sparse = sparse + self.prompt.point_embeddings[i].weight * (lab == i)
            dense = (has_mask_input * self.prompt.mask_downscaling(mask_input)
                     + (1.0 - has_mask_input) * self.prompt.no_mask_embed.weight.reshape(1, -1, 1, 1))
            masks, iou, _, _ = self.mask_decoder.predict_masks(
                image_embeddings=image_embed, image_pe=self.prompt.get_dense_pe(),
                sparse_prompt_embeddings=sparse, dense_prompt_embeddings=dense, repeat_image=True,
                high_res_features=[high_res_feats_0, high_res_feats_1])
            # multimask output: SAM's tokens 1..3 (token 0 is the single-mask answer)
            return torch.clamp(masks[:, 1:], -32.0, 32.0), iou[:, 1:]

    return Encoder().eval(), Decoder().eval()
