"""Volume rendering of colour, depth, accumulated opacity and class logits along rays.

Samples are stratified in the ray's span inside the scene box; the occupancy grid drops samples in
empty cells before the field runs, and dropped samples have zero density. With densities
``sigma_i`` and spacing ``delta``: ``alpha_i = 1 - exp(-sigma_i delta)``, transmittance
``T_i = prod_{j<i} (1 - alpha_j)``, weights ``w_i = T_i alpha_i``. Colour = ``sum w_i c_i`` plus the
background colour times ``1 - sum w_i``; depth = ``sum w_i t_i / sum w_i`` (distance along the unit
ray, reconstruction units); class logits are composited like colour, unnormalised, and the softmax
is taken after compositing (Semantic-NeRF).
"""

from __future__ import annotations

import torch

from .sampling import ray_box


def render_rays(field, grid, low: torch.Tensor, high: torch.Tensor, origins: torch.Tensor,
                directions: torch.Tensor, samples: int, near: float, background: torch.Tensor,
                perturb: bool, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
    """Render rays (n, 3) world origins / unit directions, reconstruction frame.

    Returns ``rgb`` (n, 3), ``depth`` (n,) distance along the ray, ``accumulation`` (n,) opacity,
    ``logits`` (n, classes) composited class logits, the per-sample ``weights``, distances ``t`` and
    spacing ``delta`` (n, samples), and ``samples`` (the count the field evaluated).
    """
    n, dev = origins.shape[0], origins.device
    t_near, t_far = ray_box(origins, directions, low, high, near)
    hit = t_far > t_near
    t_far = torch.where(hit, t_far, t_near)
    offset = torch.rand((n, samples), device=dev, generator=generator) if perturb else \
        torch.full((n, samples), 0.5, device=dev)
    span = (t_far - t_near)[:, None]
    t = t_near[:, None] + span * (torch.arange(samples, device=dev)[None] + offset) / samples
    delta = (span / samples).expand(n, samples)
    x = origins[:, None, :] + t[..., None] * directions[:, None, :]
    xn = ((x - low) / (high - low)).view(-1, 3)
    valid = hit[:, None].expand(n, samples).reshape(-1)
    valid = valid & grid.occupied(xn)
    index = valid.nonzero(as_tuple=True)[0]
    classes = field.semantic_mlp[-1].out_features
    sigma = torch.zeros(n * samples, device=dev)
    rgb = torch.zeros(n * samples, 3, device=dev)
    logits = torch.zeros(n * samples, classes, device=dev)
    if len(index):
        dirs = directions[:, None, :].expand(n, samples, 3).reshape(-1, 3)[index]
        s, c, lg = field(xn[index], dirs)
        sigma = sigma.index_put((index,), s)
        rgb = rgb.index_put((index,), c)
        logits = logits.index_put((index,), lg)
    alpha = 1.0 - torch.exp(-sigma.view(n, samples) * delta)
    trans = torch.cumprod(torch.cat([torch.ones(n, 1, device=dev), 1.0 - alpha + 1e-10], 1), 1)[:, :-1]
    w = alpha * trans
    acc = w.sum(1)
    out_rgb = (w[..., None] * rgb.view(n, samples, 3)).sum(1) + (1.0 - acc)[:, None] * background
    depth = (w * t).sum(1) / acc.clamp(min=1e-6)
    out_logits = (w[..., None] * logits.view(n, samples, classes)).sum(1)
    return {"rgb": out_rgb, "depth": depth, "accumulation": acc, "logits": out_logits,
            "weights": w, "t": t, "delta": delta, "samples": torch.tensor(len(index))}


def distortion_loss(weights: torch.Tensor, t: torch.Tensor, delta: torch.Tensor, scale: float) -> torch.Tensor:
    """mip-NeRF 360's distortion loss, mean over rays: ``sum_ij w_i w_j |s_i - s_j| + sum_i w_i^2 d_i / 3``
    with ``s = t / scale`` (so the weight does not depend on the reconstruction's unit), in O(samples)."""
    s, d = t / scale, delta / scale
    w_before = torch.cumsum(weights, 1) - weights
    ws_before = torch.cumsum(weights * s, 1) - weights * s
    cross = 2.0 * (weights * (s * w_before - ws_before)).sum(1)
    return (cross + (weights * weights * d).sum(1) / 3.0).mean()
