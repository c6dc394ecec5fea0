"""The printed markers' paint: each pixel is the print's mean over the pixel's footprint."""

import numpy as np
import pytest

from image2bim.geometry.camera import Intrinsics, Pose
from image2bim.synth.extras import Decal

WALL = 0.4  # the wall's colour already in the pixel


def _sheet():
    """A 0.2 m sheet on the plane z = 0 (normal +z), two cells of 0.1 m a side: row 0 black, white."""
    cells = np.array([[0, 1], [1, 1]])
    return Decal(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                 cells, 0.1, 0)


def _paint(points, pose, K):
    rgb = np.full((len(points), 3), WALL, np.float32)
    _sheet().paint(np.asarray(points, float), rgb, np.ones(len(points), np.float32), K, pose)
    return rgb[:, 0]


def test_a_pixel_over_an_edge_is_the_mean_of_both_sides():
    """Seen straight on from 1 m at 100 px per unit depth a pixel is 1 cm: one whose centre lies on
    the black-white edge is half of each, one a cell inside is the cell's, one over the sheet's
    border half paper and half wall, and a pixel off the sheet is left alone."""
    K = Intrinsics(100.0, 100.0, 50.0, 50.0, 100, 100)
    pose = Pose.look_at((0.1, 0.1, 1.0), (0.1, 0.1, 0.0), up=(0.0, 1.0, 0.0))
    got = _paint([(0.1, 0.05, 0.0), (0.05, 0.05, 0.0), (0.15, 0.05, 0.0), (0.199, 0.05, 0.0), (0.25, 0.05, 0.0)],
                 pose, K)
    assert got == pytest.approx([0.475, 0.05, 0.90, 0.5 * 0.90 + 0.5 * WALL, WALL], abs=1e-6)


def test_a_slanted_view_spreads_a_pixel_along_the_slant():
    """Seen at 60 degrees from the normal a pixel's footprint is twice as long across the tilt: 0.75
    cm from the edge it still straddles it, where seen straight on it lies in one cell."""
    K = Intrinsics(100.0, 100.0, 50.0, 50.0, 100, 100)
    point = (0.1075, 0.05, 0.0)
    straight = Pose.look_at((0.1075, 0.05, 1.0), point, up=(0.0, 1.0, 0.0))
    slanted = Pose.look_at((0.1075 - np.sqrt(3.0), 0.05, 1.0), point, up=(0.0, 0.0, 1.0))
    assert _paint([point], straight, K)[0] == pytest.approx(0.90, abs=1e-6)
    assert 0.05 < _paint([point], slanted, K)[0] < 0.90
