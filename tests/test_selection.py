"""Selection and Goldberg scaling: the properties users rely on, for any fitness."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from evobots.algorithms import linear_scaling, ranks, roulette_weights, select

METHODS = ["roulette", "tournament", "truncation", "rank"]


@pytest.mark.parametrize("c", [1.2, 1.5, 2.0, 3.0])
def test_linear_scaling_keeps_mean_and_maps_max_to_c_mean(c, rng):
    # Most individuals mediocre, a few good ones: the normal (non-fallback) case applies.
    f = np.concatenate([rng.uniform(10, 12, size=200), rng.uniform(15, 20, size=5)])
    g = linear_scaling(f, c)
    assert g.mean() == pytest.approx(f.mean())
    assert g.max() == pytest.approx(c * f.mean())
    assert g.min() >= 0
    # Order is preserved (a > 0).
    assert np.array_equal(np.argsort(g, kind="stable"), np.argsort(f, kind="stable"))


def test_linear_scaling_fallback_maps_min_to_zero(rng):
    # One very bad individual: max -> 2·mean would make the min negative.
    f = np.concatenate([rng.uniform(90, 100, size=50), [1.0]])
    g = linear_scaling(f, 2.0)
    assert g.mean() == pytest.approx(f.mean())
    assert g.min() == pytest.approx(0.0, abs=1e-9)
    assert g.max() < 2.0 * f.mean()


def test_linear_scaling_all_equal_and_negative():
    assert np.array_equal(linear_scaling(np.full(5, 3.0)), np.full(5, 3.0))
    g = linear_scaling(np.array([-10.0, -5.0, -1.0, -1.0]), 2.0)
    assert np.all(np.isfinite(g)) and g.min() >= 0 and g.argmax() in (2, 3)


def test_ranks_average_ties():
    assert ranks(np.array([5.0, 1.0, 5.0, 3.0])).tolist() == [3.5, 1.0, 3.5, 2.0]


fitness_arrays = arrays(
    np.float64,
    st.integers(1, 40),
    elements=st.floats(-1e6, 1e6, allow_nan=False),
)


@settings(max_examples=150, deadline=None)
@given(f=fitness_arrays, method=st.sampled_from(METHODS),
       scaling=st.sampled_from(["none", "linear"]))
def test_every_method_handles_any_finite_fitness(f, method, scaling):
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no divide-by-zero or invalid-value warnings
        idx = select(rng, f, 17, method, tournament_size=3, scaling=scaling, scaling_c=2.0)
    assert idx.shape == (17,) and idx.min() >= 0 and idx.max() < f.size


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("value", [0.0, -4.0, 7.0])
def test_all_equal_fitness_selects_uniformly(method, value, rng):
    f = np.full(10, value)
    idx = select(rng, f, 20000, method, scaling="linear")
    counts = np.bincount(idx, minlength=10)
    if method == "truncation":
        assert np.count_nonzero(counts) == 5  # the top half by a stable order
    else:
        assert counts.min() > 1700 and counts.max() < 2300


@pytest.mark.parametrize("method", METHODS)
def test_better_individuals_are_selected_more(method, rng):
    f = np.arange(20, dtype=float) - 10.0  # includes negatives
    counts = np.bincount(select(rng, f, 40000, method, scaling="linear"), minlength=20)
    top, bottom = counts[15:].sum(), counts[:5].sum()
    assert top > 2 * max(bottom, 1)


def test_roulette_is_fitness_proportional(rng):
    f = np.array([1.0, 2.0, 3.0, 4.0])
    counts = np.bincount(select(rng, f, 100000, "roulette"), minlength=4) / 100000
    assert np.allclose(counts, f / f.sum(), atol=0.01)
    assert np.allclose(roulette_weights(np.zeros(3)), 1 / 3)


def test_tournament_size_one_is_uniform_and_large_is_greedy(rng):
    f = np.arange(10, dtype=float)
    c1 = np.bincount(select(rng, f, 50000, "tournament", tournament_size=1), minlength=10)
    assert c1.min() > 4500
    big = select(rng, f, 1000, "tournament", tournament_size=60)
    assert np.mean(big == 9) > 0.99


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scaling", ["none", "linear"])
def test_non_finite_fitness_ranks_worst_with_every_method(method, scaling, rng):
    f = np.array([np.nan, 1.0, -np.inf, 3.0, np.inf, 2.0, np.nan, 5.0, 4.0, 6.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        idx = select(rng, f, 20000, method, scaling=scaling)
    counts = np.bincount(idx, minlength=f.size)
    worse = np.isnan(f) | np.isneginf(f)
    # NaN and -inf rank below every number (NaN below -inf): never picked more than the
    # individual of fitness 1, and left out by truncation, which keeps the top half. +inf
    # is the best of all: picked most, and by roulette alone (tests/test_nan_fitness.py).
    assert counts[worse].max() <= counts[1] * 1.1 + 50
    if method == "truncation":
        assert counts[worse].sum() == 0
    assert counts[4] >= 0.9 * counts.max()
    if method == "roulette":
        assert counts[4] == counts.sum()
    # All non-finite: every method falls back to something valid.
    idx = select(rng, np.full(5, np.nan), 100, method, scaling=scaling)
    assert idx.min() >= 0 and idx.max() < 5
