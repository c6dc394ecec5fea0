"""The plan tidied: corners closed, and a wall continuing past a partition's end reaching it."""

import numpy as np

from image2bim.artifacts.walls import Wall
from image2bim.options import WallOptions
from image2bim.walls.tidy import close_corners


def wall(wid, start, end, points=1000):
    d = np.subtract(end, start) / np.linalg.norm(np.subtract(end, start))
    return Wall(wid, tuple(map(float, start)), tuple(map(float, end)), (-float(d[1]), float(d[0])), 0.0, 2.5, 0.9,
                points, (0, 0, 0, 0))


def test_two_ends_meet_at_their_lines_crossing():
    a, b = close_corners([wall("a", (0, 0), (3.0, 0)), wall("b", (4.0, 1.0), (4.0, 3))], WallOptions())
    assert np.allclose(a.end, (4.0, 0.0)) and np.allclose(b.start, (4.0, 0.0))


def test_a_wall_past_a_partitions_end_reaches_the_corner_the_other_piece_took():
    """An outer wall in two pieces, either side of a partition that meets it: the left piece and
    the partition close their corner; the right piece, left 1.3 m short by its points, goes on to
    that corner, so the room on the right is closed too."""
    left = wall("left", (-5.0, 3.3), (-0.2, 3.3))
    partition = wall("partition", (-0.2, -3.3), (-0.2, 3.3))
    right = wall("right", (5.2, 3.3), (1.1, 3.3))
    out = {w.id: w for w in close_corners([left, partition, right], WallOptions())}
    assert np.allclose(out["left"].end, (-0.2, 3.3)) and np.allclose(out["partition"].end, (-0.2, 3.3))
    assert np.allclose(out["right"].end, (-0.2, 3.3))
    # Beyond corner_extend_m (2 m) it stays where its points end.
    far = wall("right", (5.2, 3.3), (2.0, 3.3))
    out = {w.id: w for w in close_corners([left, partition, far], WallOptions())}
    assert np.allclose(out["right"].end, (2.0, 3.3))


def test_pieces_of_one_face_line_a_little_apart_become_one_wall():
    """0.85 m between two pieces of a room's side (the split was at a wider gap in the points, and
    the ends moved since): one wall, with the longer piece's line and the pieces' outer ends."""
    from image2bim.walls.tidy import join_collinear

    low = wall("low", (5.21, -3.29), (5.21, 0.74), points=900)
    high = wall("high", (5.205, 1.59), (5.205, 3.29), points=400)
    (joined,) = join_collinear([low, high], WallOptions())
    assert np.allclose(joined.start, (5.21, -3.29)) and np.allclose(joined.end, (5.21, 3.29))
    assert joined.inlier_count == 1300 and joined.normal == low.normal
    # Wider than max_gap_m (1 m), or facing the other way, or another wall across the gap: two walls.
    assert len(join_collinear([low, wall("high", (5.21, 1.9), (5.21, 3.29))], WallOptions())) == 2
    assert len(join_collinear([low, wall("back", (5.21, 3.29), (5.21, 1.59))], WallOptions())) == 2
    across = wall("across", (4.0, 1.2), (6.0, 1.2))
    assert len(join_collinear([low, high, across], WallOptions())) == 3


def test_an_l_corner_left_open_beyond_the_reach_closes_when_the_other_end_is_on_the_line():
    """A sparse scan's far wall seen over its upper 2.5 m only (2.5 m short of the corner, past
    corner_extend_m); the wall it meets ends on its line: that end is the evidence, and it closes."""
    side = wall("side", (0.0, 5.0), (0.0, 2.5))
    front = wall("front", (0.003, 0.0), (6.0, 0.0))  # its end 3 mm off the side's line
    out = {w.id: w for w in close_corners([side, front], WallOptions())}
    assert np.allclose(out["side"].end, (0.0, 0.0)) and np.allclose(out["front"].start, (0.0, 0.0))
    # An end 20 cm off the line is another wall's: left open.
    off = wall("front", (0.2, 0.0), (6.0, 0.0))
    out = {w.id: w for w in close_corners([side, off], WallOptions())}
    assert np.allclose(out["side"].end, (0.0, 2.5))
    # A wall goes on by at most its own length.
    short = wall("side", (0.0, 3.5), (0.0, 2.5))
    out = {w.id: w for w in close_corners([short, front], WallOptions())}
    assert np.allclose(out["side"].end, (0.0, 2.5))


def _l_room(inner_start_y):
    """Seed 115's L-shaped room with noisy masks, as the walls stage left it: every corner closed but
    one, the inner wall found over its last 0.71 m only (from y = ``inner_start_y``)."""
    return [wall("w0", (-2.75, -3.467), (0.142, -3.466)), wall("w1", (0.138, inner_start_y), (0.137, -0.514)),
            wall("w2", (0.137, -0.514), (2.805, -0.513)), wall("w3", (2.805, -0.513), (2.804, 3.459)),
            wall("w4", (2.804, 3.459), (-2.752, 3.458)), wall("w5", (-2.752, 3.458), (-2.75, -3.467))]


def test_a_plan_open_at_one_corner_only_closes_there_however_far():
    from image2bim.walls.tidy import close_last_gap

    walls = _l_room(-1.227)
    assert close_corners(walls, WallOptions()) == walls  # 2.24 m: past the reach and the wall's own length
    out = {w.id: w for w in close_last_gap(walls, WallOptions())}
    # w1 goes on along its own line to w0's end (2.24 m), and w0's end moves onto that line (3 mm).
    start = np.array(out["w1"].start)
    assert abs(start[1] + 3.466) < 1e-3 and abs(start[0] - 0.141) < 1e-3
    assert np.allclose(out["w0"].end, out["w1"].start)
    assert [out[w.id] for w in walls[2:]] == walls[2:]


def test_a_plan_with_other_free_ends_or_an_end_off_the_line_stays_open():
    from image2bim.walls.tidy import close_last_gap

    walls = _l_room(-1.227)
    # A third free end (a stub in the room): the gap is not the plan's last, nothing moves.
    stub = wall("stub", (-1.0, 0.0), (-1.0, 1.0))
    assert close_last_gap(walls + [stub], WallOptions()) == walls + [stub]
    # The free end 20 cm off the other wall's line is another wall's.
    off = [w if w.id != "w0" else wall("w0", (-2.75, -3.467), (-0.06, -3.466)) for w in walls]
    assert close_last_gap(off, WallOptions()) == off
    # A wall across the gap: nothing is built through it.
    across = wall("across", (-0.5, -2.5), (0.8, -2.5))
    assert close_last_gap(walls + [across], WallOptions()) == walls + [across]


def test_a_plan_with_one_free_end_has_the_wall_whose_line_it_lies_on_go_on_to_it():
    """Two rooms side by side, the outer wall along y = 0 found only from x = 0 to the partition's
    foot at x = 4 (no floor line with the paper's palette): the one free end, the right wall's foot
    at (7, 0), lies on that wall's line 3 m ahead. The outer wall goes on to it, and the partition's
    corner becomes a T-junction (seed 119's apartment: IoU 0.74 -> 0.99)."""
    from image2bim.walls.tidy import close_last_gap

    walls = [wall("w0", (0.0, 0.0), (4.0, 0.0)), wall("w1", (7.0, 0.004), (7.0, 5.0)),
             wall("w2", (7.0, 5.0), (0.0, 5.0)), wall("w3", (0.0, 5.0), (0.0, 0.0)),
             wall("w4", (4.0, 5.0), (4.0, 0.0))]
    assert close_corners(walls, WallOptions()) == walls  # 3 m: past the reach
    out = {w.id: w for w in close_last_gap(walls, WallOptions())}
    assert np.allclose(out["w0"].start, (0.0, 0.0)) and np.allclose(out["w0"].end, (7.0, 0.0))
    assert np.allclose(out["w1"].start, (7.0, 0.0)) and out["w4"] == walls[4]
    # A free end that lies on no wall's line ahead (a stub standing in a room) leaves the plan as it is.
    closed = [wall("w0", (0.0, 0.0), (7.0, 0.0)), wall("w1", (7.0, 0.0), (7.0, 5.0)), *walls[2:4]]
    stub = wall("stub", (3.0, 5.0), (3.0, 3.5))
    assert close_last_gap(closed + [stub], WallOptions()) == closed + [stub]


def test_a_plan_with_one_free_end_past_a_corner_has_it_go_back_to_the_corner():
    """Seed 152's facade, rerun with another seed: the front wall ends on the side wall's line at
    y = -6.72, and the side wall runs on 0.59 m past it, to nothing. That end goes back to the corner."""
    from image2bim.walls.tidy import close_last_gap

    walls = [wall("w0", (15.83, -6.72), (-15.84, -6.72)), wall("w1", (15.83, 6.71), (15.83, -7.31)),
             wall("w2", (-15.84, 6.71), (15.83, 6.71)), wall("w3", (-15.84, -6.72), (-15.84, 6.71))]
    out = {w.id: w for w in close_last_gap(walls, WallOptions())}
    assert np.allclose(out["w1"].end, (15.83, -6.72)) and np.allclose(out["w1"].start, (15.83, 6.71))
    assert [out[k] for k in ("w0", "w2", "w3")] == [walls[0], walls[2], walls[3]]
    # Farther past the corner than corner_extend_m (2 m): a wall of its own, left as it is.
    long = [walls[0], wall("w1", (15.83, 6.71), (15.83, -9.0)), *walls[2:]]
    assert close_last_gap(long, WallOptions()) == long


def test_walls_are_numbered_from_the_plans_bottom_counter_clockwise_whichever_way_a_hair_tips_them():
    """A rectangle's side walls have their middles exactly level with the plan's middle: a
    millimetre up or down must not renumber the walls (the count used to start at -x)."""
    from image2bim.walls.tidy import ordered

    for tip in (-0.001, 0.0, 0.001):
        walls = [wall("left", (0, 4 + tip), (0, tip)), wall("top", (6, 4), (0, 4)),
                 wall("bottom", (0, 0), (6, 0)), wall("right", (6, 0), (6, 4))]
        out = ordered(walls)
        assert [w.id for w in out] == ["w0", "w1", "w2", "w3"]
        assert [w.start for w in out] == [(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0 + tip)]
