"""A wall measured (``walls.measure``): here, a room's walls under one ceiling (``shared_ceiling``)."""

import pytest

from image2bim.artifacts.walls import Wall
from image2bim.options import WallOptions
from image2bim.walls.measure import shared_ceiling


def _wall(name, top, height_from, base=0.0) -> Wall:
    return Wall(name, (0.0, 0.0), (4.0, 0.0), (0.0, 1.0), base, top - base, 0.9, 100, (0.0, 1.0, 0.0, 0.0),
                height_from=height_from)


def test_a_wall_without_a_ceiling_line_of_its_own_is_raised_to_its_storeys_ceiling():
    """Seed 130's L-room under mask noise 0.2: five walls' ceiling lines at 2.972-2.976 m, the sixth's
    top from its points alone at 2.559 m (truth 2.97)."""
    room = [_wall(f"w{i}", t, "ceiling_line") for i, t in enumerate((2.972, 2.974, 2.974, 2.975, 2.976))]
    short = _wall("w5", 2.559, "points")
    out = shared_ceiling(room + [short], WallOptions())
    assert out[:5] == room
    assert out[5].height == pytest.approx(2.974) and out[5].height_from == "ceiling_lines"
    # The highest wall pixels the photos show are a lower bound too.
    low = shared_ceiling(room + [_wall("w5", 2.40, "wall_top")], WallOptions())[5]
    assert low.height == pytest.approx(2.974) and low.height_from == "ceiling_lines"


def test_the_shared_ceiling_only_raises_and_needs_a_flat_ceiling_on_two_walls_of_the_storey():
    room = [_wall("w0", 2.60, "ceiling_line"), _wall("w1", 2.61, "ceiling_line")]
    # Above the ceiling lines (a wall's points on a gable): it keeps its own top.
    tall = _wall("w2", 3.10, "points")
    assert shared_ceiling(room + [tall], WallOptions())[2] == tall
    # One ceiling line is not a storey's ceiling.
    short = _wall("w2", 2.20, "points")
    assert shared_ceiling(room[:1] + [short], WallOptions())[1] == short
    # A sloping ceiling (lines 0.8 m apart) leaves every wall its own.
    attic = [_wall("w0", 2.20, "ceiling_line"), _wall("w1", 3.00, "ceiling_line")]
    assert shared_ceiling(attic + [short], WallOptions())[2] == short
    # Another storey's ceiling lines (their walls' bases 3 m up) say nothing of this one's.
    upstairs = [_wall("u0", 5.6, "ceiling_line", base=3.0), _wall("u1", 5.6, "ceiling_line", base=3.0)]
    assert shared_ceiling(upstairs + [short], WallOptions())[2] == short
    # A top from the ceiling plane or a sky edge is measured: it stays; and 0 turns the rule off.
    measured = _wall("w2", 2.20, "ceiling")
    assert shared_ceiling(room + [measured], WallOptions())[2] == measured
    sky = _wall("w2", 2.20, "sky")
    assert shared_ceiling(room + [sky], WallOptions())[2] == sky
    assert shared_ceiling(room + [short], WallOptions(shared_ceiling_min_walls=0))[2] == short
