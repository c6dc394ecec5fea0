"""Vertical planes found the same way every time: seeded RANSAC, robust refits, consensus of runs."""

import math

import numpy as np
import pytest

from image2bim.geometry.planes import (PlaneSearch, consensus_planes, face_thickness, local_planes, ransac_plane,
                                       refine_line, sequential_planes)

SEARCH = PlaneSearch(ransac_distance=0.3, face_distance=0.05, iterations=1000, max_planes=200, min_points=100,
                     max_normal_z=0.2, neighbours=20, seed=0, runs=5, consensus=0.5, same_angle_deg=2.0,
                     same_offset=0.05)
#: Four walls of a 6 x 4 m room (n, rho with n . xy = rho), 2.6 m high, and a short wall (a pier).
ROOM = [((0.0, 1.0), 0.0, (0.0, 6.0)), ((1.0, 0.0), 6.0, (0.0, 4.0)), ((0.0, 1.0), 4.0, (0.0, 6.0)),
        ((1.0, 0.0), 0.0, (0.0, 4.0))]


def wall_points(rng, walls, density=60.0, noise=0.01, height=2.6):
    """Points on vertical faces (n, rho, (u0, u1) along the face), metres, with Gaussian noise."""
    out = []
    for n, rho, (u0, u1) in walls:
        n = np.asarray(n, float)
        u = np.array([n[1], -n[0]])
        count = int(density * (u1 - u0) * height)
        s = rng.uniform(u0, u1, count)
        z = rng.uniform(0.0, height, count)
        xy = n * rho + s[:, None] * u + rng.normal(0.0, noise, count)[:, None] * n
        out.append(np.column_stack([xy, z]))
    return np.concatenate(out)


def lines(planes):
    """(angle of the normal modulo 180 degrees, offset) of each plane, sorted."""
    out = []
    for p in planes:
        angle, rho = math.degrees(math.atan2(p.n[1], p.n[0])), p.rho
        if not -45.0 <= angle < 135.0:
            angle, rho = angle + 180.0 if angle < -45.0 else angle - 180.0, -rho
        out.append((angle, rho))
    return sorted(out, key=lambda line: (round(line[0] / 10.0), line[1]))


def test_ransac_plane_finds_the_plane_and_repeats_with_its_seed():
    rng = np.random.default_rng(1)
    pts = np.concatenate([wall_points(rng, [((0.0, 1.0), 2.0, (0.0, 5.0))]), rng.uniform(-3, 8, (300, 3))])
    normals, centres = local_planes(pts, 20)
    plane, inliers = ransac_plane(pts, 0.05, 1000, np.random.default_rng(7), normals, centres)
    again = ransac_plane(pts, 0.05, 1000, np.random.default_rng(7), normals, centres)
    assert np.array_equal(plane, again[0]) and np.array_equal(inliers, again[1])
    assert abs(abs(plane[1]) - 1.0) < 1e-3 and abs(-plane[3] / plane[1] - 2.0) < 0.005
    assert inliers[:780].mean() > 0.99


def test_local_planes_computed_when_drawn_are_the_planes_of_all_points_bit_for_bit():
    from image2bim.geometry.planes import LocalPlanes

    rng = np.random.default_rng(4)
    pts = np.concatenate([wall_points(rng, ROOM), rng.uniform(-1, 6, (500, 3))])
    normals, centres = local_planes(pts, 20)
    lazy = LocalPlanes(pts, 20)
    some = rng.integers(0, len(pts), 300)
    n, c = lazy.at(some)
    assert np.array_equal(n, normals[some]) and np.array_equal(c, centres[some])
    assert lazy._known.sum() == len(np.unique(some))  # the others were never computed
    n, c = lazy.at(np.arange(len(pts)))
    assert np.array_equal(n, normals) and np.array_equal(c, centres)


def test_refine_line_reaches_one_line_from_different_starts():
    rng = np.random.default_rng(2)
    xy = wall_points(rng, [((0.0, 1.0), 1.0, (0.0, 4.0))], noise=0.015)[:, :2]
    ends = []
    for angle, offset in ((0.0, 0.0), (1.5, 0.03), (-1.0, -0.025)):
        a = math.radians(90.0 + angle)
        n, rho, _ = refine_line(xy, np.array([math.cos(a), math.sin(a)]), 1.0 + offset, 0.05)
        ends.append((n, rho))
    for n, rho in ends[1:]:
        assert np.allclose(n, ends[0][0], atol=1e-6) and rho == pytest.approx(ends[0][1], abs=1e-6)
    assert ends[0][1] == pytest.approx(1.0, abs=0.003)


def test_every_run_finds_the_four_walls_and_the_same_seed_gives_the_same_bytes():
    rng = np.random.default_rng(3)
    pts = wall_points(rng, ROOM)
    planes, counts = consensus_planes(pts, SEARCH)
    again, _ = consensus_planes(pts, SEARCH)
    assert [(p.n.tobytes(), p.rho, p.indices.tobytes()) for p in planes] == \
           [(p.n.tobytes(), p.rho, p.indices.tobytes()) for p in again]
    assert len(planes) == 4 and all(p.votes == 5 for p in planes)
    assert counts["runs"] == 5 and counts["agreed"] == 4
    for (angle, rho), (true_angle, true_rho) in zip(lines(planes), [(0.0, 0.0), (0.0, 6.0), (90.0, 0.0), (90.0, 4.0)]):
        assert angle == pytest.approx(true_angle, abs=0.2) and rho == pytest.approx(true_rho, abs=0.005)
    # Each point belongs to one plane: the corners are not counted twice.
    claimed = np.concatenate([p.indices for p in planes])
    assert len(claimed) == len(np.unique(claimed))


def test_a_few_points_fewer_and_another_seed_leave_the_planes_within_a_millimetre():
    rng = np.random.default_rng(4)
    pts = wall_points(rng, ROOM)
    base, _ = consensus_planes(pts, SEARCH)
    keep = np.random.default_rng(5).random(len(pts)) > 0.02
    from dataclasses import replace

    other, _ = consensus_planes(pts[keep], replace(SEARCH, seed=11))
    assert len(other) == len(base)
    for (a0, r0), (a1, r1) in zip(lines(base), lines(other)):
        assert abs(a0 - a1) < 0.05 and abs(r0 - r1) < 0.001


def test_a_plane_of_clutter_found_by_one_run_is_not_a_wall():
    """Scattered points (furniture, a tree) hold a plane in some run, a different one in each."""
    rng = np.random.default_rng(6)
    clutter = rng.uniform([2.0, 1.0, 0.0], [3.2, 2.2, 1.5], (4000, 3))
    pts = np.concatenate([wall_points(rng, ROOM), clutter])
    planes, counts = consensus_planes(pts, SEARCH)
    assert counts["distinct"] > counts["agreed"] == 4
    assert len(planes) == 4


def test_a_short_wall_is_found_by_every_run():
    """A 0.8 m pier (4 percent of the points) is a plane of every run, not of some."""
    rng = np.random.default_rng(8)
    pier = ((1.0, 0.0), 3.0, (1.5, 2.3))
    pts = wall_points(rng, ROOM + [pier])
    planes, _ = consensus_planes(pts, SEARCH)
    assert len(planes) == 5 and all(p.votes == 5 for p in planes)


def test_floor_points_labelled_wall_are_set_aside_not_made_walls():
    rng = np.random.default_rng(9)
    floor = np.column_stack([rng.uniform(0, 6, 3000), rng.uniform(0, 4, 3000), rng.normal(0.0, 0.01, 3000)])
    pts = np.concatenate([wall_points(rng, ROOM), floor])
    faces, flat = sequential_planes(pts, SEARCH)
    assert flat[-3000:].mean() > 0.95
    planes, _ = consensus_planes(pts, SEARCH)
    assert len(planes) == 4


@pytest.mark.parametrize("sigma", [0.01, 0.05, 0.1])
def test_face_thickness_measures_the_points_spread_off_their_faces(sigma):
    """The median RMS distance of 20 neighbours to their plane: 0.8 to 1 sigma of the depth noise
    (the local fit absorbs a little of it); a floor's patches do not count."""
    rng = np.random.default_rng(3)
    floor = np.column_stack([rng.uniform(0, 6, 3000), rng.uniform(0, 4, 3000), rng.normal(0.0, 0.3, 3000)])
    pts = np.concatenate([wall_points(rng, ROOM, noise=sigma), floor])
    thickness = face_thickness(pts, 20, 0.2)
    assert 0.75 * sigma < thickness < 1.0 * sigma
    assert face_thickness(pts, 20, 0.2) == thickness
    assert face_thickness(pts[:10], 20, 0.2) == 0.0


def test_a_noisy_cloud_in_a_band_of_its_measured_thickness_gives_one_plane_a_face_and_the_same_for_every_seed():
    """Real photos give SfM points about 10 cm off their face. A 5 cm band cuts each face into parallel
    slabs, and which slabs most runs keep changes with the seed; a band of twice the measured
    thickness finds the room's four walls, the same with either seed."""
    from dataclasses import replace

    pts = wall_points(np.random.default_rng(3), ROOM, noise=0.1)
    thin = [lines(consensus_planes(pts, replace(SEARCH, seed=seed))[0]) for seed in (0, 1)]
    assert all(len(found) > 4 for found in thin) and thin[0] != thin[1]
    band = 2.0 * face_thickness(pts, 20, 0.2)
    assert 0.15 < band < 0.2
    wide = [lines(consensus_planes(pts, replace(SEARCH, face_distance=band, seed=seed))[0]) for seed in (0, 1)]
    assert wide[0] == wide[1] and len(wide[0]) == 4
    for (angle, rho), (true_angle, true_rho) in zip(wide[0], [(0.0, 0.0), (0.0, 6.0), (90.0, 0.0), (90.0, 4.0)]):
        assert angle == pytest.approx(true_angle, abs=1.5) and rho == pytest.approx(true_rho, abs=0.06)
