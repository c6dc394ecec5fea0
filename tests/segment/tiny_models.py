"""Tiny ONNX stand-ins for YOLO-World and SAM 2.1, with exactly the real models' tensor names and shapes.

Built with ``onnx.helper`` in a few milliseconds, each well under 1 MB:

* detector: ``images [1,3,640,640] -> output0 [1, 4+nc, N]`` with ``names`` metadata written the way
  ultralytics does. ``raw`` given: the output is that constant tensor (plus 0 x the input), so a test
  chooses every box and score; else random-weight pooling + 1x1 conv + sigmoid.
* encoder: ``image -> high_res_feats_0 [1,32,256,256], high_res_feats_1 [1,64,128,128],
  image_embed [1,256,64,64]`` by average pooling and random 1x1 convolutions.
* decoder: the SAM 2.1 decoder's seven inputs -> ``masks [n,3,256,256], iou_predictions [n,3]``.
  Its masks are *box masks*: logit = signed distance (1024-frame pixels) inside the prompt box given by
  points 0 and 1; mask 0 is the box shrunk by 8 px, mask 1 the box, mask 2 the box grown by 8 px;
  iou_predictions are 0.5, 0.9, 0.7, so the best mask is exactly the box. Every other input takes
  part (times 0), so the graph really consumes what the stage feeds it.

``write_tiny_models(folder)`` writes all three (default detector: constant boxes, a full-frame wall,
a window and a door) and returns their paths; the lead's end-to-end test uses it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 13
IR_VERSION = 8
NAMES = ("wall", "window", "door")


def _model(nodes, inputs, outputs, initializers, name, metadata=None) -> onnx.ModelProto:
    graph = helper.make_graph(nodes, name, inputs, outputs, initializer=initializers)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="image2bim-tests")
    model.ir_version = IR_VERSION
    if metadata:
        helper.set_model_props(model, metadata)
    onnx.checker.check_model(model)
    return model


def _const(name, array, dtype=np.float32):
    return numpy_helper.from_array(np.asarray(array, dtype=dtype), name)


def names_metadata(names=NAMES) -> dict:
    """``names`` as ultralytics writes it: a Python dict repr."""
    return {"names": repr({i: n for i, n in enumerate(names)})}


def raw_detections(anchors, nc: int = len(NAMES), n: int | None = None) -> np.ndarray:
    """``anchors``: list of (cx, cy, w, h, {column: score}) in input pixels -> [1, 4+nc, N] output.

    Unused anchors (up to ``n``) are zero boxes with zero scores.
    """
    n = max(n or len(anchors), len(anchors))
    out = np.zeros((1, 4 + nc, n), np.float32)
    for j, (cx, cy, w, h, scores) in enumerate(anchors):
        out[0, :4, j] = (cx, cy, w, h)
        for col, s in scores.items():
            out[0, 4 + col, j] = s
    return out


def detector_model(raw=None, names=NAMES, anchors: int = 400, input_name: str = "images",
                   input_shape=(1, 3, 640, 640), metadata=True, seed: int = 0) -> onnx.ModelProto:
    nc = len(names)
    if raw is not None:
        raw = np.asarray(raw, np.float32)
        nodes = [helper.make_node("ReduceMean", [input_name], ["m"], keepdims=0),
                 helper.make_node("Mul", ["m", "zero"], ["z"]),
                 helper.make_node("Add", ["raw", "z"], ["output0"])]
        inits = [_const("raw", raw), _const("zero", 0.0)]
        out_shape = list(raw.shape)
    else:
        rng = np.random.default_rng(seed)
        side = input_shape[2] // 32
        nodes = [helper.make_node("AveragePool", [input_name], ["p"], kernel_shape=[32, 32], strides=[32, 32]),
                 helper.make_node("Conv", ["p", "w"], ["c"]),
                 helper.make_node("Reshape", ["c", "shape"], ["r"]),
                 helper.make_node("Sigmoid", ["r"], ["s"]),
                 helper.make_node("Mul", ["s", "scale"], ["output0"])]
        inits = [_const("w", rng.normal(0, 2.0, (4 + nc, 3, 1, 1))),
                 _const("shape", [1, 4 + nc, side * side], np.int64),
                 _const("scale", np.r_[640, 640, 320, 320, np.ones(nc)].reshape(1, -1, 1))]
        out_shape = [1, 4 + nc, side * side]
    return _model(nodes, [helper.make_tensor_value_info(input_name, TensorProto.FLOAT, list(input_shape))],
                  [helper.make_tensor_value_info("output0", TensorProto.FLOAT, out_shape)], inits,
                  "tiny-yolo-world", names_metadata(names) if metadata else None)


ENCODER_OUTPUTS = (("high_res_feats_0", 32, 4), ("high_res_feats_1", 64, 8), ("image_embed", 256, 16))


def encoder_model(seed: int = 0, rename: dict | None = None, input_shape=(1, 3, 1024, 1024)) -> onnx.ModelProto:
    rename = rename or {}
    rng = np.random.default_rng(seed)
    nodes, inits, outputs = [], [], []
    inp = rename.get("image", "image")
    for name, channels, stride in ENCODER_OUTPUTS:
        out = rename.get(name, name)
        nodes += [helper.make_node("AveragePool", [inp], [f"pool{stride}"], kernel_shape=[stride, stride],
                                   strides=[stride, stride]),
                  helper.make_node("Conv", [f"pool{stride}", f"w{stride}"], [out])]
        inits.append(_const(f"w{stride}", rng.normal(0, 0.1, (channels, 3, 1, 1))))
        side = input_shape[2] // stride
        outputs.append(helper.make_tensor_value_info(out, TensorProto.FLOAT, [1, channels, side, side]))
    return _model(nodes, [helper.make_tensor_value_info(inp, TensorProto.FLOAT, list(input_shape))],
                  outputs, inits, "tiny-sam2-encoder")


def decoder_model(rename: dict | None = None, mask_res: int = 256, batch="n") -> onnx.ModelProto:
    rename = rename or {}
    r = lambda name: rename.get(name, name)  # noqa: E731
    f = TensorProto.FLOAT
    inputs = [helper.make_tensor_value_info(r("image_embed"), f, [1, 256, 64, 64]),
              helper.make_tensor_value_info(r("high_res_feats_0"), f, [1, 32, 256, 256]),
              helper.make_tensor_value_info(r("high_res_feats_1"), f, [1, 64, 128, 128]),
              helper.make_tensor_value_info(r("point_coords"), f, [batch, "k", 2]),
              helper.make_tensor_value_info(r("point_labels"), f, [batch, "k"]),
              helper.make_tensor_value_info(r("mask_input"), f, [batch, 1, 256, 256]),
              helper.make_tensor_value_info(r("has_mask_input"), f, [1])]
    centres = (np.arange(mask_res) + 0.5) * (1024 / mask_res)
    inits = [_const("i0", 0, np.int64), _const("i1", 1, np.int64), _const("col", [-1, 1, 1, 1], np.int64),
             _const("gx", centres.reshape(1, 1, 1, -1)), _const("gy", centres.reshape(1, 1, -1, 1)),
             _const("offsets", np.array([-8.0, 0.0, 8.0]).reshape(1, 3, 1, 1)),
             _const("iou", np.array([[0.5, 0.9, 0.7]])), _const("zero", 0.0),
             _const("n_shape", [-1, 1], np.int64), _const("axes12", [1, 2], np.int64)]
    nodes = [helper.make_node("Gather", [r("point_coords"), "i0"], ["p0"], axis=1),
             helper.make_node("Gather", [r("point_coords"), "i1"], ["p1"], axis=1)]
    for point, axis, out in (("p0", "i0", "x1"), ("p0", "i1", "y1"), ("p1", "i0", "x2"), ("p1", "i1", "y2")):
        nodes += [helper.make_node("Gather", [point, axis], [out + "_flat"], axis=1),
                  helper.make_node("Reshape", [out + "_flat", "col"], [out])]
    nodes += [helper.make_node("Sub", ["gx", "x1"], ["dl"]), helper.make_node("Sub", ["x2", "gx"], ["dr"]),
              helper.make_node("Sub", ["gy", "y1"], ["dt"]), helper.make_node("Sub", ["y2", "gy"], ["db"]),
              helper.make_node("Min", ["dl", "dr", "dt", "db"], ["dist"]),
              helper.make_node("Add", ["dist", "offsets"], ["box_masks"])]
    # Every other input times zero: the graph depends on all seven, as the real decoder does.
    sums = []
    for name in ("image_embed", "high_res_feats_0", "high_res_feats_1", "point_labels", "mask_input",
                 "has_mask_input"):
        nodes.append(helper.make_node("ReduceSum", [r(name)], [f"sum_{name}"], keepdims=0))
        sums.append(f"sum_{name}")
    nodes += [helper.make_node("Sum", sums, ["all_sum"]), helper.make_node("Mul", ["all_sum", "zero"], ["z"]),
              helper.make_node("Add", ["box_masks", "z"], [r("masks")]),
              helper.make_node("ReduceSum", [r("point_coords"), "axes12"], ["per_prompt"], keepdims=0),
              helper.make_node("Reshape", ["per_prompt", "n_shape"], ["per_prompt_col"]),
              helper.make_node("Mul", ["per_prompt_col", "zero"], ["zc"]),
              helper.make_node("Add", ["iou", "zc"], ["iou_any"]),
              helper.make_node("Add", ["iou_any", "z"], [r("iou_predictions")])]
    outputs = [helper.make_tensor_value_info(r("masks"), f, [batch, 3, mask_res, mask_res]),
               helper.make_tensor_value_info(r("iou_predictions"), f, [batch, 3])]
    return _model(nodes, inputs, outputs, inits, "tiny-sam2-decoder")


def default_raw(names=NAMES) -> np.ndarray:
    """A full-frame wall, a window in the upper middle and a door lower left (input pixels)."""
    col = {n: i for i, n in enumerate(names)}
    return raw_detections([
        (320, 320, 640, 640, {col["wall"]: 0.9}),
        (322, 318, 636, 630, {col["wall"]: 0.6}),  # merges with the first
        (400, 260, 120, 100, {col["window"]: 0.8}),
        (180, 380, 90, 200, {col["door"]: 0.7}),
        (50, 50, 20, 20, {col["window"]: 0.2}),  # below the opening threshold
    ], nc=len(names), n=16)


def write_tiny_models(folder, raw="default", names=NAMES) -> dict:
    """Write detector.onnx, sam_encoder.onnx, sam_decoder.onnx to ``folder``; returns role -> Path.

    ``raw``: "default" (``default_raw``), None (random-weight detector) or a [1, 4+nc, N] array.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if isinstance(raw, str) and raw == "default":
        raw = default_raw(names)
    paths = {"detector": folder / "detector.onnx", "sam_encoder": folder / "sam_encoder.onnx",
             "sam_decoder": folder / "sam_decoder.onnx"}
    onnx.save(detector_model(raw, names), paths["detector"])
    onnx.save(encoder_model(), paths["sam_encoder"])
    onnx.save(decoder_model(), paths["sam_decoder"])
    return paths
