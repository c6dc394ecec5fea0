"""Compare a reconstruction (sfm frame, arbitrary similarity) with a rendered scene's truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from image2bim.geometry.camera import views_from_json


def umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Similarity (s, R, t) with dst ~ s R src + t, least squares (Umeyama 1991); (n, 3) each."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    U, S, Vt = np.linalg.svd(xd.T @ xs / len(src))
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1.0
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / xs.var(0).sum())
    return s, R, mu_d - s * R @ mu_s


def true_views(scene_dir: Path) -> dict:
    """name -> true View (world frame, metres) of a ``synth.render_scene`` folder."""
    doc = json.loads((Path(scene_dir) / "poses.json").read_text())
    return {v.name: v for v in views_from_json(doc)}


def align_to_truth(views, scene_dir: Path):
    """Fit world_from_sfm on the camera centres; returns (s, R, t) and the centre errors (n,), metres."""
    truth = true_views(scene_dir)
    est = np.array([v.pose.center for v in views])
    ref = np.array([truth[v.name].pose.center for v in views])
    s, R, t = umeyama(est, ref)
    return (s, R, t), np.linalg.norm(s * est @ R.T + t - ref, axis=1)
