"""Robust estimates of one quantity from many noisy measurements of it.

``median`` is ``np.median`` for small finite arrays, without its overheads. ``weighted_median`` is
the lower weighted median (door edges, mask-line offsets, the top storey).
``biweight_location`` is Tukey's biweight M-estimate: a weighted mean in which a measurement's
weight falls smoothly from 1 at the centre to 0 at ``c`` scaled MADs. A median is a rank: when the
measurements spread widely (an imperfect mask grows or shrinks a window by a few pixels in each
view), one measurement more or fewer moves it by half the gap between neighbouring values, about
spread / n, even when that measurement is a gross outlier. A biweight gives a gross outlier no
weight and an extra inlier one share of n, so the estimate moves little either way; and on tight
data it is nearly as efficient as the mean (95 % at the default ``c``).
"""

from __future__ import annotations

import numpy as np

#: Scaled MAD of normal data: 1.4826 x MAD estimates its standard deviation.
MAD_TO_SIGMA = 1.4826
#: Tukey's constant for 95 % efficiency on normal data, in scaled MADs.
BIWEIGHT_C = 4.685


def weighted_median(values, weights) -> float:
    """The lower weighted median of the 1-D ``values``: the smallest value at which the cumulative
    weight, in value order, reaches half the total (one of the values, never between two). ``values``
    must not be empty; with weights that sum to 0 it is the smallest value. With weights that are not
    whole numbers, rounding in the running sum decides an exact even split either way."""
    x = np.asarray(values, dtype=float).ravel()
    w = np.asarray(weights, dtype=float).ravel()
    order = np.argsort(x)
    cum = np.cumsum(w[order])
    return float(x[order][np.searchsorted(cum, 0.5 * cum[-1])])


def median(values, axis: int | None = None):
    """``np.median`` of finite ``values`` (flattened, or along ``axis``) without its generic checks and
    reductions, which cost 20-30 us a call: a facade's openings stage takes some 40,000 medians of a
    few hundred values each. The same floats: the middle value, or the middle two's sum halved, as
    ``np.median`` computes it. NaN is not looked for (np.median would return NaN); not for empty input."""
    x = np.asarray(values, dtype=float)
    if axis is None:
        x, axis = x.ravel(), 0
    x = np.sort(x, axis=axis)
    m = x.shape[axis] // 2
    if x.shape[axis] % 2:
        return np.take(x, m, axis=axis)
    return (np.take(x, m - 1, axis=axis) + np.take(x, m, axis=axis)) / 2.0


def biweight_location(values, c: float = BIWEIGHT_C, iterations: int = 20, weights=None) -> float:
    """Tukey's biweight location of the 1-D ``values``, started at their median, the scale held at
    their scaled MAD; the median itself when fewer than 3 values or a MAD of 0 (most values equal).
    ``weights``: each value's own weight besides the biweight's (e.g. 1 / its variance)."""
    x = np.asarray(values, dtype=float).ravel()
    own = np.ones(len(x)) if weights is None else np.asarray(weights, dtype=float).ravel()
    m = float(np.median(x))
    if len(x) < 3:
        return m
    scale = MAD_TO_SIGMA * float(np.median(np.abs(x - m)))
    if scale <= 0.0:
        return m
    for _ in range(iterations):
        u = (x - m) / (c * scale)
        w = own * np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
        if w.sum() <= 0.0:
            return m
        new = float(w @ x / w.sum())
        if abs(new - m) <= 1e-9 * scale:
            return new
        m = new
    return m
