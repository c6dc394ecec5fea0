"""Pinhole cameras and poses.

Frames: the *camera* frame is OpenCV's (x right, y down, z forward, as COLMAP uses).
``cam_from_world`` maps a world point to the camera frame: ``x_cam = R @ x_world + t``.
The world frame of the reconstruction stages is COLMAP's ("sfm" frame, arbitrary scale) until
the orient stage writes ``world_from_sfm``; after it, world is metres, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, pixels; ``width`` x ``height`` image. Pixel centres at +0.5."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, factor: float) -> "Intrinsics":
        """Intrinsics of the same camera with the image resized by ``factor``."""
        return Intrinsics(self.fx * factor, self.fy * factor, self.cx * factor, self.cy * factor,
                          int(round(self.width * factor)), int(round(self.height * factor)))

    def to_dict(self) -> dict:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
                "width": self.width, "height": self.height}

    @staticmethod
    def from_dict(d: dict) -> "Intrinsics":
        return Intrinsics(float(d["fx"]), float(d["fy"]), float(d["cx"]), float(d["cy"]),
                          int(d["width"]), int(d["height"]))


@dataclass(frozen=True)
class Pose:
    """``cam_from_world`` rigid motion: rotation ``R`` (3, 3) and translation ``t`` (3,)."""

    R: np.ndarray
    t: np.ndarray

    @property
    def center(self) -> np.ndarray:
        """Camera centre in the world frame, (3,)."""
        return -self.R.T @ self.t

    @property
    def world_from_cam(self) -> np.ndarray:
        """(4, 4) world_from_cam matrix."""
        m = np.eye(4)
        m[:3, :3] = self.R.T
        m[:3, 3] = self.center
        return m

    def to_cam(self, points_world: np.ndarray) -> np.ndarray:
        """(n, 3) world points to the camera frame."""
        return points_world @ self.R.T + self.t

    def to_dict(self) -> dict:
        return {"R": np.asarray(self.R).tolist(), "t": np.asarray(self.t).tolist()}

    @staticmethod
    def from_dict(d: dict) -> "Pose":
        return Pose(np.asarray(d["R"], dtype=float), np.asarray(d["t"], dtype=float))

    @staticmethod
    def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> "Pose":
        """Camera at ``eye`` looking at ``target`` with image-up toward world ``up`` (world frame)."""
        eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
        z = target - eye
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-9:  # looking straight along up: pick any right vector
            x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])  # rows: camera axes expressed in world
        return Pose(R, -R @ eye)


def project(points_world: np.ndarray, K: Intrinsics, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (n, 2) of world points and their depth along the optical axis (n,)."""
    pc = pose.to_cam(np.asarray(points_world, dtype=float))
    z = pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K.fx * pc[:, 0] / z + K.cx
        v = K.fy * pc[:, 1] / z + K.cy
    return np.stack([u, v], axis=1), z


def pixel_rays(K: Intrinsics, pose: Pose, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame rays through pixel positions (n, 2): origins (n, 3) and unit directions (n, 3)."""
    pixels = np.asarray(pixels, dtype=float)
    # Filled in place rather than stacked and normed through np.linalg (the same floats): the openings
    # stage calls this once for each of thousands of mask components, where the wrappers were most of it.
    d_cam = np.empty((len(pixels), 3))
    d_cam[:, 0] = (pixels[:, 0] - K.cx) / K.fx
    d_cam[:, 1] = (pixels[:, 1] - K.cy) / K.fy
    d_cam[:, 2] = 1.0
    d_world = d_cam @ pose.R  # R.T @ d for each row
    d_world /= np.sqrt(np.add.reduce(d_world * d_world, axis=1))[:, None]
    origins = np.empty_like(d_world)
    origins[:] = pose.center
    return origins, d_world


@dataclass(frozen=True)
class View:
    """One registered frame: its name (the image's stem), intrinsics and ``cam_from_world``."""

    name: str
    intrinsics: Intrinsics
    pose: Pose


def views_to_json(views: list[View], frame: str = "sfm") -> dict:
    """The ``poses.json`` document. ``frame`` names the world frame the poses are in."""
    return {"frame": frame, "camera_convention": "opencv", "views": [
        {"name": v.name, "intrinsics": v.intrinsics.to_dict(), "cam_from_world": v.pose.to_dict()}
        for v in views]}


def views_from_json(doc: dict) -> list[View]:
    return [View(d["name"], Intrinsics.from_dict(d["intrinsics"]), Pose.from_dict(d["cam_from_world"]))
            for d in doc["views"]]


def level_hits(K: Intrinsics, pose: Pose, pixels: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Where the rays through pixel positions (n, 2) meet the level plane at height ``z`` (world
    frame): plan points (n, 2) and the distance along each unit ray (n,); a ray that meets it behind
    the camera has t <= 0, one parallel to it a non-finite t (its point is then not a point)."""
    o, d = pixel_rays(K, pose, pixels)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z - o[:, 2]) / d[:, 2]
        return o[:, :2] + t[:, None] * d[:, :2], t

