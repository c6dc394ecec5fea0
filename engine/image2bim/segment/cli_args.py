"""Command-line options of the segment stage, for ``image2bim run`` (and anything else that segments).

Nothing here imports onnxruntime: ``image2bim run --help`` must stay instant and must work without
the ``segment`` extra.
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import InputError


def add_segment_arguments(parser) -> None:
    """Add ``--detector``, ``--sam-encoder``, ``--sam-decoder`` and the segmentation tunables."""
    g = parser.add_argument_group(
        "segmentation (used when --masks is not given)",
        "Model paths may also come from IMAGE2BIM_DETECTOR / IMAGE2BIM_SAM_ENCODER / "
        "IMAGE2BIM_SAM_DECODER or a JSON config file (--models-config, $IMAGE2BIM_MODELS_CONFIG, "
        "~/.config/image2bim/models.json). `image2bim models export` makes the models.")
    g.add_argument("--detector", metavar="ONNX", help="YOLO-World v2 detector exported by ultralytics")
    g.add_argument("--sam-encoder", metavar="ONNX", help="SAM 2.1 image encoder")
    g.add_argument("--sam-decoder", metavar="ONNX", help="SAM 2.1 mask decoder")
    g.add_argument("--models-config", metavar="JSON", help='{"detector": ..., "sam_encoder": ..., "sam_decoder": ...}')
    g.add_argument("--onnx-provider", choices=["auto", "cpu", "cuda"],
                   help="onnxruntime provider (default auto: CUDA when installed and a GPU is present)")
    g.add_argument("--wall-confidence", type=float, metavar="P", help="detector threshold for walls (default 0.10)")
    g.add_argument("--opening-confidence", type=float, metavar="P",
                   help="detector threshold for windows and doors (default 0.30)")
    g.add_argument("--segment-preview", metavar="PALETTE", choices=["paper-exterior", "paper-interior"],
                   help="also write the paper's colour-coded images to OUT/segment/")


def segment_options_from_args(args, base):
    """``base`` (SegmentOptions) with what the arguments of ``add_segment_arguments`` set."""
    changes = {}
    for attr in ("detector", "sam_encoder", "sam_decoder", "models_config"):
        value = getattr(args, attr, None)
        if value:
            changes[attr] = value
    if getattr(args, "onnx_provider", None):
        changes["provider"] = args.onnx_provider
    for flag, attr in (("wall_confidence", "wall_confidence"), ("opening_confidence", "opening_confidence")):
        value = getattr(args, flag, None)
        if value is not None:
            if not 0.0 <= value <= 1.0:
                raise InputError(f"--{flag.replace('_', '-')}: expected a score in 0..1, got {value}")
            changes[attr] = value
    if getattr(args, "segment_preview", None):
        changes["preview_palette"] = args.segment_preview
    return replace(base, **changes)
