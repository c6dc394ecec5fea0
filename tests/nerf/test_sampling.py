"""Scene box, ray-box intersection and the occupancy grid."""

import numpy as np
import torch

from image2bim.nerf.sampling import OccupancyGrid, SceneBox, ray_box


def test_scene_box_ignores_stray_points_and_adds_the_margin():
    rng = np.random.default_rng(0)
    pts = rng.uniform([0, 0, 0], [4, 2, 1], size=(5000, 3))
    pts[:10] = 1000.0  # a few wild SfM points
    box = SceneBox.fit(pts, percentile=1.0, margin=0.1)
    np.testing.assert_allclose(box.low, [-0.4, -0.2, -0.1], atol=0.06)
    np.testing.assert_allclose(box.high, [4.4, 2.2, 1.1], atol=0.06)


def test_ray_box_entry_exit_and_miss():
    low, high = torch.zeros(3), torch.ones(3)
    o = torch.tensor([[-1.0, 0.5, 0.5], [0.5, 0.5, 0.5], [-1.0, 2.0, 0.5]])
    d = torch.tensor([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    near, far = ray_box(o, d, low, high, near=0.05)
    torch.testing.assert_close(near[:2], torch.tensor([1.0, 0.05]))
    torch.testing.assert_close(far[:2], torch.tensor([2.0, 0.5]))
    assert far[2] <= near[2]  # passes beside the box


def test_occupancy_grid_keeps_only_cells_with_density():
    grid = OccupancyGrid(resolution=8, threshold=0.01, decay=0.95, device="cpu")
    assert bool(grid.occupied(torch.rand(10, 3)).all())  # everything counts until the first update

    def density(x):  # a dense slab 0.5 <= x < 0.625, empty elsewhere
        return torch.where((x[:, 0] >= 0.5) & (x[:, 0] < 0.625), 100.0, 0.0)

    share = grid.update(density, spacing=0.1, generator=torch.Generator().manual_seed(0))
    assert share == 1 / 8
    assert bool(grid.occupied(torch.tensor([[0.55, 0.3, 0.9]])).all())
    assert not bool(grid.occupied(torch.tensor([[0.2, 0.3, 0.9]])).any())
    # A cell that empties stays occupied while its decayed maximum is above the threshold.
    grid.update(lambda x: torch.zeros(len(x)), spacing=0.1)
    assert bool(grid.occupied(torch.tensor([[0.55, 0.3, 0.9]])).all())
