"""Voxel down-sampling as a cloud is read (``ingest/voxels.py``): chunks merge into one table."""

import numpy as np

from image2bim.ingest.voxels import VoxelGrid


def test_chunks_that_bring_new_voxels_between_old_ones_give_the_one_pass_table():
    rng = np.random.default_rng(5)
    # Interleaved chunks: each chunk fills other voxels, so most voxels of a chunk are new and land
    # between the table's (the merge inserts them in key order), and some are shared.
    pts = rng.uniform(0, 3, (120_000, 3))
    order = np.argsort(np.floor(pts[:, 0] / 0.05) % 7, kind="stable")
    pts = pts[order]
    labels = rng.integers(0, 6, len(pts))
    conf = rng.uniform(0.2, 1.0, len(pts)).astype(np.float32)
    cols = rng.integers(0, 256, (len(pts), 3)).astype(np.uint8)
    one, many = VoxelGrid(0.05, True), VoxelGrid(0.05, True)
    one.add(pts, cols, labels, conf)
    for s in range(0, len(pts), 17_000):
        many.add(pts[s:s + 17_000], cols[s:s + 17_000], labels[s:s + 17_000], conf[s:s + 17_000])
    assert np.all(np.diff(many.table.keys) > 0)  # sorted and unique
    assert np.array_equal(one.table.keys, many.table.keys) and len(many) > 80_000
    for a, b in zip(one.result(), many.result()):  # the sums differ only in their rounding order
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)
    assert np.array_equal(one.result()[2], many.result()[2])  # the same label wins every voxel


def test_each_voxel_keeps_the_mean_intensity_of_its_points_and_a_chunk_without_any_drops_it():
    pts = np.array([[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.51, 0.01, 0.01]])
    grid = VoxelGrid(0.1, False)
    grid.add(pts[:2], intensity=np.array([100.0, 300.0]))
    grid.add(pts[2:], intensity=np.array([1000.0]))
    np.testing.assert_allclose(grid.mean_intensity(), [200.0, 1000.0])
    grid.add(pts[:1] + 1.0)  # an E57 scan without the field: a mean over some points only would mislead
    assert grid.mean_intensity() is None and len(grid) == 3


def test_intensities_in_any_units_become_the_same_grey_levels():
    from image2bim.ingest.voxels import grey_from_intensity

    rng = np.random.default_rng(2)
    raw = rng.uniform(0.0, 1.0, 1000)
    grey = grey_from_intensity(raw)
    assert grey.shape == (1000, 3) and grey.dtype == np.uint8 and np.all(grey[:, 0] == grey[:, 2])
    assert grey.min() == 0 and grey.max() == 255  # stretched between the 1st and 99th percentile
    for scaled in (raw * 65535.0, raw * 2047.0 - 2048.0):  # 16-bit LAS, signed scanner units
        assert np.abs(grey_from_intensity(scaled).astype(int) - grey).max() <= 1


def test_coarsening_a_chunk_at_a_time_gives_the_one_pass_voxels():
    from image2bim.ingest.voxels import coarsen

    rng = np.random.default_rng(8)
    fine = VoxelGrid(0.02, True)
    pts = rng.uniform(0, 2, (60_000, 3))
    pts[pts[:, 0] > 1.5, 2] -= 1.3  # the lowest points come last: the first chunk alone has another origin
    fine.add(pts, rng.integers(0, 256, (len(pts), 3)).astype(np.uint8), rng.integers(0, 6, len(pts)),
             rng.uniform(0.3, 1.0, len(pts)))
    args = fine.result()
    once = coarsen(*args, size=0.07, labelled=True, chunk=10**9)
    chunked = coarsen(*args, size=0.07, labelled=True, chunk=7_000)
    assert len(once[0]) == len(chunked[0]) < len(args[0]) // 2
    for a, b in zip(once, chunked):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)
