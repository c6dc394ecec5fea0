"""What a real capture carries beside the pixels, for the scale cues' bench scenes.

* **Markers** (``place_markers``): printed ArUco squares on walls, as ``Decal``s the renderer paints
  over the wall's albedo (paper on the wall: black 0.05, white 0.90, a white margin of one cell),
  each pixel the print's mean over the pixel's footprint, as a sensor integrates it.
  They change no geometry and no label (a sheet of paper on a wall is wall).
* **GPS** (``gps_exif``): each drone frame's camera centre as WGS84 EXIF, through a random heading
  and a local east-north-up frame about a fixed origin, with Gaussian noise (metres) as a consumer
  receiver has.
* **Metric poses** (``metric_transforms``): the true camera-to-world poses in nerfstudio's
  transforms.json (OpenGL camera axes), as a phone capture app (ARKit) writes them, with noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.camera import Intrinsics, Pose

MARKER_DICTIONARY = "DICT_4X4_50"
DECAL_SAMPLES = 4
"""Samples a side across each pixel a printed marker is averaged over (``Decal.paint``)."""
GPS_ORIGIN = (48.7785, 2.2905, 35.0)
"""lat, lon (degrees) and altitude (metres) of the east-north-up origin of the drone scenes."""
GPS_SIGMA_M = (1.0, 1.0, 2.0)
"""Noise of a GPS position east, north and up, metres (a consumer receiver)."""
METRIC_POSE_SIGMA_M = 0.01
"""Noise of a capture app's camera position, metres (visual-inertial odometry over a room)."""
_WGS84_A, _WGS84_E2 = 6378137.0, 6.69437999014e-3
_OPENCV_TO_OPENGL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Decal:
    """A printed square on a surface: ``origin`` (3,) the sheet's top-left corner seen from the front,
    ``u``, ``v`` (3,) unit vectors along its top and left edges, ``normal`` toward the viewer,
    ``cells`` (k, k) 0/1 (1 white) row by row, each ``cell_m`` metres; the marker's black square is
    the sheet minus a one-cell white margin."""

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    normal: np.ndarray
    cells: np.ndarray
    cell_m: float
    marker_id: int

    @property
    def marker_size_m(self) -> float:
        return self.cell_m * (len(self.cells) - 2)

    def paint(self, points: np.ndarray, rgb: np.ndarray, shade: np.ndarray, K: Intrinsics, pose: Pose,
              samples: int = DECAL_SAMPLES) -> None:
        """Overwrite ``rgb`` (n, 3) where ``points`` (n, 3, world frame) lie on the sheet (within 1 cm
        of its plane), with the sheet's mean over each pixel's area.

        A sensor integrates light over its pixel; a print sampled at the pixel centre alone has
        edges that jump a whole pixel, which puts a third of a pixel of noise into every marker
        corner (measured: 0.35 px rms with the true poses, a scale cue of 0.5-1 % from 20 px
        markers) that no real photo has. ``K`` and ``pose`` (cam from world) are
        the view's. Each pixel's footprint on the sheet is the ray's derivative there (a pixel's
        step right and down), and ``samples`` x ``samples`` points across it are averaged; where
        one falls off the sheet, the wall's colour already in ``rgb`` stands for it.
        """
        rel = points - self.origin
        a, b, d = rel @ self.u, rel @ self.v, rel @ self.normal
        size = self.cell_m * len(self.cells)
        on = np.flatnonzero((np.abs(d) < 0.01) & (a >= 0) & (a < size) & (b >= 0) & (b < size))
        if not len(on):
            return
        R = np.asarray(pose.R, dtype=float)
        ray = points[on] - pose.center  # camera centre to the hit, world
        depth = ray @ R[2]  # the hit's camera z
        along_n = ray @ self.normal
        axes = []
        for step in (R[0] / K.fx, R[1] / K.fy):  # a pixel's step at depth 1, world: the hit's move on the sheet
            w = depth[:, None] * step[None, :]
            move = w - ray * ((w @ self.normal) / along_n)[:, None]
            axes.append((move @ self.u, move @ self.v))
        offsets = (np.arange(samples) + 0.5) / samples - 0.5
        total = np.zeros(len(on), np.float32)
        covered = np.zeros(len(on), np.float32)
        k = len(self.cells)
        for oi in offsets:
            for oj in offsets:
                sa = a[on] + oi * axes[0][0] + oj * axes[1][0]
                sb = b[on] + oi * axes[0][1] + oj * axes[1][1]
                inside = (sa >= 0) & (sa < size) & (sb >= 0) & (sb < size)
                i = np.clip((sb / self.cell_m).astype(int), 0, k - 1)
                j = np.clip((sa / self.cell_m).astype(int), 0, k - 1)
                total += np.where(inside, np.where(self.cells[i, j] > 0, 0.90, 0.05), 0.0).astype(np.float32)
                covered += inside
        n = float(samples * samples)
        paper = (total / n * shade[on])[:, None]
        rgb[on] = paper + (1.0 - covered / n)[:, None] * rgb[on]


def marker_cells(marker_id: int, dictionary: str = MARKER_DICTIONARY) -> np.ndarray:
    """(k + 4, k + 4) cells of an ArUco marker of k x k bits: its black border, then a white margin;
    1 white, 0 black, rows top to bottom as the marker is printed."""
    import cv2

    aruco = cv2.aruco
    d = aruco.getPredefinedDictionary(getattr(aruco, dictionary))
    side = d.markerSize + 2  # the bits and the black border, one pixel per cell
    img = aruco.generateImageMarker(d, marker_id, side)
    cells = np.ones((side + 2, side + 2), np.uint8)
    cells[1:-1, 1:-1] = (img > 127).astype(np.uint8)
    return cells


def place_markers(walls, openings, count: int, size_m: float, rng: np.random.Generator,
                  interior: bool) -> list[Decal]:
    """``count`` markers of black edge ``size_m`` on the walls' seen faces (``WallSpec.normal`` side),
    clear of the openings, centred 1.0-1.6 m up (interiors) or 1.5-3 m up (exteriors), one wall each
    in a random order (round again when there are more markers than walls)."""
    decals: list[Decal] = []
    order = [int(i) for i in rng.permutation(len(walls))]
    up_world = np.array([0.0, 0.0, 1.0])
    for k in range(count):
        wi = order[k % len(walls)]
        w = walls[wi]
        cells = marker_cells(k)
        cell = size_m / (len(cells) - 2)
        sheet = cell * len(cells)
        spans = _free_spans(w, [o for o in openings if o.wall == wi], sheet)
        if not spans:
            continue
        lo, hi = spans[int(rng.integers(len(spans)))]
        along = float(rng.uniform(lo, hi))
        height = float(rng.uniform(1.0, 1.6) if interior else rng.uniform(1.5, 3.0))
        n = np.array([w.normal[0], w.normal[1], 0.0])
        centre = np.array([*(w.start + w.direction * along), height]) + 0.001 * n  # paper on the face
        # Seen from the front (looking along -n) u runs to the viewer's right and v down, as the
        # marker's image does.
        u = np.cross(-n, up_world)
        v = -up_world
        origin = centre - 0.5 * sheet * u - 0.5 * sheet * v
        decals.append(Decal(origin, u, v, n, cells, cell, k))
    return decals


def _free_spans(wall, openings, sheet: float) -> list[tuple[float, float]]:
    """Spans of the wall (distance from its start) where a sheet's centre may go, clear of openings."""
    half = 0.5 * sheet
    blocked = sorted((o.u0 - half - 0.1, o.u1 + half + 0.1) for o in openings)
    spans, cursor = [], 0.3 + half
    for a, b in blocked + [(wall.length - 0.3 - half, np.inf)]:
        if a > cursor:
            spans.append((cursor, a))
        cursor = max(cursor, b)
    return [(a, b) for a, b in spans if b - a > 0.05]


def _wgs84(enu: np.ndarray, origin=GPS_ORIGIN) -> tuple[float, float, float]:
    """lat, lon, alt of an east-north-up offset (metres) from ``origin`` (exact to first order)."""
    lat0 = math.radians(origin[0])
    s = math.sin(lat0)
    m = _WGS84_A * (1 - _WGS84_E2) / (1 - _WGS84_E2 * s * s) ** 1.5  # meridian radius of curvature
    n = _WGS84_A / math.sqrt(1 - _WGS84_E2 * s * s)
    return (origin[0] + math.degrees(enu[1] / (m + origin[2])),
            origin[1] + math.degrees(enu[0] / ((n + origin[2]) * math.cos(lat0))), origin[2] + enu[2])


def gps_exif(poses: list[Pose], rng: np.random.Generator):
    """One Pillow ``Image.Exif`` with a GPS position per pose (noisy), and the true heading, degrees."""
    from PIL import Image

    heading = float(rng.uniform(0.0, 360.0))
    c, s = math.cos(math.radians(heading)), math.sin(math.radians(heading))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = []
    for pose in poses:
        enu = rot @ pose.center + rng.normal(0.0, 1.0, 3) * np.array(GPS_SIGMA_M)
        lat, lon, alt = _wgs84(enu)
        exif = Image.Exif()
        gps = exif.get_ifd(0x8825)
        gps.update({1: "N" if lat >= 0 else "S", 2: _dms(abs(lat)), 3: "E" if lon >= 0 else "W",
                    4: _dms(abs(lon)), 5: 0 if alt >= 0 else 1, 6: round(abs(alt), 3)})
        out.append(exif)
    return out, heading


def _dms(deg: float) -> tuple[float, float, float]:
    d = math.floor(deg)
    m = math.floor((deg - d) * 60.0)
    return float(d), float(m), round((deg - d - m / 60.0) * 3600.0, 6)


def metric_transforms(names: list[str], poses: list[Pose], rng: np.random.Generator) -> dict:
    """nerfstudio's transforms.json of the true poses (metres), positions with ``METRIC_POSE_SIGMA_M`` noise."""
    frames = []
    for name, pose in zip(names, poses):
        m = pose.world_from_cam @ _OPENCV_TO_OPENGL
        m[:3, 3] += rng.normal(0.0, METRIC_POSE_SIGMA_M, 3)
        frames.append({"file_path": f"images/{name}.jpg", "transform_matrix": m.tolist()})
    return {"camera_model": "OPENCV", "frames": frames}
