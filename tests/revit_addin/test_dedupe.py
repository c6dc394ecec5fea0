# -*- coding: utf-8 -*-
"""Duplicate-wall removal: the paper's rule (0.1 m endpoints, 5 degrees), the keep rules, chains,
and the grid's work counted (not timed)."""
from __future__ import division, print_function, unicode_literals

import math
import random

import pytest

from image2bim_revit import dedupe


def wall(wall_id, start, end, confidence=0.5):
    return {"id": wall_id, "start": list(start), "end": list(end), "normal": [0.0, 1.0],
            "base_z": 0.0, "height": 2.5, "confidence": confidence}


def ids(walls):
    return [w["id"] for w in walls]


def test_endpoints_within_tolerance_are_a_duplicate_and_the_longer_wall_is_kept():
    a = wall("a", (0, 0), (4, 0))
    b = wall("b", (0.05, 0.03), (4.09, 0.0))  # 4.04 m long
    result = dedupe.remove_duplicate_walls([a, b])
    assert ids(result["kept"]) == ["b"]
    removed = result["removed"][0]
    assert removed["id"] == "a" and removed["replaced_by"] == "b"
    assert removed["reversed"] is False
    assert abs(removed["start_distance_m"] - math.hypot(0.05, 0.03)) < 1e-12
    assert abs(removed["end_distance_m"] - 0.09) < 1e-12
    assert "duplicate of b" in removed["reason"] and "(longer)" in removed["reason"]
    assert result["replaced_by"] == {"a": "b"}


def test_start_and_end_swapped_is_the_same_wall():
    result = dedupe.remove_duplicate_walls([wall("a", (0, 0), (3, 0)), wall("b", (3.02, 0.01), (0.01, 0.0))])
    assert ids(result["kept"]) == ["b"]  # 3.01 m against 3.0 m
    assert result["removed"][0]["reversed"] is True
    assert "start and end swapped" in result["removed"][0]["reason"]


def test_an_endpoint_just_beyond_tolerance_is_not_a_duplicate():
    result = dedupe.remove_duplicate_walls([wall("a", (0, 0), (4, 0)), wall("b", (0, 0), (4.1001, 0))])
    assert ids(result["kept"]) == ["a", "b"]
    assert result["removed"] == []
    result = dedupe.remove_duplicate_walls([wall("a", (0, 0), (4, 0)), wall("b", (0, 0), (4.0999, 0))])
    assert ids(result["kept"]) == ["b"]


def test_direction_beyond_5_degrees_is_not_a_duplicate():
    # A 0.5 m stub: its end 0.06 m off the line is ~6.8 degrees, endpoints still within 0.1 m.
    a = wall("a", (0, 0), (0.5, 0))
    b = wall("b", (0, 0), (0.5, 0.06))
    assert dedupe.remove_duplicate_walls([a, b])["removed"] == []
    c = wall("c", (0, 0), (0.5, 0.04))  # ~4.6 degrees
    assert ids(dedupe.remove_duplicate_walls([a, c])["kept"]) == ["c"]
    assert dedupe.remove_duplicate_walls([a, c], angle_deg=4.0)["removed"] == []


def test_keep_rules_and_ties():
    long_unsure = wall("long", (0, 0), (4.05, 0), confidence=0.3)
    short_sure = wall("sure", (0, 0), (4.0, 0), confidence=0.9)
    assert ids(dedupe.remove_duplicate_walls([long_unsure, short_sure])["kept"]) == ["long"]
    result = dedupe.remove_duplicate_walls([long_unsure, short_sure], keep="confidence")
    assert ids(result["kept"]) == ["sure"] and "(more confident)" in result["removed"][0]["reason"]
    # Same length: confidence breaks the tie; same everything: the first in the file stays.
    x = wall("x", (0, 0), (4, 0), confidence=0.4)
    y = wall("y", (4, 0), (0, 0), confidence=0.6)
    result = dedupe.remove_duplicate_walls([x, y])
    assert ids(result["kept"]) == ["y"] and "as long, more confident" in result["removed"][0]["reason"]
    z = wall("z", (4, 0), (0, 0), confidence=0.4)
    assert ids(dedupe.remove_duplicate_walls([x, z])["kept"]) == ["x"]
    assert ids(dedupe.remove_duplicate_walls([z, x])["kept"]) == ["z"]


def test_chain_the_best_wall_removes_only_its_own_duplicates():
    # a~b (0.08 m) and b~c (0.08 m) but a and c are 0.16 m apart.
    a = wall("a", (0, 0.00), (5.00, 0.00))
    b = wall("b", (0, 0.08), (5.01, 0.08))
    c = wall("c", (0, 0.16), (5.00, 0.16))
    result = dedupe.remove_duplicate_walls([a, b, c])  # b is longest: it removes both
    assert ids(result["kept"]) == ["b"]
    assert result["replaced_by"] == {"a": "b", "c": "b"}
    a_long = wall("a", (0, 0.00), (5.02, 0.00))
    result = dedupe.remove_duplicate_walls([a_long, b, c])  # a is longest: b goes, c stays
    assert ids(result["kept"]) == ["a", "c"]
    assert result["replaced_by"] == {"b": "a"}


def _brute_force(walls, tolerance_m=0.1, angle_deg=5.0):
    """The same greedy rule over all pairs: the reference the grid must agree with."""
    order = sorted(enumerate(walls), key=lambda item: (-dedupe.wall_length(item[1]), -item[1]["confidence"], item[0]))
    decided, replaced = set(), {}
    for i, w in order:
        if i in decided:
            continue
        decided.add(i)
        for j, other in enumerate(walls):
            if j not in decided and dedupe.match(w, other, tolerance_m, angle_deg):
                decided.add(j)
                replaced[other["id"]] = w["id"]
    return replaced


def test_grid_agrees_with_all_pairs_on_noisy_clusters():
    rng = random.Random(7)
    walls = []
    for k in range(60):
        x0, y0 = rng.uniform(-20, 20), rng.uniform(-20, 20)
        angle = rng.uniform(0, 2 * math.pi)
        length = rng.uniform(0.3, 6)
        x1, y1 = x0 + length * math.cos(angle), y0 + length * math.sin(angle)
        for copy in range(rng.randint(1, 4)):
            jitter = [rng.gauss(0, 0.04) for _ in range(4)]
            start, end = (x0 + jitter[0], y0 + jitter[1]), (x1 + jitter[2], y1 + jitter[3])
            if rng.random() < 0.5:
                start, end = end, start
            walls.append(wall("w%d_%d" % (k, copy), start, end, confidence=rng.random()))
    result = dedupe.remove_duplicate_walls(walls)
    assert result["replaced_by"] == _brute_force(walls)
    assert len(result["removed"]) > 30  # the clusters really had duplicates
    kept_ids = set(ids(result["kept"]))
    for removed in result["removed"]:
        assert removed["replaced_by"] in kept_ids  # one step, never a chain


def grid_of_walls(n_side, spacing_m=2.0, length_m=1.5):
    walls = []
    for i in range(n_side):
        for j in range(n_side):
            x, y = i * spacing_m, j * spacing_m
            walls.append(wall("w%d_%d" % (i, j), (x, y), (x + length_m, y)))
    return walls


def test_10000_walls_take_a_linear_number_of_comparisons():
    walls = grid_of_walls(100)
    # Every 10th wall measured twice, reversed and 3 cm off.
    for k in range(0, len(walls), 10):
        w = walls[k]
        walls.append(wall(w["id"] + "_again", (w["end"][0] + 0.03, w["end"][1]), (w["start"][0], w["start"][1] + 0.03)))
    result = dedupe.remove_duplicate_walls(walls)
    assert len(walls) == 11000
    assert len(result["removed"]) == 1000
    assert len(result["kept"]) == 10000
    # All pairs would be 11000 * 10999 / 2 = 60 million; the grid compares only neighbours.
    assert result["comparisons"] <= 2 * len(walls)


def test_walls_crowded_into_one_spot_still_work():
    walls = [wall("w%d" % k, (0, 0), (1 + k * 0.001, 0)) for k in range(50)]
    result = dedupe.remove_duplicate_walls(walls)
    assert ids(result["kept"]) == ["w49"]
    assert len(result["removed"]) == 49


def test_bad_tolerance_is_refused():
    with pytest.raises(ValueError):
        dedupe.remove_duplicate_walls([], tolerance_m=0)
