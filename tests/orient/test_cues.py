"""Scale cues fused in log scale by inverse variance; one that disagrees is dropped and named."""

import math

import pytest

from image2bim.orient.cues import ScaleCue, chi2_quantile, fuse


def test_agreeing_cues_combine_by_inverse_variance():
    a, b = ScaleCue("door_height", 0.281, 0.004), ScaleCue("ceiling_height", 0.2815, 0.002)
    f = fuse([a, b])
    w = (1 / 0.004 ** 2, 1 / 0.002 ** 2)
    mean = math.exp((w[0] * math.log(0.281) + w[1] * math.log(0.2815)) / sum(w))
    assert f.factor == pytest.approx(mean, rel=1e-12)
    assert f.relative_uncertainty == pytest.approx(math.sqrt(1 / sum(w)), rel=1e-12)
    assert f.method == "fused" and all(c.used for c in f.cues) and f.messages == ()


def test_a_cue_that_disagrees_beyond_its_error_is_dropped_and_named():
    door, ceiling = ScaleCue("door_height", 0.2810, 0.004), ScaleCue("ceiling_height", 0.2762, 0.002)
    f = fuse([door, ceiling])
    assert f.method == "ceiling_height" and f.factor == pytest.approx(0.2762)
    assert [c.used for c in f.cues] == [False, True]
    assert f.cues[0].note.startswith("disagrees with ceiling_height")
    # The less precise of two is the one the normalised residuals single out.
    assert f.messages == ("door height 0.281 m/unit +-0.4 %, ceiling height 0.2762 m/unit +-0.2 %: 1.7 % apart, "
                          "door height dropped",)


def test_of_three_cues_the_odd_one_goes_and_the_two_that_agree_stay():
    cues = [ScaleCue("door_height", 0.300, 0.003), ScaleCue("marker", 0.3006, 0.002),
            ScaleCue("gps", 0.310, 0.004)]
    f = fuse(cues)
    assert [c.used for c in f.cues] == [True, True, False] and len(f.messages) == 1
    assert f.factor == pytest.approx(0.3004, abs=3e-4)


def test_cues_that_scatter_more_than_they_claim_widen_the_fused_error():
    """Within the test's tolerance but apart by about 2 sigma: the Birge ratio widens the error."""
    cues = [ScaleCue("door_height", 1.000, 0.01), ScaleCue("ceiling_height", 1.024, 0.01)]
    f = fuse(cues, alpha=0.01)
    assert all(c.used for c in f.cues) and f.birge_ratio > 1.5
    assert f.relative_uncertainty == pytest.approx(0.01 / math.sqrt(2) * f.birge_ratio, rel=1e-9)


def test_a_given_scale_is_exact_and_the_error_never_drops_below_the_floor():
    f = fuse([ScaleCue("door_height", 0.5, 0.003), ScaleCue("given", 0.49, 0.0)])
    assert (f.factor, f.relative_uncertainty, f.method) == (0.49, 0.0, "given")
    assert [c.used for c in f.cues] == [False, True]
    many = fuse([ScaleCue("metric_poses", 1.0, 0.0002), ScaleCue("marker", 1.0, 0.0003)])
    assert many.relative_uncertainty == 0.001  # OrientOptions.min_scale_uncertainty
    # each cue's own error is floored too, before the weights: two equal floors weigh alike
    assert [c.relative_uncertainty for c in many.cues] == [0.001, 0.001]
    mixed = fuse([ScaleCue("metric_poses", 1.0, 0.0007), ScaleCue("marker", 1.004, 0.003)])
    assert mixed.cues[0].relative_uncertainty == 0.001 and mixed.cues[1].relative_uncertainty == 0.003


def test_a_cue_round_trips_through_json():
    cue = ScaleCue("marker", 0.3, 0.002, {"markers": [{"id": 3}]}, False, "disagrees")
    assert ScaleCue.from_dict(cue.to_dict()) == cue


def test_the_chi_square_quantile_is_scipys_to_the_bit():
    from scipy.stats import chi2  # the reference; the engine does not import scipy.stats

    for p in (0.5, 0.9, 0.95, 0.99, 0.999, 0.9973002039367398, 1.0 - 1e-6):
        for dof in (1, 2, 3, 4, 7, 12, 30):
            assert chi2_quantile(p, dof) == chi2.ppf(p, dof)
    assert chi2_quantile(0.99, 1) == pytest.approx(6.6349, abs=1e-4)
