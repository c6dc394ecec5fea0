"""Metrics and pose corrections of the trainer (the training itself: test_stage.py)."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from image2bim.nerf.train import _so3_exp, psnr, ssim


def test_psnr_of_known_errors():
    a = np.zeros((8, 8, 3))
    assert psnr(a, a) == float("inf")
    assert psnr(a, a + 0.1) == pytest.approx(20.0)


def test_ssim_is_one_for_equal_images_and_drops_with_noise():
    rng = np.random.default_rng(0)
    img = rng.uniform(size=(32, 32, 3))
    assert ssim(img, img) == pytest.approx(1.0)
    noisy = np.clip(img + rng.normal(0, 0.2, img.shape), 0, 1)
    assert ssim(noisy, img) < 0.9
    assert ssim(np.clip(img + rng.normal(0, 0.02, img.shape), 0, 1), img) > ssim(noisy, img)


def test_so3_exp_matches_rodrigues():
    omega = torch.tensor([[0.0, 0.0, 0.0], [0.1, -0.2, 0.3], [1e-6, 0.0, 0.0], [2.0, 1.0, -0.5]],
                         dtype=torch.float64)
    R = _so3_exp(omega).numpy()
    np.testing.assert_allclose(R, Rotation.from_rotvec(omega.numpy()).as_matrix(), atol=1e-9)


@pytest.mark.slow
def test_pose_refinement_learns_corrections_for_training_views_only(tiny_room, tmp_path):
    from image2bim.nerf.stage import build_model
    from image2bim.nerf.train import train
    from image2bim.options import NerfOptions, replace

    from .conftest import truth_workspace

    ws, _ = truth_workspace(tiny_room, tmp_path / "ws")
    options = replace(NerfOptions.preset("cpu-test"), steps=8, pose_refinement=True, pose_learning_rate=1e-3)
    model = build_model(ws, options)
    result = train(model, tmp_path / "ck.pt", {"test": 1})
    moved = model.pose_deltas.detach().abs().sum(1)
    assert result.steps == 8 and len(result.losses) == 8
    assert bool((moved[model.data.train] > 0).all()) and bool((moved[~model.data.train] == 0).all())
    assert float(moved.max()) < 0.1  # small corrections after a few steps
