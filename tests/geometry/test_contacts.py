"""Contacts between two labels in a mask (``geometry.contacts``), against their definition read
pixel by pixel: a pair of neighbours, ``upper`` on the image-up side of ``lower``, no third label
within ``clear_px`` of either pixel, neither within ``clear_px`` of the border.

The masks are random blobs of five labels on 60 x 80 pixels; the camera looks level (image up is
-v) or rolled a quarter turn (image up is -u), so both neighbour directions are read.
"""

import numpy as np
import pytest

from image2bim.geometry.camera import Intrinsics, Pose, View
from image2bim.geometry.contacts import LabelEdges, close_seams, contact_pixels, runs

K = Intrinsics(80.0, 80.0, 40.0, 30.0, 80, 60)
LEVEL = View("level", K, Pose.look_at((0.0, -5.0, 1.5), (0.0, 0.0, 1.5)))
ROLLED = View("rolled", K, Pose.look_at((0.0, -5.0, 1.5), (0.0, 0.0, 1.5), up=(1.0, 0.0, 0.0)))


def _mask(seed: int, dtype=np.uint8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    mask = np.zeros((60, 80), dtype)
    for _ in range(25):
        v, u = rng.integers(0, 60), rng.integers(0, 80)
        mask[v:v + rng.integers(3, 20), u:u + rng.integers(3, 25)] = rng.integers(0, 5)
    return mask


def _by_definition(mask, upper, lower, r, towards_up):
    """The contacts' edge points, pixel by pixel: ``towards_up`` is the image step (du, dv) from a
    pixel to the one above it (the camera's up is the same over the whole image here)."""
    h, w = mask.shape

    def clear(v, u):
        if r and not (r <= v < h - r and r <= u < w - r):
            return False
        box = mask[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1]
        return bool(np.isin(box, (upper, lower)).all())

    du, dv = towards_up
    found = set()
    for v in range(h):
        for u in range(w):
            vu, uu = v + dv, u + du
            if not (0 <= vu < h and 0 <= uu < w):
                continue
            if mask[v, u] == lower and mask[vu, uu] == upper and clear(v, u) and clear(vu, uu):
                found.add((u + 0.5 + 0.5 * du, v + 0.5 + 0.5 * dv))
    return found


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("r", [0, 1, 2])
@pytest.mark.parametrize("view,towards_up", [(LEVEL, (0, -1)), (ROLLED, (-1, 0))])
def test_the_contacts_are_those_of_the_definition(seed, r, view, towards_up):
    mask = _mask(seed)
    for upper, lower in ((1, 4), (5, 1), (0, 1), (2, 3)):
        pixels, marks = contact_pixels(mask, view, upper, lower, r, 30.0)
        assert {tuple(p) for p in pixels} == _by_definition(mask, upper, lower, r, towards_up)
        assert len({tuple(p) for p in pixels}) == len(pixels)
        # Each contact marks its lower-label pixel, and only those are marked.
        assert marks.sum() == len(pixels)
        assert np.all(mask[marks] == lower)


def test_one_table_of_edges_serves_every_pair_of_labels_and_any_integer_mask():
    mask = _mask(3)
    edges = LabelEdges(mask)
    for upper, lower in ((1, 4), (0, 1), (3, 2)):
        shared, _ = contact_pixels(mask, LEVEL, upper, lower, 2, 30.0, edges=edges)
        alone, _ = contact_pixels(mask, LEVEL, upper, lower, 2, 30.0)
        wide, _ = contact_pixels(mask.astype(np.int64), LEVEL, upper, lower, 2, 30.0)  # numpy's path
        assert np.array_equal(shared, alone) and np.array_equal(shared, wide)
    assert len(LabelEdges(np.full((60, 80), 1, np.uint8)).pairs[0][0]) == 0


def test_a_thin_seam_of_background_between_two_labels_is_split_between_them():
    # Ceiling (5) over a 3-pixel seam over wall (1) over a 6-pixel seam over floor (4); on the right a
    # wall (1) beside a wall across a 2-pixel seam, and a box of background standing on the floor.
    mask = np.full((50, 60), 4, np.uint8)
    mask[:10, :40] = 5
    mask[10:13, :40] = 0
    mask[13:30, :40] = 1
    mask[30:36, :40] = 0
    mask[:36, 40:48], mask[:36, 48:50], mask[:36, 50:] = 1, 0, 1
    mask[40:46, 5:15] = 0
    out, width = close_seams(mask, 4, 0, [(5, 1)])
    assert out[8:15, 20].tolist() == [5, 5, 5, 5, 1, 1, 1]  # the middle pixel to the pair's first
    assert np.all(width[10:13, :36] == 3) and np.all(out[10:13, :40] != 0)
    assert np.array_equal(out[30:, :], mask[30:, :])  # too wide, another pair, a box: left as they are
    assert np.array_equal(out[:, 48:50], mask[:, 48:50])
    assert np.count_nonzero(width) == 3 * 40
    assert mask[11, 20] == 0  # the input is not modified
    # The wall-floor pair with a wider limit closes the lower seam, the box stays background.
    out, width = close_seams(mask, 6, 0, [(5, 1), (1, 4)])
    assert out[29:37, 20].tolist() == [1, 1, 1, 1, 4, 4, 4, 4] and np.all(width[30:36, :30] == 6)
    assert np.all(out[40:46, 5:15] == 0)
    assert np.array_equal(close_seams(mask, 0, 0, [(5, 1)])[0], mask)


def test_a_sloping_seam_closes_by_its_width_across_not_down_the_columns():
    # A foot line at 60 degrees to the rows with a seam 2 pixels wide across it (its pixels' spans
    # 1.4-3 pixels, as the raster falls), 4 pixels down a column.
    v, u = np.mgrid[0:80, 0:80]
    d = (v - 40) * np.cos(np.radians(60)) - (u - 40) * np.sin(np.radians(60))  # signed distance across
    mask = np.where(d < -1.0, 1, np.where(d > 1.0, 4, 0)).astype(np.uint8)
    out, width = close_seams(mask, 3, 0, [(1, 4)])
    assert not np.any(out == 0)
    assert 1 <= width[mask == 0].min() and width.max() <= 3
    assert np.all(out[d < -0.75] == 1) and np.all(out[d > 0.75] == 4)
    assert np.array_equal(close_seams(mask, 1, 0, [(1, 4)])[0], mask)


def test_runs_split_the_contacts_into_connected_straight_pieces():
    # Two separate floor lines, one bent: three straight pieces, each run's contacts together.
    mask = np.full((60, 80), 4, np.uint8)
    mask[:30, 5:35] = 1
    for u in range(45, 75):
        mask[:20 + max(0, u - 60), u] = 1
    pixels, marks = contact_pixels(mask, LEVEL, 1, 4, 2, 30.0)
    pieces = runs(pixels, marks, LEVEL, 1.0)
    assert sorted(len(p) for p in pieces) == [15, 16, 30]
    assert sum(len(p) for p in pieces) == len(pixels) + 1  # the kink's contact ends both of its pieces
    flat = [p for p in pieces if len(p) == 30][0]
    assert np.all(pixels[flat][:, 1] == 30.0)
