"""One quantity from many noisy measurements: Tukey's biweight location."""

import numpy as np
import pytest

from image2bim.geometry.robust import biweight_location, median


def test_biweight_is_the_mean_of_tight_data_and_ignores_a_gross_outlier():
    x = np.random.default_rng(0).normal(6.2, 0.01, 40)
    assert biweight_location(x) == pytest.approx(x.mean(), abs=0.001)
    assert biweight_location(np.r_[x, 9.0]) == pytest.approx(biweight_location(x), abs=1e-4)


def test_one_measurement_more_moves_the_biweight_less_than_the_median_of_widely_spread_data():
    """Edges of an imperfect mask spread over +-0.3 m in 35 views. A 36th view that is a blob far out
    moves the median by about half the gap between two views' edges and the biweight a tenth of that; a
    36th ordinary view moves the biweight by its share, less than the median."""
    rng = np.random.default_rng(1)
    moved = {"median, blob": [], "biweight, blob": [], "median, view": [], "biweight, view": []}
    for _ in range(200):
        x = rng.normal(6.2, 0.15, 35)
        for what, extra in (("blob", 8.9), ("view", rng.normal(6.2, 0.15))):
            y = np.r_[x, extra]
            moved[f"median, {what}"].append(abs(np.median(y) - np.median(x)))
            moved[f"biweight, {what}"].append(abs(biweight_location(y) - biweight_location(x)))
    mean = {k: float(np.mean(v)) for k, v in moved.items()}
    assert mean["median, blob"] > 0.003 and mean["biweight, blob"] < 0.15 * mean["median, blob"]
    assert mean["biweight, view"] < 0.8 * mean["median, view"]


def test_too_few_or_equal_values_give_the_median():
    assert biweight_location([1.0, 3.0]) == 2.0
    assert biweight_location([2.0, 2.0, 2.0, 5.0]) == 2.0


def test_weights_make_a_coarse_measurement_count_less():
    """Three fine measurements around 1.0 and a coarse one at 1.12 (a sixteenth of the weight)."""
    x = [0.96, 1.0, 1.04, 1.12]
    even, weighted = biweight_location(x), biweight_location(x, weights=[1, 1, 1, 1 / 16])
    assert even > 1.02 and weighted == pytest.approx(1.0, abs=0.005)


def test_the_weighted_median_is_the_value_where_half_the_weight_is_reached():
    from image2bim.geometry.robust import weighted_median

    assert weighted_median([3.0, 1.0, 2.0], [1.0, 1.0, 1.0]) == 2.0
    assert weighted_median([1.0, 2.0, 10.0], [1.0, 1.0, 5.0]) == 10.0  # the heavy value wins
    assert weighted_median([1.0, 2.0], [1.0, 1.0]) == 1.0  # the lower one at an even split, never between


def test_the_quick_median_gives_numpys_floats_flat_and_along_an_axis():
    rng = np.random.default_rng(4)
    for n in (1, 2, 3, 10, 11, 300, 301):
        x, xy = rng.normal(size=n), rng.normal(size=(n, 2))
        assert median(x) == np.median(x) and isinstance(median(x), np.float64)
        assert np.array_equal(median(xy, axis=0), np.median(xy, axis=0))
        assert np.array_equal(median(xy.T, axis=1), np.median(xy.T, axis=1))
    assert median([[4.0, 1.0], [3.0, 2.0]]) == 2.5  # flattened, as np.median does
