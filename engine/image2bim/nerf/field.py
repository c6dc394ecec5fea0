"""The radiance field: hash-grid encoding, density, view-dependent colour and class logits.

Positions enter normalised to the scene box, ``[0, 1]^3``. The multi-resolution hash grid
(instant-NGP) is pure torch: level ``l`` has resolution ``N_l = floor(N_min * b**l)`` with
``b = exp((ln N_max - ln N_min) / (L - 1))``; a level whose ``(N_l + 1)**3`` corners fit its table is
indexed densely, finer ones by the spatial hash ``x*1 ^ y*2654435761 ^ z*805459861 mod T``; the
eight corner features are blended trilinearly. When ``tinycudann`` is importable and the field runs
on CUDA, its fused HashGrid replaces the torch encoding (same configuration).

Heads (nerfacto's layout plus Semantic-NeRF's branch): the density MLP maps the encoding to a
density (``exp`` of a raw value, clamped, as nerfacto's ``trunc_exp``) and ``geo_features``; the colour
MLP takes those features and the spherical-harmonics encoding of the view direction; the semantic
MLP takes the features alone (labels do not depend on the view) and gives ``NUM_CLASSES`` logits.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from ..labels import CLASS_NAMES

NUM_CLASSES = max(CLASS_NAMES) + 1
_PRIMES = (1, 2654435761, 805459861)


class HashGrid(nn.Module):
    """Multi-resolution hash encoding of points in ``[0, 1]^3``: (n, 3) -> (n, levels x features)."""

    def __init__(self, levels: int, features: int, log2_size: int, base_resolution: int,
                 max_resolution: int):
        super().__init__()
        self.levels, self.features, self.size = levels, features, 2 ** log2_size
        growth = math.exp((math.log(max_resolution) - math.log(base_resolution)) / max(levels - 1, 1))
        res = [int(math.floor(base_resolution * growth ** i)) for i in range(levels)]
        self.register_buffer("resolution", torch.tensor(res, dtype=torch.int64), persistent=False)
        self.register_buffer("dense", torch.tensor([(r + 1) ** 3 <= self.size for r in res]), persistent=False)
        # instant-NGP's initialisation: small uniform features, so the first renders are near empty.
        self.table = nn.Parameter(torch.empty(levels, self.size, features).uniform_(-1e-4, 1e-4))
        offsets = torch.tensor([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=torch.int64)
        self.register_buffer("corners", offsets, persistent=False)

    @property
    def out_dim(self) -> int:
        return self.levels * self.features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, L = x.shape[0], self.levels
        scaled = x.clamp(0.0, 1.0)[:, None, :] * self.resolution.to(x.dtype)[None, :, None]  # (n, L, 3)
        base = torch.floor(scaled)
        frac = scaled - base
        # Per axis, the two corner coordinates (n, L, 3, 2) and their linear weights; the 8 corners
        # are broadcast products of these, which costs far less than building (n, L, 8, 3) tensors.
        # At x = 1 the upper corner (weight 0) would lie past the dense table: clamp it onto the last vertex.
        coord = torch.minimum(base.to(torch.int64)[..., None] + torch.arange(2, device=x.device),
                              self.resolution[None, :, None, None])
        weight = torch.stack([1.0 - frac, frac], -1)
        side = (self.resolution + 1)[None, :, None]
        dense_index = (coord[:, :, 0, :, None, None] + side[..., None, None] * coord[:, :, 1, None, :, None]
                       + (side * side)[..., None, None] * coord[:, :, 2, None, None, :])
        hashed = ((coord[:, :, 0, :, None, None] * _PRIMES[0]) ^ (coord[:, :, 1, None, :, None] * _PRIMES[1])
                  ^ (coord[:, :, 2, None, None, :] * _PRIMES[2]))
        index = torch.where(self.dense[None, :, None, None, None], dense_index, hashed & (self.size - 1))
        index = (index + (torch.arange(L, device=x.device) * self.size)[None, :, None, None, None]).view(-1)
        w = (weight[:, :, 0, :, None, None] * weight[:, :, 1, None, :, None] * weight[:, :, 2, None, None, :])
        feats = self.table.view(-1, self.features).index_select(0, index).view(n, L, 8, self.features)
        return (feats * w.view(n, L, 8, 1)).sum(2).reshape(n, self.out_dim)


def _tcnn_grid(levels, features, log2_size, base_resolution, max_resolution):
    """tinycudann's fused HashGrid with the same configuration, or None when it is not installed."""
    try:
        import tinycudann as tcnn
    except ImportError:
        return None
    growth = math.exp((math.log(max_resolution) - math.log(base_resolution)) / max(levels - 1, 1))
    return tcnn.Encoding(3, {"otype": "HashGrid", "n_levels": levels, "n_features_per_level": features,
                             "log2_hashmap_size": log2_size, "base_resolution": base_resolution,
                             "per_level_scale": growth})


def sh_encoding(directions: torch.Tensor, degree: int) -> torch.Tensor:
    """Real spherical harmonics of unit directions (n, 3) up to ``degree`` (1..4): (n, degree**2)."""
    x, y, z = directions.unbind(-1)
    out = [torch.full_like(x, 0.28209479177387814)]
    if degree > 1:
        out += [-0.48860251190291987 * y, 0.48860251190291987 * z, -0.48860251190291987 * x]
    if degree > 2:
        xx, yy, zz = x * x, y * y, z * z
        out += [1.0925484305920792 * x * y, -1.0925484305920792 * y * z,
                0.94617469575755997 * zz - 0.31539156525251999, -1.0925484305920792 * x * z,
                0.54627421529603959 * (xx - yy)]
    if degree > 3:
        out += [0.59004358992664352 * y * (-3.0 * xx + yy), 2.8906114426405538 * x * y * z,
                0.45704579946446572 * y * (1.0 - 5.0 * zz), 0.3731763325901154 * z * (5.0 * zz - 3.0),
                0.45704579946446572 * x * (1.0 - 5.0 * zz), 1.4453057213202769 * z * (xx - yy),
                0.59004358992664352 * x * (-xx + 3.0 * yy)]
    return torch.stack(out, dim=-1)


def _mlp(inp: int, hidden: int, out: int, layers: int) -> nn.Sequential:
    mods, width = [], inp
    for _ in range(layers):
        mods += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    mods.append(nn.Linear(width, out))
    return nn.Sequential(*mods)


class SemanticField(nn.Module):
    """Density, colour and class logits at box-normalised points (n, 3) seen along directions (n, 3)."""

    def __init__(self, options, use_tcnn: bool = False):
        super().__init__()
        o = options
        self.sh_degree, self.geo_features = o.sh_degree, o.geo_features
        grid = _tcnn_grid(o.hash_levels, o.hash_features, o.hash_log2_size, o.hash_base_resolution,
                          o.hash_max_resolution) if use_tcnn else None
        self.fused = grid is not None
        self.encoding = grid or HashGrid(o.hash_levels, o.hash_features, o.hash_log2_size,
                                         o.hash_base_resolution, o.hash_max_resolution)
        enc_dim = o.hash_levels * o.hash_features
        self.density_mlp = _mlp(enc_dim, o.hidden_dim, 1 + o.geo_features, 1)
        self.colour_mlp = _mlp(o.geo_features + o.sh_degree ** 2, o.hidden_dim, 3, 2)
        self.semantic_mlp = _mlp(o.geo_features, o.hidden_dim, NUM_CLASSES, 1)

    def density(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Density (n,) per reconstruction unit and geometry features (n, geo_features)."""
        enc = self.encoding(x).float()
        h = self.density_mlp(enc)
        # nerfacto's trunc_exp: exp keeps fine surfaces sharp; the clamp keeps its gradient finite.
        sigma = torch.exp(h[:, 0].clamp(max=15.0) - 1.0)
        return sigma, h[:, 1:]

    def forward(self, x: torch.Tensor, directions: torch.Tensor):
        """(density (n,), colour (n, 3) in 0..1, class logits (n, NUM_CLASSES))."""
        sigma, geo = self.density(x)
        rgb = torch.sigmoid(self.colour_mlp(torch.cat([geo, sh_encoding(directions, self.sh_degree)], -1)))
        return sigma, rgb, self.semantic_mlp(geo)
