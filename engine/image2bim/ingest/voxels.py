"""Voxel down-sampling as a cloud is read: each chunk is reduced to its voxels and merged into the
running table, so a 20 M point scan never sits in memory at full density.

A voxel keeps the sum of its points (its centroid: averaging several returns also averages their
noise), of their colours, its point count, when the source has labels the confidence-weighted
votes per class (the label is the winner, the confidence its share of the votes), and when it has
intensities their sum (``mean_intensity``: a scan without colours is drawn by its intensity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..labels import CLASS_NAMES

N_CLASSES = max(CLASS_NAMES) + 1
_BITS = 21
_SPAN = 1 << _BITS
_HALF = _SPAN // 2


@dataclass
class VoxelTable:
    keys: np.ndarray  # (m,) int64
    sums: np.ndarray  # (m, 3) float64, relative to the origin
    colour_sums: np.ndarray  # (m, 3) float64
    counts: np.ndarray  # (m,) float64
    votes: np.ndarray | None  # (m, N_CLASSES) float64 or None
    intensity_sums: np.ndarray | None = None  # (m,) float64 or None


class VoxelGrid:
    """Accumulates chunks into voxels of edge ``size`` around ``origin`` (set by the first chunk)."""

    def __init__(self, size: float, labelled: bool, what: str = "cloud"):
        if not size > 0:
            raise InputError(f"voxel size must be positive, got {size}")
        self.size = float(size)
        self.labelled = labelled
        self.origin: np.ndarray | None = None
        self.table: VoxelTable | None = None
        self.points_read = 0
        self.what = what
        self.with_intensity = False

    def add(self, points: np.ndarray, colors=None, labels=None, confidence=None, weights=None,
            intensity=None) -> None:
        """``intensity`` (n,) in the file's own units, or None. A voxel's mean is only over all its
        points, so one chunk without intensity (an E57 scan without the field) drops it for all."""
        if len(points) == 0:
            return
        if self.table is None:
            self.with_intensity = intensity is not None
        elif self.with_intensity and intensity is None:
            self.with_intensity, self.table.intensity_sums = False, None
        if not self.with_intensity:
            intensity = None
        if self.origin is None:
            # Georeferenced files (UTM: millions of metres) keep their precision relative to this.
            self.origin = np.floor(points.min(axis=0))
        rel = points - self.origin
        idx = np.floor(rel / self.size).astype(np.int64) + _HALF
        if idx.min() < 0 or idx.max() >= _SPAN:
            raise InputError(f"{self.what}: the cloud spans more than {_SPAN * self.size:.0f} m at "
                             f"{self.size} m voxels (mixed units or stray points?)")
        keys = (idx[:, 0] << (2 * _BITS)) | (idx[:, 1] << _BITS) | idx[:, 2]
        w = np.ones(len(points)) if weights is None else np.asarray(weights, float)
        cols = np.zeros((len(points), 3)) if colors is None else np.asarray(colors, float)
        votes = None
        if self.labelled:
            lab = np.asarray(labels, np.int64)
            conf = np.ones(len(points)) if confidence is None else np.asarray(confidence, float)
            votes = np.zeros((len(points), N_CLASSES))
            votes[np.arange(len(points)), lab] = conf * w
        inten = None if intensity is None else np.asarray(intensity, float) * w
        part = _reduce(keys, rel * w[:, None], cols * w[:, None], w, votes, inten)
        self.points_read += len(points)
        self.table = part if self.table is None else _merge(self.table, part)

    def __len__(self) -> int:
        return 0 if self.table is None else len(self.table.keys)

    def result(self):
        """points (m, 3) world (origin added back), colours uint8, labels uint8 | None,
        confidence float32 | None, counts (m,)."""
        t = self.table
        c = t.counts[:, None]
        pts = t.sums / c + self.origin
        cols = np.clip(t.colour_sums / c + 0.5, 0, 255).astype(np.uint8)
        if t.votes is None:
            return pts, cols, None, None, t.counts
        lab = np.argmax(t.votes, axis=1)
        total = np.maximum(t.votes.sum(axis=1), 1e-12)
        conf = (t.votes[np.arange(len(lab)), lab] / total).astype(np.float32)
        return pts, cols, lab.astype(np.uint8), conf, t.counts

    def mean_intensity(self) -> np.ndarray | None:
        """(m,) each voxel's mean intensity in the file's units, in ``result()``'s order; None when the
        source has none."""
        t = self.table
        return None if t is None or t.intensity_sums is None else t.intensity_sums / t.counts


def grey_from_intensity(intensity: np.ndarray) -> np.ndarray:
    """(m, 3) uint8 grey levels: intensity units differ by scanner and format (0-1, 0-255, 0-65535,
    or signed), so the 1st to 99th percentile of the voxels' values is stretched over 0-255, as a
    scan viewer draws a cloud without colours."""
    lo, hi = np.percentile(intensity, [1.0, 99.0]) if len(intensity) else (0.0, 1.0)
    grey = np.clip((intensity - lo) / max(hi - lo, 1e-12) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return np.repeat(grey[:, None], 3, axis=1)


def _reduce(keys, sums, colour_sums, counts, votes, intensity=None) -> VoxelTable:
    uniq, inv = np.unique(keys, return_inverse=True)
    m = len(uniq)

    def acc(a):
        out = np.empty((m, a.shape[1]))
        for j in range(a.shape[1]):
            out[:, j] = np.bincount(inv, weights=a[:, j], minlength=m)
        return out

    return VoxelTable(uniq, acc(sums), acc(colour_sums), np.bincount(inv, weights=counts, minlength=m),
                      None if votes is None else acc(votes),
                      None if intensity is None else np.bincount(inv, weights=intensity, minlength=m))


def _merge(table: VoxelTable, part: VoxelTable) -> VoxelTable:
    """``table`` with ``part`` added (both with sorted unique keys): shared voxels summed in place, new
    ones inserted in key order. The same sums as reducing the two together (each shared voxel gets
    one addition), without sorting the whole table again for every chunk (on a 10 M point scan that
    sort was a third of the ingest stage)."""
    pos = np.searchsorted(table.keys, part.keys)
    hit = pos < len(table.keys)
    hit[hit] = table.keys[pos[hit]] == part.keys[hit]
    at = pos[hit]
    table.sums[at] += part.sums[hit]
    table.colour_sums[at] += part.colour_sums[hit]
    table.counts[at] += part.counts[hit]
    if table.votes is not None:
        table.votes[at] += part.votes[hit]
    if table.intensity_sums is not None:
        table.intensity_sums[at] += part.intensity_sums[hit]
    new = ~hit
    if not new.any():
        return table
    where = pos[new]  # sorted: each new key goes before the table's key at this position
    n_new = len(where)
    to_new = where + np.arange(n_new)
    to_old = np.arange(len(table.keys)) + np.searchsorted(where, np.arange(len(table.keys)), side="right")

    def woven(old, add):
        out = np.empty((len(old) + n_new,) + old.shape[1:], old.dtype)
        out[to_old], out[to_new] = old, add[new]
        return out

    # One column at a time, each old one let go as its new one is made: the table is held about
    # once, not twice (on a 9 M point facade scan the copy of the whole table was the stage's peak).
    for name in ("keys", "sums", "colour_sums", "counts", "votes", "intensity_sums"):
        if getattr(table, name) is not None:
            setattr(table, name, woven(getattr(table, name), getattr(part, name)))
    return table


def coarsen(points, colors, labels, confidence, counts, size: float, labelled: bool, chunk: int = 1_000_000):
    """The voxels again on a coarser grid (``max_points``): weighted by their point counts, added
    ``chunk`` at a time as a file is read (all at once, the temporaries of millions of voxels were
    the ingest stage's peak)."""
    grid = VoxelGrid(size, labelled)
    if len(points):
        grid.origin = np.floor(points.min(axis=0))  # all of them, as one pass would: the same voxels
    for s in range(0, len(points), chunk):
        part = slice(s, s + chunk)
        grid.add(points[part], colors[part], labels[part] if labelled else None,
                 confidence[part] if labelled else None, weights=counts[part])
    return grid.result()
