"""Volume rendering against an analytic field: a dense slab of one class at a known distance."""

import torch

from image2bim.labels import DOOR
from image2bim.nerf.render import distortion_loss, render_rays
from image2bim.nerf.sampling import OccupancyGrid


class _Slab(torch.nn.Module):
    """Density 200 where box-normalised x is in [0.5, 0.55), colour (0.2, 0.4, 0.6), class DOOR."""

    def __init__(self):
        super().__init__()
        self.semantic_mlp = torch.nn.Sequential(torch.nn.Linear(1, 6))

    def forward(self, x, d):
        inside = (x[:, 0] >= 0.5) & (x[:, 0] < 0.55)
        sigma = torch.where(inside, 200.0, 0.0)
        rgb = torch.tensor([0.2, 0.4, 0.6]).expand(len(x), 3)
        logits = torch.zeros(len(x), 6)
        logits[:, DOOR] = 10.0
        return sigma, rgb, logits


def _render(origins, directions, samples=200):
    grid = OccupancyGrid(4, 0.01, 0.95, "cpu")
    return render_rays(_Slab(), grid, torch.zeros(3), torch.full((3,), 4.0), origins, directions, samples,
                       0.05, torch.tensor([1.0, 1.0, 1.0]), perturb=False)


def test_depth_opacity_colour_and_class_of_a_slab():
    o = torch.tensor([[0.0, 2.0, 2.0], [0.5, 1.0, 3.0]])
    d = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    out = _render(o, d)
    # The slab starts at x = 2.0 m (0.5 of a 4 m box): rays from x = 0 and 0.5 hit it 2.0 and 1.5 away.
    torch.testing.assert_close(out["depth"], torch.tensor([2.0, 1.5]), atol=0.03, rtol=0)
    torch.testing.assert_close(out["accumulation"], torch.ones(2), atol=1e-3, rtol=0)
    torch.testing.assert_close(out["rgb"], torch.tensor([[0.2, 0.4, 0.6]] * 2), atol=1e-3, rtol=0)
    assert torch.softmax(out["logits"], -1).argmax(-1).tolist() == [DOOR, DOOR]


def test_rays_that_miss_see_the_background():
    out = _render(torch.tensor([[0.0, 2.0, 2.0], [-1.0, 6.0, 2.0]]),
                  torch.tensor([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]))  # along the slab's side; beside the box
    torch.testing.assert_close(out["accumulation"], torch.zeros(2))
    torch.testing.assert_close(out["rgb"], torch.ones(2, 3))


def test_distortion_prefers_one_surface_to_a_haze():
    t = torch.linspace(0.05, 3.95, 40).expand(2, 40)
    delta = torch.full((2, 40), 0.1)
    peaked = torch.zeros(40)
    peaked[20] = 1.0
    spread = torch.full((40,), 1.0 / 40)
    loss_peaked = distortion_loss(peaked[None], t[:1], delta[:1], 4.0)
    loss_spread = distortion_loss(spread[None], t[:1], delta[:1], 4.0)
    assert float(loss_peaked) < 0.1 * float(loss_spread)
    # Brute force O(n^2) definition for the spread weights.
    s = t[0] / 4.0
    brute = (spread[:, None] * spread[None] * (s[:, None] - s[None]).abs()).sum() + (spread ** 2 * 0.1 / 4).sum() / 3
    torch.testing.assert_close(loss_spread, brute)
