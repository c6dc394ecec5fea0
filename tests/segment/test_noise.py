"""degrade_masks: what a noise level does to a true label mask."""

import numpy as np
import pytest

from image2bim.labels import BACKGROUND, DOOR, FLOOR, WALL, WINDOW
from image2bim.segment.noise import add_false_blobs, degrade_masks, jitter_boundaries, miss_openings, opening_instances


def facade(h=240, w=320, windows=6):
    """Wall over rows 20..220 with a row of windows, one door and a floor strip at the bottom."""
    m = np.zeros((h, w), np.uint8)
    m[20:220] = WALL
    for i in range(windows):
        x = 15 + i * 50
        m[50:90, x:x + 30] = WINDOW
    m[140:220, 140:180] = DOOR
    m[225:] = FLOOR
    return m


def test_level_zero_is_the_identity_and_the_input_is_never_changed():
    m = facade()
    before = m.copy()
    assert np.array_equal(degrade_masks(m, 0.0, np.random.default_rng(0)), m)
    out = degrade_masks(m, 0.3, np.random.default_rng(0))
    assert np.array_equal(m, before) and out.dtype == np.uint8 and out.shape == m.shape
    assert np.array_equal(out, degrade_masks(m, 0.3, np.random.default_rng(0)))  # same rng, same result
    with pytest.raises(ValueError, match="0..1"):
        degrade_masks(m, 1.5, np.random.default_rng(0))


def test_missed_openings_become_wall_at_the_given_share():
    m = facade()
    assert len(list(opening_instances(m))) == 7
    assert np.array_equal(miss_openings(m, 0.0, np.random.default_rng(0)), m)
    gone = miss_openings(m, 1.0, np.random.default_rng(0))
    assert not np.isin(gone, (WINDOW, DOOR)).any() and (gone[50:90, 15:45] == WALL).all()
    rng = np.random.default_rng(1)
    kept = [len(list(opening_instances(miss_openings(m, 0.3, rng)))) for _ in range(200)]
    assert np.mean(kept) == pytest.approx(7 * 0.7, abs=0.3)


def test_boundaries_move_by_at_most_the_radius_and_only_between_neighbouring_classes():
    m = facade()
    rng = np.random.default_rng(3)
    for _ in range(20):
        out = jitter_boundaries(m, 3, rng)
        changed = out != m
        assert (out[m == FLOOR] == FLOOR).all()
        # an opening only trades pixels with wall, and the wall outline only with background
        assert set(zip(m[changed].tolist(), out[changed].tolist())) <= {
            (WALL, WINDOW), (WALL, DOOR), (WINDOW, WALL), (DOOR, WALL), (BACKGROUND, WALL), (WALL, BACKGROUND)}
        ys, xs = np.nonzero(out == WINDOW)
        first = (ys < 100) & (xs < 48)
        assert 50 - 3 <= ys[first].min() and ys[first].max() < 90 + 3
        assert 15 - 3 <= xs[first].min() and xs[first].max() < 45 + 3
    assert np.array_equal(jitter_boundaries(m, 0, rng), m)


def test_false_blobs_are_openings_painted_on_wall_only():
    m = facade()
    out = add_false_blobs(m, 5, np.random.default_rng(0))
    changed = out != m
    assert changed.any() and (m[changed] == WALL).all() and np.isin(out[changed], (WINDOW, DOOR)).all()
    assert np.array_equal(add_false_blobs(m, 0, np.random.default_rng(0)), m)


def test_higher_levels_damage_more():
    m = facade()
    damage = {level: np.mean([(degrade_masks(m, level, np.random.default_rng(s)) != m).mean() for s in range(30)])
              for level in (0.1, 0.2, 0.3)}
    assert 0 < damage[0.1] < damage[0.2] < damage[0.3] < 0.2


def test_degrade_mask_folder_is_repeatable_per_frame(tmp_path):
    import cv2

    from image2bim.errors import InputError
    from image2bim.segment.noise import degrade_mask_folder

    src = tmp_path / "masks"
    src.mkdir()
    for i in range(3):
        cv2.imwrite(str(src / f"f{i}.png"), facade(120, 160, windows=3))
    assert degrade_mask_folder(src, tmp_path / "a", 0.3, seed=5) == 3
    degrade_mask_folder(src, tmp_path / "b", 0.3, seed=5)
    a = [cv2.imread(str(tmp_path / "a" / f"f{i}.png"), cv2.IMREAD_UNCHANGED) for i in range(3)]
    b = [cv2.imread(str(tmp_path / "b" / f"f{i}.png"), cv2.IMREAD_UNCHANGED) for i in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b)) and not np.array_equal(a[0], a[1])
    degrade_mask_folder(src, tmp_path / "zero", 0.0)
    assert np.array_equal(cv2.imread(str(tmp_path / "zero" / "f0.png"), cv2.IMREAD_UNCHANGED), facade(120, 160, 3))
    with pytest.raises(InputError, match="no label masks"):
        degrade_mask_folder(tmp_path / "a_missing", tmp_path / "c", 0.1)
