"""Pinhole rays meeting a level plane: where the walls' feet land on the floor."""

import numpy as np
import pytest

from image2bim.geometry.camera import Intrinsics, Pose, level_hits

K = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)


def test_rays_meet_the_level_plane_ahead_and_miss_it_above_the_horizon():
    pose = Pose.look_at([0.0, 0.0, 1.5], [1.5, 0.0, 0.0])  # 1.5 m up, looking 45 degrees down along +x
    xy, t = level_hits(K, pose, np.array([[320.0, 240.0], [320.0, -500.0]]), 0.0)
    assert xy[0] == pytest.approx([1.5, 0.0], abs=1e-9) and t[0] == pytest.approx(1.5 * np.sqrt(2.0))
    # 740 px above the centre looks 56 degrees above the axis, 11 above level: behind the camera.
    assert t[1] < 0
    # A plane above the camera is met by the upward rays.
    _, t = level_hits(K, pose, np.array([[320.0, -500.0]]), 3.0)
    assert t[0] > 0
