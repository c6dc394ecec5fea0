"""Procedural solid textures: the albedo of a 3D hit point, vectorised over all pixels at once.

Multi-octave value noise (lattice spacing 2 m down to 3 cm) plus sharp-edged dark blotches gives
SIFT blobs and corners at every distance the cameras see. Each octave fades out where one pixel
covers more than a quarter of its period (``footprint_m``), which keeps far surfaces from
aliasing into view-dependent noise that would not match across frames.
"""

from __future__ import annotations

import numpy as np

from . import mesh as M

BASE_FREQUENCY = 0.5
"""Lowest noise frequency, cycles per metre."""
OCTAVES = 7
"""Noise octaves, each twice the previous frequency (0.5 .. 32 cycles per metre)."""
SPOT_OCTAVE = 3
"""The octave (4 cycles per metre) whose peaks become sharp-edged dark blotches."""

#: material -> (base RGB 0..1, textured, contrast[, frequency scale]); exterior surfaces are seen
#: from 20-40 m, so their pattern is coarser (at full scale it would fade out to flat blur).
MATERIALS = {
    M.M_FACADE: ((0.80, 0.74, 0.62), True, 1.0, 0.35),
    # Doors and panes are small from the drone: strong, mid-sized blotches still give SIFT points.
    M.M_FACADE_PANE: ((0.40, 0.55, 0.68), True, 1.3, 0.7),
    M.M_FACADE_LEAF: ((0.60, 0.38, 0.22), True, 1.5, 0.7),
    M.M_WALL: ((0.80, 0.74, 0.62), True, 1.0),
    M.M_PANE: ((0.45, 0.58, 0.68), True, 0.8),
    M.M_LEAF: ((0.55, 0.36, 0.22), True, 0.9),
    M.M_FLOOR: ((0.62, 0.48, 0.34), True, 1.1),
    M.M_CEILING: ((0.86, 0.86, 0.84), True, 0.8),
    M.M_WINDOW_REVEAL: ((0.88, 0.88, 0.90), True, 0.6),
    M.M_DOOR_REVEAL: ((0.40, 0.30, 0.22), True, 0.7),
    M.M_FURNITURE: ((0.35, 0.45, 0.40), True, 1.1),
    M.M_GROUND: ((0.42, 0.46, 0.32), True, 1.1, 0.5),
    M.M_ROOF: ((0.45, 0.42, 0.42), True, 1.0, 0.5),
    M.M_PLAIN_WALL: ((0.78, 0.78, 0.76), False, 0.0),
    M.M_PLAIN_CEILING: ((0.90, 0.90, 0.90), False, 0.0),
}

_PERIOD = 64
"""Lattice period of the noise table, cells. Each salt rotates and shifts the lookup, so octaves
and surfaces neither line up nor repeat together."""
_S1 = _PERIOD + 1
_S2 = _S1 * _S1
_TABLE: list = []
_TRANSFORMS: dict = {}


def _table() -> np.ndarray:
    """Random lattice values 0..1, float32, (_PERIOD + 1)^3 with the first layer repeated (wraps)."""
    if not _TABLE:
        core = np.random.default_rng(4242).random((_PERIOD,) * 3, dtype=np.float32)
        _TABLE.append(np.pad(core, ((0, 1),) * 3, mode="wrap").reshape(-1))
    return _TABLE[0]


def _transform(salt: int):
    if salt not in _TRANSFORMS:
        rng = np.random.default_rng([777, salt])
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        _TRANSFORMS[salt] = (q.astype(np.float32), rng.uniform(0, _PERIOD, 3).astype(np.float32))
    return _TRANSFORMS[salt]


def value_noise(p: np.ndarray, salt: int) -> np.ndarray:
    """Smooth noise 0..1 (float32) at points ``p`` (n, 3) in lattice units; ``salt`` picks the field."""
    table = _table()
    rot, shift = _transform(salt)
    p = np.asarray(p, dtype=np.float32)
    # Per-axis contiguous arrays: column views of (n, 3) are strided and several times slower.
    cols = [np.ascontiguousarray(p[:, k]) for k in range(3)]
    idx = None
    us = []
    for j, stride in enumerate((_S2, _S1, 1)):
        q = cols[0] * rot[0, j] + cols[1] * rot[1, j] + cols[2] * rot[2, j] + shift[j]
        fl = np.floor(q)
        f = q - fl
        us.append(f * f * (3.0 - 2.0 * f))
        i = (fl.astype(np.int32) & (_PERIOD - 1)) * stride
        idx = i if idx is None else idx + i
    ux, uy, uz = us

    def lerp(a, b, t):
        return a + (b - a) * t

    def edge(off):  # along z between the two lattice values at offset ``off``
        return lerp(table[idx + off], table[idx + (off + 1)], uz)

    return lerp(lerp(edge(0), edge(_S1), uy), lerp(edge(_S2), edge(_S2 + _S1), uy), ux)


def _fade(freq: float, footprint_m: np.ndarray) -> np.ndarray:
    return np.clip((0.5 - freq * footprint_m) / 0.25, 0.0, 1.0)


def albedo(points: np.ndarray, materials: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
    """RGB albedo 0..1 (n, 3) of world points (n, 3, metres) of the given materials (n,).

    footprint_m : (n,) size of one pixel on the surface, metres (depth / focal, over the slant).
    """
    out = np.zeros((len(points), 3), dtype=np.float32)
    for mat in np.unique(materials):
        sel = np.nonzero(materials == mat)[0]
        base, textured, contrast, *rest = MATERIALS.get(int(mat), ((0.5, 0.5, 0.5), True, 1.0))
        scale = rest[0] if rest else 1.0
        colour = np.broadcast_to(np.asarray(base, np.float32), (len(sel), 3)).copy()
        if textured:
            p, fp = points[sel].astype(np.float32), footprint_m[sel].astype(np.float32)
            salt = 100 * int(mat)
            signal = np.zeros(len(sel), dtype=np.float32)
            tint = dark = None
            for k in range(OCTAVES):
                freq = scale * BASE_FREQUENCY * 2**k
                w = _fade(freq, fp)
                live = w > 0
                if live.all():
                    v = value_noise(p * np.float32(freq), salt + k)
                else:
                    v = np.full(len(sel), 0.5, dtype=np.float32)
                    if live.any():
                        v[live] = value_noise(p[live] * np.float32(freq), salt + k)
                signal += w * (v - 0.5) * 1.4
                if k == 0:
                    tint = v - 0.5
                if k == SPOT_OCTAVE:
                    # Sharp-edged dark blotches where this octave peaks: corners for SIFT.
                    edge = np.maximum(0.02, freq * fp * 0.5)
                    dark = np.clip((v - 0.68) / edge + 0.5, 0.0, 1.0) * w
            shade = np.clip(1.0 + contrast * signal, 0.15, 1.8) * (1.0 - 0.5 * dark)
            colour *= shade[:, None] * (1.0 + 0.3 * tint[:, None] * np.array([1.0, -0.3, -1.0], np.float32))
        out[sel] = colour
    return np.clip(out, 0.0, 1.0)
