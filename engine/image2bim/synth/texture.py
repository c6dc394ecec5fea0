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
SPOT_FREQUENCY = 3.0
"""Frequency of the dark blotches, cycles per metre."""

#: material -> (base RGB 0..1, textured, contrast)
MATERIALS = {
    M.M_WALL: ((0.80, 0.74, 0.62), True, 1.0),
    M.M_PANE: ((0.45, 0.58, 0.68), True, 0.8),
    M.M_LEAF: ((0.55, 0.36, 0.22), True, 0.9),
    M.M_FLOOR: ((0.62, 0.48, 0.34), True, 1.1),
    M.M_CEILING: ((0.86, 0.86, 0.84), True, 0.8),
    M.M_WINDOW_REVEAL: ((0.88, 0.88, 0.90), True, 0.6),
    M.M_DOOR_REVEAL: ((0.40, 0.30, 0.22), True, 0.7),
    M.M_FURNITURE: ((0.35, 0.45, 0.40), True, 1.1),
    M.M_GROUND: ((0.42, 0.46, 0.32), True, 1.1),
    M.M_ROOF: ((0.45, 0.42, 0.42), True, 1.0),
    M.M_PLAIN_WALL: ((0.78, 0.78, 0.76), False, 0.0),
    M.M_PLAIN_CEILING: ((0.90, 0.90, 0.90), False, 0.0),
}

_CORNERS = [(dx, dy, dz) for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)]


def _hash(ix, iy, iz, salt: int) -> np.ndarray:
    """Uniform 0..1 per integer lattice point (a 64-bit integer mix; wraps on purpose)."""
    h = (ix.view(np.uint64) * np.uint64(0x9E3779B185EBCA87)
         ^ iy.view(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
         ^ iz.view(np.uint64) * np.uint64(0x165667B19E3779F9)
         ^ np.uint64(salt * 0x27D4EB2F165667C5 % 2**64))
    h ^= h >> np.uint64(29)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(32)
    return (h >> np.uint64(40)).astype(np.float64) / float(2**24 - 1)


def value_noise(p: np.ndarray, salt: int) -> np.ndarray:
    """Smooth noise 0..1 at points ``p`` (n, 3) in lattice units."""
    i = np.floor(p)
    f = p - i
    i = i.astype(np.int64)
    u = f * f * (3.0 - 2.0 * f)
    out = np.zeros(len(p))
    for dx, dy, dz in _CORNERS:
        w = ((u[:, 0] if dx else 1 - u[:, 0]) * (u[:, 1] if dy else 1 - u[:, 1])
             * (u[:, 2] if dz else 1 - u[:, 2]))
        out += w * _hash(i[:, 0] + dx, i[:, 1] + dy, i[:, 2] + dz, salt)
    return out


def _fade(freq: float, footprint_m: np.ndarray) -> np.ndarray:
    return np.clip((0.5 - freq * footprint_m) / 0.25, 0.0, 1.0)


def albedo(points: np.ndarray, materials: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
    """RGB albedo 0..1 (n, 3) of world points (n, 3, metres) of the given materials (n,).

    footprint_m : (n,) size of one pixel on the surface, metres (depth / focal, over the slant).
    """
    out = np.zeros((len(points), 3))
    for mat in np.unique(materials):
        sel = np.nonzero(materials == mat)[0]
        base, textured, contrast = MATERIALS.get(int(mat), ((0.5, 0.5, 0.5), True, 1.0))
        colour = np.broadcast_to(np.asarray(base), (len(sel), 3)).copy()
        if textured:
            p, fp = points[sel], footprint_m[sel]
            salt = 1000 * int(mat)
            signal = np.zeros(len(sel))
            for k in range(OCTAVES):
                freq = BASE_FREQUENCY * 2**k
                w = _fade(freq, fp)
                live = w > 0
                if not live.any():
                    break
                signal[live] += w[live] * (value_noise(p[live] * freq, salt + k) - 0.5) * 1.4
            spot = value_noise(p * SPOT_FREQUENCY, salt + 50)
            edge = np.maximum(0.02, SPOT_FREQUENCY * fp * 0.5)
            dark = np.clip((spot - 0.68) / edge + 0.5, 0.0, 1.0) * _fade(SPOT_FREQUENCY, fp)
            shade = np.clip(1.0 + contrast * signal, 0.15, 1.8) * (1.0 - 0.5 * dark)
            tint = value_noise(p * BASE_FREQUENCY, salt + 77) - 0.5
            colour *= shade[:, None] * (1.0 + 0.3 * tint[:, None] * np.array([1.0, -0.3, -1.0]))
        out[sel] = colour
    return np.clip(out, 0.0, 1.0)
