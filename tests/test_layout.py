"""Stage "layout": which side the cameras were on, storeys, walls per storey, rooms."""

import numpy as np
import pytest

from image2bim.artifacts.walls import Wall
from image2bim.layout import capture_side, find_rooms, split_by_storey, storeys
from image2bim.options import LayoutOptions


def wall(wid, start, end, normal, thickness=None, base=0.0, height=2.7, points=500):
    return Wall(wid, tuple(start), tuple(end), tuple(normal), base, height, 0.9, points,
                (normal[0], normal[1], 0.0, 0.0), thickness)


def apartment(W=10.0, D=7.0, a=4.5, b=3.5, tp=0.12, tq=0.14):
    """Inner faces [0, W] x [0, D]; partitions at x = a (face on the left room's side) and y = b in
    the right part (face on the lower room's side)."""
    x1, x2, y1 = a - tp / 2, a + tp / 2, b - tq / 2
    return [wall("w0", (0, 0), (W, 0), (0, 1)), wall("w1", (W, 0), (W, D), (-1, 0)),
            wall("w2", (W, D), (0, D), (0, -1)), wall("w3", (0, D), (0, 0), (1, 0)),
            wall("w4", (x1, 0), (x1, D), (-1, 0), thickness=tp), wall("w5", (W, y1), (x2, y1), (0, -1), thickness=tq)]


def test_normals_toward_the_middle_are_an_interior_else_an_exterior():
    walls = apartment()
    assert capture_side(walls) == "interior"
    flipped = [wall(w.id, w.end, w.start, (-w.normal[0], -w.normal[1])) for w in walls[:4]]
    assert capture_side(flipped) == "exterior"


def test_three_rooms_with_their_areas_and_bounding_walls():
    walls = apartment()
    level = {"id": "L1", "elevation": 0.0, "height": 2.7}
    rooms = find_rooms(walls, level, LayoutOptions())
    assert len(rooms) == 3
    areas = sorted(r["area"] for r in rooms)
    true = sorted([(4.5 - 0.06) * 7.0, (10 - 4.56) * (3.5 - 0.07), (10 - 4.56) * (7.0 - 3.57)])
    assert areas == pytest.approx(true, rel=0.002)
    for r in rooms:
        poly = np.array(r["polygon"])
        x, y = poly[:, 0], poly[:, 1]
        assert np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) > 0  # counter-clockwise
        assert r["level_id"] == "L1" and r["height"] == 2.7
    left = min(rooms, key=lambda r: np.mean(np.array(r["polygon"])[:, 0]))
    assert left["wall_ids"] == ["w0", "w2", "w3", "w4"]
    upper = max(rooms, key=lambda r: np.mean(np.array(r["polygon"])[:, 1]) + np.mean(np.array(r["polygon"])[:, 0]))
    assert set(upper["wall_ids"]) == {"w1", "w2", "w4", "w5"}  # w4 and w5 by their far faces


def test_rows_of_windows_make_storeys_and_walls_split_per_storey():
    walls = [wall("w0", (0, 0), (20, 0), (0, -1), height=9.9)]
    windows = [{"id": f"win{k}{j}", "host_wall_id": "w0", "center": [2.0 + 3 * j, 0.0, 1.6 + 3.2 * k],
                "width": 1.0, "height": 1.2} for k in range(3) for j in range(5)]
    doors = [{"id": "door0", "host_wall_id": "w0", "center": [9.0, 0.0, 1.05], "width": 0.9, "height": 2.1}]
    levels = storeys(walls, windows, LayoutOptions())
    assert [lv["elevation"] for lv in levels] == pytest.approx([0.0, 3.2, 6.4], abs=1e-6)
    assert levels[-1]["height"] == pytest.approx(9.9 - 6.4)
    pieces, wins, drs = split_by_storey(walls, windows, doors, levels)
    assert [p["id"] for p in pieces] == ["w0", "w0-2", "w0-3"]
    assert [p["base_z"] for p in pieces] == pytest.approx([0.0, 3.2, 6.4])
    assert [p["level_id"] for p in pieces] == ["L1", "L2", "L3"]
    assert {(o["host_wall_id"], o["level_id"]) for o in wins if o["center"][2] > 7} == {("w0-3", "L3")}
    assert drs[0]["host_wall_id"] == "w0" and drs[0]["level_id"] == "L1"
    # One row, or rows off a regular period: one storey.
    assert len(storeys(walls, [w for w in windows if w["center"][2] < 3], LayoutOptions())) == 1
    for w in windows:
        if w["center"][2] > 7:
            w["center"][2] += 1.5
    assert len(storeys(walls, windows, LayoutOptions())) == 1


def test_each_floor_rises_by_the_windows_stacked_over_the_ones_below_not_by_the_rows_medians():
    # Seed 130's house: each wall's windows at their own height (1.517-1.625 m), the same on both
    # storeys, 2.890 m apart; one window of the ground floor's fourth wall was not found. Each row's
    # median falls on another wall's window: 4.4535 - 1.529 = 2.9245 m.
    walls = [wall(f"w{i}", (0, 2 * i), (12, 2 * i), (0, -1), height=6.38) for i in range(4)]
    sills = (1.517, 1.529, 1.599, 1.625)
    windows = [{"id": f"win{k}{i}{j}", "host_wall_id": f"w{i}", "center": [2.0 + 3 * j, 2.0 * i, z + 2.890 * k],
                "width": 1.2, "height": 1.35}
               for k in range(2) for i, z in enumerate(sills) for j in range(3) if (k, i, j) != (0, 3, 2)]
    levels = storeys(walls, windows, LayoutOptions())
    assert [lv["elevation"] for lv in levels] == pytest.approx([0.0, 2.890], abs=1e-6)
    # No window above another (the upper ones moved along their walls by a width): the rows' period.
    for w in windows:
        if w["center"][2] > 3:
            w["center"][0] += 1.2
    assert [lv["elevation"] for lv in storeys(walls, windows, LayoutOptions())] == pytest.approx([0.0, 2.9245], abs=1e-3)


def test_the_top_storey_ends_at_the_walls_median_top_not_the_highest_or_an_annexs():
    """Four walls of a house reach 6.75-6.77 m; one noisy mask puts a fifth's top at 6.84 m (sky read
    as wall); an annex's walls stop at 3.0 m, under the top floor (3.2 m)."""
    from image2bim.layout import walls_top

    tops = [6.752, 6.758, 6.763, 6.769, 6.84]
    house = [wall(f"w{i}", (0, i), (10, i), (0, -1), height=t) for i, t in enumerate(tops)]
    annex = [wall(f"a{i}", (20, i), (26, i), (0, -1), height=3.0) for i in range(3)]
    assert walls_top(house + annex, 3.2) == pytest.approx(6.763)
    windows = [{"id": f"win{k}{j}", "host_wall_id": "w0", "center": [2.0 + 3 * j, 0.0, 1.6 + 3.2 * k],
                "width": 1.0, "height": 1.2} for k in range(2) for j in range(5)]
    levels = storeys(house + annex, windows, LayoutOptions())
    assert [lv["elevation"] for lv in levels] == pytest.approx([0.0, 3.2])
    assert levels[-1]["height"] == pytest.approx(6.763 - 3.2)
    # Longer walls weigh more: a short wall's top does not outvote the long ones.
    long_low = [wall("l0", (0, 0), (30, 0), (0, -1), height=6.75), wall("s0", (0, 1), (1, 1), (0, -1), height=6.9),
                wall("s1", (0, 2), (1, 2), (0, -1), height=6.9)]
    assert walls_top(long_low, 3.2) == pytest.approx(6.75)
