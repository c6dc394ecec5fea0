"""Grouping the lifted rectangles: how many others agree with each one."""

import numpy as np

from image2bim.openings.grouping import agreement


def _brute_force(boxes: np.ndarray, min_iou: float) -> np.ndarray:
    out = []
    for a in boxes:
        n = 0
        for b in boxes:
            iu = max(min(a[1], b[1]) - max(a[0], b[0]), 0.0)
            iz = max(min(a[3], b[3]) - max(a[2], b[2]), 0.0)
            union = (max(a[1] - a[0], 0.0) * max(a[3] - a[2], 0.0) + max(b[1] - b[0], 0.0) * max(b[3] - b[2], 0.0)
                     - iu * iz)
            n += bool(union > 0 and iu * iz / union >= min_iou)
        out.append(n - 1)
    return np.array(out)


def test_agreement_counts_every_other_box_of_enough_overlap_however_the_boxes_are_chunked():
    """Rectangles spread along a 30 m wall, some of them copies of one another and some unmeasured
    (NaN): each one's count of the others that overlap it with IoU >= 0.5 is the pairwise count,
    whether the boxes go in chunks of 7 or all at once, and at IoU 0 every box counts every other."""
    rng = np.random.default_rng(2)
    c, w = rng.uniform(0, 30, 160), rng.uniform(0.05, 2.0, 160)
    z, h = rng.uniform(0, 10, 160), rng.uniform(0.05, 2.0, 160)
    boxes = np.column_stack([c - w / 2, c + w / 2, z - h / 2, z + h / 2])
    boxes[10:20] = boxes[0] + rng.normal(0, 0.02, (10, 4))
    boxes[[5, 50]] = np.nan
    expected = _brute_force(boxes, 0.5)
    assert expected[0] >= 8 and expected[5] == -1  # the copies agree; an unmeasured box matches nothing
    assert np.array_equal(agreement(boxes, 0.5, chunk=7), expected)
    assert np.array_equal(agreement(boxes, 0.5, chunk=1000), expected)
    assert np.array_equal(agreement(boxes[~np.isnan(boxes[:, 0])], 0.0), np.full(158, 157))
