"""Walls from the masks' floor lines (walls/lines.py): the directions the lines are grouped on."""

import math

import numpy as np
import pytest

from image2bim.options import WallOptions
from image2bim.walls.boundaries import Piece
from image2bim.walls.lines import oblique_directions


def _piece(view, a, b, n=40):
    """A straight run of floor contacts from plan point a to b (metres), seen from the left of a -> b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    xy = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    u = (b - a) / np.linalg.norm(b - a)
    normal = np.array([-u[1], u[0]])
    return Piece(view, "floor", xy, np.full(n, 0.01), normal, float(normal @ a), xy.mean(axis=0) + normal)


def test_an_angled_wall_the_floor_lines_see_in_several_views_gives_its_own_direction():
    """An angled room's slanted wall (74 degrees, its normal at 164), too few points to be a face of
    its own on seed 0: its floor lines in three views give it a direction; a slanted run in one
    view (a blob of a noisy mask) does not, nor do runs along the plan's directions."""
    square = [_piece(v, (0, 0), (6.6, 0)) for v in range(3)] + [_piece(v, (0, 4), (0, 0)) for v in range(3)]
    slanted = [_piece(v, (6.66, 0.0), (7.79, 3.93)) for v in (18, 20, 22)]
    lone = [_piece(5, (2.0, 1.0), (2.7, 1.8))]  # 49 degrees, one view
    found = oblique_directions(square + slanted + lone, [0.0, 90.0], WallOptions())
    normal = math.degrees(math.atan2(-(7.79 - 6.66), 3.93 - 0.0)) % 180.0
    assert found == [pytest.approx(normal, abs=0.01)] and 163 < found[0] < 165
    assert oblique_directions(square + lone, [0.0, 90.0], WallOptions()) == []
    # Seen in three views (boundary_oblique_min_views) it is one.
    again = [_piece(v, (2.0, 1.0), (2.7, 1.8)) for v in (6, 7)]
    assert len(oblique_directions(square + lone + again, [0.0, 90.0], WallOptions())) == 1
    # Floor lines rounding a house's corner, 6 degrees off its walls, 0.86 m in two views, and one
    # 0.5 m long in three: within a corner's reach (corner_snap_m) at both ends, no wall of their own.
    corner = [_piece(6, (6.358, 4.561), (6.454, 3.785)), _piece(35, (-6.371, -4.577), (-6.453, -3.716))]
    stub = [_piece(v, (6.47, -4.099), (6.337, -4.578)) for v in (20, 21, 24)]
    assert oblique_directions(square + corner + stub, [0.0, 90.0], WallOptions()) == []
