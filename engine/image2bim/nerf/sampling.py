"""Scene box, ray-box intersection, and the occupancy grid that skips empty space.

The scene box is axis-aligned in the reconstruction ("sfm") frame, fitted to the SfM points:
per axis the ``box_percentile`` and ``100 - box_percentile`` percentiles (stray points do not blow
it up), grown by ``box_margin`` of its size on every side. Rays are sampled only inside it; no
contraction is applied, because the building is what the cloud is for and the box holds it.

The occupancy grid (instant-NGP / nerfacc) stores, per cell of a ``resolution^3`` grid over the box,
a running maximum of the density seen there, decayed at each update. A sample whose cell holds
``density x spacing <= threshold`` is dropped before the field is evaluated; until the warm-up ends
every cell counts as occupied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class SceneBox:
    """Axis-aligned box, reconstruction frame: ``low`` and ``high`` (3,) corners."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]

    @staticmethod
    def fit(points: np.ndarray, percentile: float, margin: float) -> "SceneBox":
        """Box around the bulk of ``points`` (n, 3): robust percentiles per axis, grown by ``margin``."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        low = np.percentile(pts, percentile, axis=0)
        high = np.percentile(pts, 100.0 - percentile, axis=0)
        size = np.maximum(high - low, 1e-6 * max(float(np.max(high - low)), 1e-6))
        grow = margin * size
        return SceneBox(tuple(float(v) for v in low - grow), tuple(float(v) for v in high + grow))

    @property
    def size(self) -> np.ndarray:
        return np.asarray(self.high) - np.asarray(self.low)

    def to_dict(self) -> dict:
        return {"low": list(self.low), "high": list(self.high)}


def ray_box(origins: torch.Tensor, directions: torch.Tensor, low: torch.Tensor, high: torch.Tensor,
            near: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Entry and exit distances (n,) of rays with the box (slab method); exit <= entry: a miss."""
    inv = 1.0 / torch.where(directions.abs() < 1e-9, torch.full_like(directions, 1e-9), directions)
    t0, t1 = (low - origins) * inv, (high - origins) * inv
    t_near = torch.minimum(t0, t1).amax(-1).clamp(min=near)
    t_far = torch.maximum(t0, t1).amin(-1)
    return t_near, t_far


class OccupancyGrid:
    """Running-max density per cell over the box; ``occupied(x)`` for box-normalised points (n, 3)."""

    def __init__(self, resolution: int, threshold: float, decay: float, device):
        self.resolution, self.threshold, self.decay = resolution, threshold, decay
        self.density = torch.full((resolution ** 3,), 1e6, device=device)  # all occupied at first
        self.mask = torch.ones(resolution ** 3, dtype=torch.bool, device=device)

    def _index(self, x: torch.Tensor) -> torch.Tensor:
        cell = (x.clamp(0.0, 1.0 - 1e-6) * self.resolution).to(torch.int64)
        return cell[:, 0] + self.resolution * (cell[:, 1] + self.resolution * cell[:, 2])

    def occupied(self, x: torch.Tensor) -> torch.Tensor:
        return self.mask[self._index(x)]

    @torch.no_grad()
    def update(self, density_fn, spacing: float, generator: torch.Generator | None = None,
               max_cells: int = 2 ** 21) -> float:
        """Re-measure density at a jittered point in each cell (a random subset on large grids).

        ``spacing`` is the sample spacing along rays, reconstruction units (the density's unit is its
        inverse); returns the occupied share. Grids above ``max_cells`` cells re-measure a random subset.
        """
        r, dev = self.resolution, self.density.device
        n_cells = r ** 3
        cells = torch.arange(n_cells, device=dev) if n_cells <= max_cells else \
            torch.randint(0, n_cells, (max_cells,), device=dev, generator=generator)
        ijk = torch.stack([cells % r, (cells // r) % r, cells // (r * r)], -1).float()
        x = (ijk + torch.rand(ijk.shape, device=dev, generator=generator)) / r
        sigma = torch.cat([density_fn(chunk) for chunk in x.split(2 ** 18)])
        first = bool((self.density >= 1e6).all())
        if first:
            self.density.zero_()
        self.density.mul_(self.decay)
        self.density[cells] = torch.maximum(self.density[cells], sigma)
        self.mask = self.density * spacing > self.threshold
        # Keep at least the densest cells: an all-empty grid would stop every gradient.
        if not bool(self.mask.any()):
            self.mask[torch.argmax(self.density)] = True
        return float(self.mask.float().mean())

    def state_dict(self) -> dict:
        return {"density": self.density.cpu(), "mask": self.mask.cpu()}

    def load_state_dict(self, state: dict) -> None:
        self.density = state["density"].to(self.density.device)
        self.mask = state["mask"].to(self.mask.device)
