"""The report's statistics against known values: A12, Holm, bootstrap CIs, Mann-Whitney."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from evobots.report import stats


def test_a12_of_separated_identical_and_tied_samples():
    assert stats.vargha_delaney_a([1, 2, 3], [4, 5, 6]) == 0.0
    assert stats.vargha_delaney_a([4, 5, 6], [1, 2, 3]) == 1.0
    assert stats.vargha_delaney_a([1, 2, 3], [1, 2, 3]) == 0.5
    # Pairs of [1, 2] vs [2, 3]: three losses and one tie out of four.
    assert stats.vargha_delaney_a([1, 2], [2, 3]) == 0.125
    assert math.isnan(stats.vargha_delaney_a([], [1.0]))


@pytest.mark.parametrize(("a", "name"), [(0.5, "negligible"), (0.55, "negligible"),
                                         (0.56, "small"), (0.64, "medium"), (0.71, "large"),
                                         (0.25, "large"), (0.3, "medium"), (0.4, "small"),
                                         (1.0, "large")])
def test_a12_magnitudes_use_vargha_delaney_thresholds_both_ways(a, name):
    assert stats.a12_magnitude(a) == name


def test_holm_on_a_textbook_example():
    # Sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1: 0.02, 0.03, 0.06, 0.04 -> monotone
    # 0.02, 0.03, 0.06, 0.06, given back in the input's order.
    adjusted = stats.holm([0.01, 0.04, 0.03, 0.005])
    np.testing.assert_allclose(adjusted, [0.03, 0.06, 0.06, 0.02])
    np.testing.assert_allclose(stats.holm([0.5, 0.4, 0.3]), [0.9, 0.9, 0.9])
    np.testing.assert_allclose(stats.holm([0.6, 0.5]), [1.0, 1.0])
    assert stats.holm([0.2]).tolist() == [0.2]


def test_bootstrap_ci_contains_the_mean_and_is_reproducible():
    x = np.random.default_rng(3).normal(10.0, 2.0, size=40)
    lo, hi = stats.bootstrap_ci(x, seed=7)
    assert lo < x.mean() < hi
    assert stats.bootstrap_ci(x, seed=7) == (lo, hi)
    assert stats.bootstrap_ci(x, seed=8) != (lo, hi)
    # About the width of the t interval for a normal sample.
    t_lo, t_hi = sps.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=sps.sem(x))
    assert (hi - lo) == pytest.approx(t_hi - t_lo, rel=0.15)
    b_lo, b_hi = stats.bootstrap_ci(x, seed=7, method="BCa")
    assert b_lo < x.mean() < b_hi


def test_bootstrap_ci_of_one_value_or_equal_values_is_the_value():
    assert stats.bootstrap_ci([4.5]) == (4.5, 4.5)
    assert stats.bootstrap_ci([2.0, 2.0, 2.0], method="BCa") == (2.0, 2.0)
    assert all(math.isnan(v) for v in stats.bootstrap_ci([math.nan]))


def test_mann_whitney_holm_matches_scipy_and_corrects_for_every_pair():
    samples = {"a": [1.0, 2, 3, 4, 5, 6], "b": [7.0, 8, 9, 10, 11, 12],
               "c": [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]}
    out = stats.mann_whitney_holm(samples)
    assert [(c.a, c.b) for c in out] == [("a", "b"), ("a", "c"), ("b", "c")]
    raw = [sps.mannwhitneyu(samples[x], samples[y], alternative="two-sided").pvalue
           for x, y in (("a", "b"), ("a", "c"), ("b", "c"))]
    np.testing.assert_allclose([c.p for c in out], raw)
    np.testing.assert_allclose([c.p_holm for c in out], stats.holm(raw))
    ab = out[0]
    assert ab.a12 == 0.0 and ab.magnitude == "large" and ab.p_holm < 0.05
    assert out[1].magnitude in ("negligible", "small") and out[1].p_holm > 0.05


def test_mann_whitney_of_equal_constant_samples_is_no_difference():
    (c,) = stats.mann_whitney_holm({"x": [1.0, 1.0], "y": [1.0, 1.0]})
    assert (c.p, c.p_holm, c.a12, c.magnitude) == (1.0, 1.0, 0.5, "negligible")


def test_a_pair_without_values_is_no_test_and_not_corrected_for():
    a = [1.0, 2, 3, 4, 5]
    b = [6.0, 7, 8, 9, 10]
    ab, a_none, b_none = stats.mann_whitney_holm({"a": a, "b": b, "none": []})
    assert math.isnan(a_none.p) and math.isnan(a_none.p_holm) and math.isnan(b_none.p_holm)
    assert ab.p_holm == ab.p == sps.mannwhitneyu(a, b).pvalue


def test_curves_are_padded_with_their_last_best_and_banded_by_t():
    runs = stats.pad_curves([[1.0, 3.0, 2.0], [2.0]])
    np.testing.assert_array_equal(runs, [[1.0, 3.0, 3.0], [2.0, 2.0, 2.0]])
    mean, lo, hi = stats.mean_band(runs)
    np.testing.assert_allclose(mean, [1.5, 2.5, 2.5])
    t_lo, t_hi = sps.t.interval(0.95, 1, loc=1.5, scale=sps.sem([1.0, 2.0]))
    assert (lo[0], hi[0]) == pytest.approx((t_lo, t_hi))
    one = stats.mean_band(runs[:1])
    assert all(np.array_equal(v, [1.0, 3.0, 3.0]) for v in one)


def test_the_t_interval_of_values_is_the_textbook_one_and_the_bands_per_column():
    from scipy.stats import t

    values = np.array([1.0, 2.0, 4.0, 8.0])
    mean, lo, hi = stats.t_interval(values)
    half = t.ppf(0.975, 3) * values.std(ddof=1) / 2.0
    assert (float(mean), float(lo), float(hi)) == (3.75, 3.75 - half, 3.75 + half)
    # Curves (runs, generations): the same interval for each generation's column.
    band = stats.mean_band(np.stack([values, 2 * values], axis=1))
    assert [float(x[0]) for x in band] == [float(mean), float(lo), float(hi)]
    assert np.allclose([x[1] for x in band], [2 * mean, 2 * lo, 2 * hi])
    assert [float(x) for x in stats.t_interval(values[:1])] == [1.0, 1.0, 1.0]
