"""Hash-grid encoding, spherical harmonics and the field's heads."""

import math

import numpy as np
import pytest
import torch

from image2bim.nerf.field import NUM_CLASSES, HashGrid, SemanticField, sh_encoding
from image2bim.options import NerfOptions


def test_levels_grow_geometrically_and_coarse_levels_are_dense():
    grid = HashGrid(levels=4, features=2, log2_size=12, base_resolution=8, max_resolution=64)
    assert grid.resolution.tolist() == [8, 16, 32, 64]
    # (8 + 1)^3 = 729 and 17^3 = 4913: only the first fits a 4096-entry table without hashing.
    assert grid.dense.tolist() == [True, False, False, False]
    assert grid(torch.rand(5, 3)).shape == (5, 8)


def test_encoding_interpolates_the_table_trilinearly():
    grid = HashGrid(levels=1, features=1, log2_size=12, base_resolution=4, max_resolution=4)
    with torch.no_grad():
        side = 5  # dense level: index = x + 5 y + 25 z
        coords = torch.stack(torch.meshgrid(*[torch.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
        index = coords[:, 0] + side * coords[:, 1] + side * side * coords[:, 2]
        grid.table[0, index, 0] = (coords.float() @ torch.tensor([1.0, 10.0, 100.0]))
    x = torch.tensor([[0.0, 0.0, 0.0], [0.25, 0.5, 0.75], [0.1, 0.3, 0.9], [1.0, 1.0, 1.0]])
    # The table holds a linear function of the vertex, so interpolation reproduces it exactly.
    expected = (x * 4) @ torch.tensor([1.0, 10.0, 100.0])
    torch.testing.assert_close(grid(x)[:, 0], expected, rtol=1e-5, atol=1e-4)


def test_box_corner_stays_inside_a_full_dense_table():
    grid = HashGrid(levels=1, features=2, log2_size=9, base_resolution=7, max_resolution=7)  # 8^3 = 512
    assert grid.dense.tolist() == [True]
    assert torch.isfinite(grid(torch.ones(3, 3))).all()


def test_hash_grid_fits_a_smooth_function():
    torch.manual_seed(0)
    grid = HashGrid(4, 2, 10, 4, 32)
    head = torch.nn.Linear(8, 1)
    opt = torch.optim.Adam([*grid.parameters(), *head.parameters()], lr=2e-2, eps=1e-15)
    f = lambda x: torch.sin(6 * x[:, 0]) * torch.cos(4 * x[:, 1]) + x[:, 2]  # noqa: E731
    for _ in range(80):
        x = torch.rand(512, 3)
        loss = torch.mean((head(grid(x))[:, 0] - f(x)) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
    x = torch.rand(2048, 3)
    with torch.no_grad():
        assert float(torch.mean((head(grid(x))[:, 0] - f(x)) ** 2)) < 0.1 * float(f(x).var())


@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_spherical_harmonics_are_orthonormal(degree):
    torch.manual_seed(1)
    d = torch.nn.functional.normalize(torch.randn(200000, 3, dtype=torch.float64), dim=-1)
    y = sh_encoding(d, degree)
    assert y.shape == (200000, degree ** 2)
    gram = (y.T @ y) / len(d) * 4 * math.pi  # Monte Carlo integral over the sphere
    np.testing.assert_allclose(gram.numpy(), np.eye(degree ** 2), atol=0.03)


def test_field_heads_have_the_right_shapes_and_ranges():
    field = SemanticField(NerfOptions.preset("cpu-test"))
    x = torch.rand(64, 3)
    d = torch.nn.functional.normalize(torch.randn(64, 3), dim=-1)
    sigma, rgb, logits = field(x, d)
    assert sigma.shape == (64,) and bool((sigma > 0).all())
    assert rgb.shape == (64, 3) and bool(((rgb >= 0) & (rgb <= 1)).all())
    assert logits.shape == (64, NUM_CLASSES) == (64, 6)
    assert not field.fused
