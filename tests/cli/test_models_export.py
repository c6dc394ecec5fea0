"""The SAM 2.1 export wrappers of ``image2bim models export``, on a stand-in with sam2's module layout.

sam2 and its weights are not here (no network in CI); this stand-in has the attributes the wrappers
use (``image_encoder``, ``sam_mask_decoder.conv_s0/conv_s1/predict_masks``, ``sam_prompt_encoder``,
``no_mem_embed``, ``image_size``) with tiny random layers, so the real torch.onnx export runs and its
files must pass the segment stage's signature checks and agree with torch.
"""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from torch import nn  # noqa: E402
from torch.nn import functional as F  # noqa: E402

pytestmark = pytest.mark.slow


class _PE(nn.Module):
    def __init__(self):
        super().__init__()
        self.lin = nn.Linear(2, 256)

    def _pe_encoding(self, coords):
        return torch.sin(self.lin(coords))


class _PromptEncoder(nn.Module):
    num_point_embeddings = 4

    def __init__(self):
        super().__init__()
        self.pe_layer = _PE()
        self.point_embeddings = nn.ModuleList([nn.Embedding(1, 256) for _ in range(4)])
        self.not_a_point_embed = nn.Embedding(1, 256)
        self.mask_downscaling = nn.Conv2d(1, 256, kernel_size=4, stride=4)
        self.no_mask_embed = nn.Embedding(1, 256)
        self.dense_pe = nn.Parameter(torch.randn(1, 256, 64, 64) * 0.01)

    def get_dense_pe(self):
        return self.dense_pe


class _MaskDecoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.conv_s0 = nn.Conv2d(8, 32, 1)
        self.conv_s1 = nn.Conv2d(8, 64, 1)
        self.head0 = nn.Conv2d(32, 4, 1)
        self.head1 = nn.Conv2d(64, 4, 1)
        self.iou_head = nn.Linear(256, 4)

    def predict_masks(self, image_embeddings, image_pe, sparse_prompt_embeddings, dense_prompt_embeddings,
                      repeat_image, high_res_features):
        n = sparse_prompt_embeddings.shape[0]
        src = torch.repeat_interleave(image_embeddings, n, dim=0) if repeat_image else image_embeddings
        src = src + dense_prompt_embeddings + image_pe
        tokens = sparse_prompt_embeddings.sum(1)
        coarse = F.interpolate(src.mean(1, keepdim=True), scale_factor=4.0, mode="bilinear")
        fine = self.head0(high_res_features[0]) + F.interpolate(self.head1(high_res_features[1]), scale_factor=2.0)
        masks = fine + coarse + 4 * tokens[:, :4, None, None]
        return masks, torch.sigmoid(self.iou_head(tokens)), None, None


class _ImageEncoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.c0, self.c1, self.c2 = nn.Conv2d(3, 8, 1), nn.Conv2d(3, 8, 1), nn.Conv2d(3, 256, 1)

    def forward(self, x):
        return {"backbone_fpn": [self.c0(F.avg_pool2d(x, 4)), self.c1(F.avg_pool2d(x, 8)),
                                 self.c2(F.avg_pool2d(x, 16))]}


class _Sam(nn.Module):
    image_size = 1024

    def __init__(self):
        super().__init__()
        self.image_encoder = _ImageEncoder()
        self.sam_mask_decoder = _MaskDecoder()
        self.sam_prompt_encoder = _PromptEncoder()
        self.no_mem_embed = nn.Parameter(torch.randn(1, 1, 256) * 0.1)


def test_exported_sam_files_pass_the_stage_checks_and_match_torch(tmp_path):
    from image2bim.cli.models import _sam_wrappers, export_sam_model
    from image2bim.options import SegmentOptions
    from image2bim.segment.models import OnnxModel
    from image2bim.segment.sam import SamSegmenter, box_prompts, sam_input

    torch.manual_seed(0)
    sam = _Sam().eval()
    enc_path, dec_path = tmp_path / "enc.onnx", tmp_path / "dec.onnx"
    export_sam_model(sam, enc_path, dec_path, opset=17)
    enc, dec = OnnxModel(enc_path, "sam_encoder", "cpu"), OnnxModel(dec_path, "sam_decoder", "cpu")
    assert dec.inputs["point_coords"][0] is None  # the prompt batch stayed dynamic

    image = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    boxes = [(10, 10, 80, 60), (50, 30, 150, 110), (0, 0, 160, 120)]
    masks = SamSegmenter(enc, dec, SegmentOptions()).segment(image, boxes)
    assert len(masks) == 3 and masks[0].mask.shape == (120, 160)

    tensor, frame = sam_input(image)
    coords, labels = box_prompts(boxes, frame)
    t_enc, t_dec = _sam_wrappers(sam)
    with torch.no_grad():
        feats = t_enc(torch.from_numpy(tensor))
        t_masks, t_iou = t_dec(feats[2], feats[0], feats[1], torch.from_numpy(coords), torch.from_numpy(labels),
                               torch.zeros(3, 1, 256, 256), torch.zeros(1))
    o_feats = enc.run({"image": tensor})
    assert np.allclose(o_feats["image_embed"], feats[2].numpy(), atol=1e-4)
    out = dec.run({"image_embed": o_feats["image_embed"], "high_res_feats_0": o_feats["high_res_feats_0"],
                   "high_res_feats_1": o_feats["high_res_feats_1"], "point_coords": coords,
                   "point_labels": labels, "mask_input": np.zeros((3, 1, 256, 256), np.float32),
                   "has_mask_input": np.zeros(1, np.float32)})
    assert out["masks"].shape == (3, 3, 256, 256) and out["iou_predictions"].shape == (3, 3)
    assert np.allclose(out["masks"], t_masks.numpy(), atol=1e-3)
    assert np.allclose(out["iou_predictions"], t_iou.numpy(), atol=1e-5)
