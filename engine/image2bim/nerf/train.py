"""Training data, the trainer (losses, Adam, pose refinement, checkpoints) and held-out metrics.

Data: every registered view of ``poses.json`` (OpenCV camera frame, ``cam_from_world``, sfm frame)
with its image (``frames.json``) and label-id mask (``ws.mask_path``). Every ``holdout_every``-th
view (by name order) is held out of training and scores PSNR and SSIM at the end.

Loss per step, over ``rays_per_batch`` random pixels of the training views:
``MSE(colour) + semantic_weight x cross-entropy(composited logits, mask class) + distortion_weight x
distortion + depth_weight x |depth - SfM distance| / box size`` (the last over
``depth_ray_fraction`` extra rays through the SfM keypoints of the training views: DS-NeRF's prior,
which fixes depth where walls are seen from few views; the first term's ``distortion`` is
mip-NeRF 360's loss on the sample weights: it pulls each ray's density into one surface
instead of a haze; distances measured in box sizes). Background
(class 0) is a class like the others unless ``ignore_background``: then those pixels only train
colour, for masks whose 0 means "not labelled" rather than "not a building element".

Pose refinement (optional): each training view has a learned ``(omega, v)`` in se(3), started at
zero; its rays are ``world_from_cam @ exp(omega, v)``. The corrections have their own Adam learning
rate; the exported cloud uses the refined rays and stays in the sfm frame of ``poses.json``.

Checkpoints (``ws.nerf/checkpoint.pt``, written atomically every ``checkpoint_every`` steps and at
the end) hold the step, field, optimiser, schedule, pose corrections, occupancy grid, random state
and the fingerprint of the inputs; a run with the same fingerprint resumes from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..atomic import atomic_path
from ..errors import StageError
from ..geometry.camera import View
from .field import NUM_CLASSES, SemanticField
from .render import distortion_loss, render_rays
from .sampling import OccupancyGrid, SceneBox

STAGE = "nerf"


@dataclass
class ViewData:
    """Training/evaluation tensors: images (V, H, W, 3) uint8 and masks (V, H, W) uint8 padded to the
    largest view, sizes (V, 2) width/height, intrinsics (V, 4) fx fy cx cy pixels, world_from_cam
    rotations (V, 3, 3) and camera centres (V, 3), sfm frame."""

    names: list[str]
    images: torch.Tensor
    masks: torch.Tensor
    sizes: torch.Tensor
    intrinsics: torch.Tensor
    rotations: torch.Tensor
    centres: torch.Tensor
    train: torch.Tensor
    """(V,) bool: view is used for training (else held out)."""


def load_view_data(views: list[View], image_paths: dict[str, Path], mask_paths: dict[str, Path],
                   holdout_every: int) -> ViewData:
    """Read the images and masks of ``views``; raises StageError naming a missing or bad file."""
    from PIL import Image

    views = sorted(views, key=lambda v: v.name)
    if not views:
        raise StageError(STAGE, "poses.json has no registered views")
    w_max = max(v.intrinsics.width for v in views)
    h_max = max(v.intrinsics.height for v in views)
    images = np.zeros((len(views), h_max, w_max, 3), np.uint8)
    masks = np.zeros((len(views), h_max, w_max), np.uint8)
    for i, v in enumerate(views):
        w, h = v.intrinsics.width, v.intrinsics.height
        for kind, paths in (("image", image_paths), ("mask", mask_paths)):
            path = paths.get(v.name)
            if path is None or not Path(path).exists():
                raise StageError(STAGE, f"no {kind} for registered view {v.name!r} ({path})")
            try:
                with Image.open(path) as im:
                    arr = np.asarray(im.convert("RGB") if kind == "image" else im)
            except OSError as exc:
                raise StageError(STAGE, f"{path}: cannot read {kind} ({exc})") from exc
            if arr.shape[:2] != (h, w):
                raise StageError(STAGE, f"{path}: {kind} is {arr.shape[1]}x{arr.shape[0]} pixels but its "
                                        f"camera in poses.json is {w}x{h}")
            if kind == "image":
                images[i, :h, :w] = arr
            else:
                if arr.ndim != 2:
                    raise StageError(STAGE, f"{path}: not a single-channel label-id mask")
                masks[i, :h, :w] = np.minimum(arr, NUM_CLASSES - 1)
    train = np.ones(len(views), bool)
    if 0 < holdout_every < len(views):
        train[::holdout_every] = False
    K = np.array([[v.intrinsics.fx, v.intrinsics.fy, v.intrinsics.cx, v.intrinsics.cy] for v in views])
    return ViewData([v.name for v in views], torch.from_numpy(images), torch.from_numpy(masks),
                    torch.tensor([[v.intrinsics.width, v.intrinsics.height] for v in views]),
                    torch.tensor(K, dtype=torch.float32),
                    torch.tensor(np.stack([v.pose.R.T for v in views]), dtype=torch.float32),
                    torch.tensor(np.stack([v.pose.center for v in views]), dtype=torch.float32),
                    torch.from_numpy(train))


def _so3_exp(omega: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (n, 3, 3) of axis-angle vectors (n, 3) (Rodrigues, stable near zero)."""
    theta2 = (omega * omega).sum(-1, keepdim=True)[..., None]
    theta = torch.sqrt(theta2 + 1e-12)
    k = torch.zeros(omega.shape[0], 3, 3, device=omega.device, dtype=omega.dtype)
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -omega[:, 2], omega[:, 1], -omega[:, 0]
    k = k - k.transpose(1, 2)
    a = torch.where(theta2 < 1e-8, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(theta2 < 1e-8, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / theta2.clamp(min=1e-12))
    return torch.eye(3, device=omega.device, dtype=omega.dtype)[None] + a * k + b * (k @ k)


class NerfModel:
    """Field + occupancy grid + scene box + pose corrections on one device."""

    def __init__(self, options, box: SceneBox, data: ViewData, device: torch.device, observations=None):
        self.options, self.box, self.data, self.device = options, box, data, device
        #: SfM observations for depth supervision: view index (m,), pixel u, v (m,), distance (m,), or None.
        self.observations = None if observations is None else \
            [torch.as_tensor(a).to(device) for a in observations]
        torch.manual_seed(options.seed)
        self.field = SemanticField(options, use_tcnn=device.type == "cuda").to(device)
        self.grid = OccupancyGrid(options.occupancy_resolution, options.occupancy_threshold,
                                  options.occupancy_decay, device)
        self.pose_deltas = torch.nn.Parameter(torch.zeros(len(data.names), 6, device=device))
        self.low = torch.tensor(box.low, dtype=torch.float32, device=device)
        self.high = torch.tensor(box.high, dtype=torch.float32, device=device)
        self.background = torch.tensor(options.background_colour, dtype=torch.float32, device=device)
        self.generator = torch.Generator(device=device).manual_seed(options.seed)
        self.images = data.images.to(device)
        self.masks = data.masks.to(device)
        self.sizes = data.sizes.to(device)
        self.K = data.intrinsics.to(device)
        self.R = data.rotations.to(device)
        self.C = data.centres.to(device)
        self.train_views = data.train.nonzero(as_tuple=True)[0].to(device)

    @property
    def spacing(self) -> float:
        """Typical sample spacing along a ray, reconstruction units (for the occupancy threshold)."""
        return float(self.box.size.mean()) / self.options.samples_per_ray

    def rays(self, view: torch.Tensor, u: torch.Tensor, v: torch.Tensor, refine: bool):
        """World rays through pixel positions (u, v) of views (image corner at 0, pixel centres at
        +0.5, as COLMAP's keypoints): origins (n, 3) and unit directions (n, 3), sfm frame."""
        K = self.K[view]
        d_cam = torch.stack([(u - K[:, 2]) / K[:, 0], (v - K[:, 3]) / K[:, 1], torch.ones_like(K[:, 0])], -1)
        R, origins = self.R[view], self.C[view]
        if refine:
            delta = self.pose_deltas[view]
            d_cam = (_so3_exp(delta[:, :3]) @ d_cam[..., None])[..., 0]
            origins = origins + (R @ delta[:, 3:, None])[..., 0]
        d = (R @ d_cam[..., None])[..., 0]
        return origins, d / d.norm(dim=-1, keepdim=True)

    def render(self, origins, directions, perturb: bool):
        return render_rays(self.field, self.grid, self.low, self.high, origins, directions,
                           self.options.samples_per_ray, self.options.near, self.background, perturb,
                           self.generator if perturb else None)

    @torch.no_grad()
    def render_view(self, index: int, refine: bool | None = None) -> dict[str, np.ndarray]:
        """Full render of view ``index``: ``rgb`` (h, w, 3) 0..1, ``distance`` along the ray and
        ``z_depth`` (h, w) reconstruction units, ``accumulation`` (h, w), ``probabilities`` (h, w, C)."""
        w, h = (int(s) for s in self.data.sizes[index])
        refine = bool(self.data.train[index]) and self.options.pose_refinement if refine is None else refine
        vv, uu = torch.meshgrid(torch.arange(h, device=self.device), torch.arange(w, device=self.device),
                                indexing="ij")
        u, v = uu.reshape(-1), vv.reshape(-1)
        view = torch.full_like(u, index)
        parts = {"rgb": [], "distance": [], "accumulation": [], "probabilities": [], "z_depth": []}
        for s in range(0, len(u), self.options.chunk_rays):
            sl = slice(s, s + self.options.chunk_rays)
            o, d = self.rays(view[sl], u[sl] + 0.5, v[sl] + 0.5, refine)
            out = self.render(o, d, perturb=False)
            parts["rgb"].append(out["rgb"])
            parts["distance"].append(out["depth"])
            parts["accumulation"].append(out["accumulation"])
            parts["probabilities"].append(torch.softmax(out["logits"], -1))
            # z-depth = distance x (optical axis . unit ray direction)
            axis = self.R[view[sl]][:, :, 2]
            parts["z_depth"].append(out["depth"] * (axis * d).sum(-1))
        res = {k: torch.cat(vals).cpu().numpy() for k, vals in parts.items()}
        return {k: a.reshape(h, w, -1) if a.ndim == 2 else a.reshape(h, w) for k, a in res.items()}

    def state_dict(self) -> dict:
        return {"field": self.field.state_dict(), "grid": self.grid.state_dict(),
                "pose_deltas": self.pose_deltas.detach().cpu(), "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self.field.load_state_dict(state["field"])
        self.grid.load_state_dict(state["grid"])
        with torch.no_grad():
            self.pose_deltas.copy_(state["pose_deltas"].to(self.device))
        self.generator.set_state(state["generator"])


@dataclass
class TrainResult:
    steps: int
    """Steps done in total (including any resumed from a checkpoint)."""
    resumed_from: int
    """Step of the checkpoint the run resumed from (0: a fresh start)."""
    losses: list[float]
    """Loss of each step of this run (colour MSE + weighted cross-entropy)."""
    occupied_fraction: float


def train(model: NerfModel, checkpoint: Path, fingerprint: dict, progress=None) -> TrainResult:
    """Train ``model`` for ``options.steps`` steps, resuming from ``checkpoint`` when it matches."""
    o, dev = model.options, model.device
    if len(model.train_views) == 0:
        raise StageError(STAGE, "no training views (all held out)")
    params = [{"params": model.field.parameters(), "lr": o.learning_rate, "eps": 1e-15}]
    if o.pose_refinement:
        params.append({"params": [model.pose_deltas], "lr": o.pose_learning_rate, "eps": 1e-15})
    optim = torch.optim.Adam(params)
    gamma = o.lr_final_factor ** (1.0 / max(o.steps, 1))
    sched = torch.optim.lr_scheduler.ExponentialLR(optim, gamma)
    start = 0
    if checkpoint.exists():
        try:
            state = torch.load(checkpoint, map_location=dev, weights_only=False)
        except (OSError, RuntimeError, ValueError, EOFError):
            state = None  # unreadable (a different torch, a foreign file): start again
        if state is not None and state.get("fingerprint") == fingerprint:
            try:
                model.load_state_dict(state["model"])
                optim.load_state_dict(state["optim"])
                sched.load_state_dict(state["sched"])
                start = int(state["step"])
            except (RuntimeError, KeyError, ValueError):
                # Saved by a differently built field (tinycudann on one machine, not on the other).
                raise StageError(STAGE, f"{checkpoint}: does not fit this model (saved with or without "
                                        "tinycudann?); delete it to train from scratch")
    ignore = 0 if o.ignore_background else -100
    losses: list[float] = []
    occupied = float(model.grid.mask.float().mean())

    def save(step):
        with atomic_path(checkpoint) as tmp:
            torch.save({"step": step, "fingerprint": fingerprint, "model": model.state_dict(),
                        "optim": optim.state_dict(), "sched": sched.state_dict()}, tmp)

    g = model.generator
    scale = float(model.box.size.mean())
    depth_obs = None
    if model.observations is not None and o.depth_weight > 0:
        train_obs = model.data.train.to(dev)[model.observations[0]]
        if bool(train_obs.any()):
            depth_obs = [a[train_obs] for a in model.observations]
    depth_rays = max(1, int(o.rays_per_batch * o.depth_ray_fraction))
    for step in range(start, o.steps):
        if step >= o.occupancy_warmup_steps and step % o.occupancy_update_every == 0:
            occupied = model.grid.update(lambda x: model.field.density(x)[0], model.spacing, g)
        pick = torch.randint(0, len(model.train_views), (o.rays_per_batch,), device=dev, generator=g)
        view = model.train_views[pick]
        size = model.sizes[view]
        u = (torch.rand(o.rays_per_batch, device=dev, generator=g) * size[:, 0]).long()
        v = (torch.rand(o.rays_per_batch, device=dev, generator=g) * size[:, 1]).long()
        target = model.images[view, v, u].float() / 255.0
        label = model.masks[view, v, u].long()
        origins, dirs = model.rays(view, u + 0.5, v + 0.5, o.pose_refinement)
        out = model.render(origins, dirs, perturb=True)
        colour_loss = torch.mean((out["rgb"] - target) ** 2)
        semantic_loss = torch.nn.functional.cross_entropy(out["logits"], label, ignore_index=ignore)
        if torch.isnan(semantic_loss):  # every pixel of the batch ignored
            semantic_loss = torch.zeros((), device=dev)
        loss = colour_loss + o.semantic_weight * semantic_loss
        if depth_obs is not None:
            k = torch.randint(0, len(depth_obs[0]), (depth_rays,), device=dev, generator=g)
            d_origins, d_dirs = model.rays(depth_obs[0][k], depth_obs[1][k], depth_obs[2][k], o.pose_refinement)
            rendered = model.render(d_origins, d_dirs, perturb=True)["depth"]
            loss = loss + o.depth_weight * torch.mean(torch.abs(rendered - depth_obs[3][k])) / scale
        if o.distortion_weight > 0:
            loss = loss + o.distortion_weight * distortion_loss(out["weights"], out["t"], out["delta"],
                                                                float(model.box.size.mean()))
        optim.zero_grad(set_to_none=True)
        loss.backward()
        optim.step()
        sched.step()
        losses.append(float(loss.detach()))
        if not math.isfinite(losses[-1]):
            raise StageError(STAGE, f"training diverged at step {step} (loss {losses[-1]}); "
                                    "lower NerfOptions.learning_rate")
        done = step + 1
        if progress is not None and (done % 10 == 0 or done == o.steps):
            progress.update(done, o.steps, f"step {done} loss {losses[-1]:.4f}")
        if done % o.checkpoint_every == 0 and done < o.steps:
            save(done)
    save(o.steps)
    return TrainResult(o.steps, start, losses, occupied)


def psnr(prediction: np.ndarray, target: np.ndarray) -> float:
    """Peak signal-to-noise ratio, dB, of images in 0..1."""
    mse = float(np.mean((np.asarray(prediction, float) - np.asarray(target, float)) ** 2))
    return float("inf") if mse == 0 else -10.0 * math.log10(mse)


def ssim(prediction: np.ndarray, target: np.ndarray) -> float:
    """Structural similarity of (h, w, 3) images in 0..1: Gaussian window sigma 1.5, channel mean
    (Wang et al. 2004, as nerfstudio's torchmetrics SSIM)."""
    from scipy.ndimage import gaussian_filter

    c1, c2 = 0.01 ** 2, 0.03 ** 2
    x, y = np.asarray(prediction, float), np.asarray(target, float)
    f = lambda a: gaussian_filter(a, sigma=(1.5, 1.5, 0), truncate=3.5)  # noqa: E731 (11x11 window)
    mx, my = f(x), f(y)
    vx, vy, cov = f(x * x) - mx * mx, f(y * y) - my * my, f(x * y) - mx * my
    s = ((2 * mx * my + c1) * (2 * cov + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))
    return float(s.mean())


def heldout_metrics(model: NerfModel, on_render=None) -> dict:
    """Mean PSNR (dB) and SSIM over the held-out views (empty when none is held out);
    ``on_render(index, rgb)`` sees each render."""
    held = (~model.data.train).nonzero(as_tuple=True)[0].tolist()
    if not held:
        return {}
    p, s = [], []
    for i in held:
        w, h = (int(v) for v in model.data.sizes[i])
        pred = model.render_view(i)["rgb"]
        if on_render is not None:
            on_render(i, pred)
        target = model.data.images[i, :h, :w].numpy() / 255.0
        p.append(psnr(pred, target))
        s.append(ssim(pred, target))
    return {"heldout_views": len(held), "psnr_db": round(float(np.mean(p)), 3),
            "ssim": round(float(np.mean(s)), 4)}
