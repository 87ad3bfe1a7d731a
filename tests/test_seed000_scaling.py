"""Seed 000's scaling rule ("re-scaled to a fixed maximum difference between max and min
fitness") and the x² example's pairing of the two best, against what the seed says of them
(000_bb4c17d2725c2faa.txt, "Genetic algorithm robot breeding", mechanism 3, and "Genetic
Algorithms")."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from evobots.algorithms import GA
from evobots.algorithms.selection import range_scaling, roulette_weights, select
from evobots.config import build_config
from evobots.errors import UserError
from evobots.genomes import BitSpace, int_to_bits


@pytest.mark.parametrize("d", [0.5, 1.0, 9.0, 250.0])
def test_range_scaling_fixes_the_difference_between_max_and_min(d, rng):
    for f in (rng.uniform(0, 2500, 80), rng.normal(-3e5, 10.0, 7), np.array([0.0, 1e-3])):
        g = range_scaling(f, d)
        assert g.max() - g.min() == pytest.approx(d, rel=1e-12)
        assert g.min() == pytest.approx(1.0) and g.max() == pytest.approx(1.0 + d)


def test_range_scaling_keeps_the_order_and_the_ties(rng):
    f = np.round(rng.uniform(0, 20, 200))  # many ties
    g = range_scaling(f, 9.0)
    i, j = rng.integers(0, f.size, (2, 5000))
    assert np.array_equal(f[i] < f[j], g[i] < g[j])
    assert np.array_equal(f[i] == f[j], g[i] == g[j])


def test_range_scaling_of_an_all_equal_population_is_uniform():
    for f in (np.full(6, 3.0), np.zeros(4), np.full(5, -7e9), np.array([1.0])):
        g = range_scaling(f, 9.0)
        assert np.array_equal(g, np.ones_like(f))
        assert np.allclose(roulette_weights(g), 1.0 / f.size)
    assert range_scaling(np.zeros(0), 9.0).size == 0


def test_the_same_chances_whatever_the_generations_spread(rng):
    """'The selection mechanism is therefor more even throughout the entire run': a wide
    early spread and a tiny late one give the same roulette chances."""
    early = rng.uniform(0, 2500, 50)
    late = 2000.0 + early * 1e-4  # the same shape, 10,000 times narrower, far from 0
    np.testing.assert_allclose(roulette_weights(range_scaling(late, 9.0)),
                               roulette_weights(range_scaling(early, 9.0)), rtol=1e-6)
    # Unscaled, the late population's best and worst are nearly equally likely...
    w = roulette_weights(late)
    assert w.max() / w.min() < 1.001
    # ...scaled, the best is 1 + 9 = 10 times as likely as the worst, early and late.
    for f in (early, late):
        w = roulette_weights(range_scaling(f, 9.0))
        assert w.max() / w.min() == pytest.approx(10.0)


def test_the_worst_string_is_not_extinct_at_once():
    """'strings with a very low value tend to become extinct rather quickly': unscaled, a
    string of fitness 0 has no chance beside one of 2328; scaled, it keeps a tenth of it."""
    f = np.array([0.0, 0.0, 10.0, 2328.0])
    assert roulette_weights(f)[0] == 0.0
    w = roulette_weights(range_scaling(f, 9.0))
    assert w[0] == pytest.approx(w[3] / 10.0) and w[0] > 0


def test_roulette_with_range_scaling_draws_in_proportion(rng):
    f = np.array([0.0, 50.0, 100.0, 100.0, 200.0])
    idx = select(rng, f, 100_000, "roulette", scaling="range", scaling_range=3.0)
    expected = np.array([1.0, 1.75, 2.5, 2.5, 4.0]) / 11.75
    np.testing.assert_allclose(np.bincount(idx, minlength=5) / idx.size, expected, atol=0.006)


@settings(max_examples=150, deadline=None)
@given(f=arrays(np.float64, st.integers(1, 40), elements=st.floats(-1e9, 1e9)),
       d=st.floats(1e-3, 1e6))
def test_range_scaling_of_any_finite_fitness(f, d):
    g = range_scaling(f, d)
    assert np.all(np.isfinite(g))
    assert g.min() == pytest.approx(1.0)
    if np.ptp(f) > 1e-12 * max(1.0, float(np.abs(f).max())):
        assert g.max() - g.min() == pytest.approx(d, rel=1e-9)
    else:
        assert np.all(g == 1.0)
    idx = select(np.random.default_rng(0), f, 17, "roulette", scaling="range",
                 scaling_range=d)
    assert idx.min() >= 0 and idx.max() < f.size


def test_scaling_range_is_a_ga_key():
    cfg, _ = build_config("light-seeker", ["ga.scaling=range", "ga.scaling_range=4"])
    assert (cfg.optimizer.scaling, cfg.optimizer.scaling_range) == ("range", 4.0)
    for bad in ("0", "-1", "inf"):
        with pytest.raises(UserError, match="scaling_range"):
            build_config("light-seeker", [f"ga.scaling_range={bad}"])


def test_best_selection_pairs_the_best_with_the_second_best(rng):
    f = np.array([5.0, 9.0, 1.0, 7.0])
    assert select(rng, f, 2, "best").tolist() == [1, 3]
    assert select(rng, f, 6, "best").tolist() == [1, 3, 0, 2, 1, 3]  # cycles past the end
    # The GA of the seed's x² example: the two best of 200, 86, 72, 214 cross each other.
    cfg, _ = build_config("x-squared-inbreeding")
    parents = int_to_bits([214, 200], 8)
    for seed in range(20):
        ga = GA(BitSpace(8), cfg.optimizer, np.random.default_rng(seed),
                initial=int_to_bits([200, 86, 72, 214], 8))
        ga.ask()
        ga.tell(np.array([200.0, 86, 72, 214]) ** 2)
        kids = ga.ask()  # the two children (the two survivors are not re-scored)
        # One-point crossover conserves genes position by position: the children hold
        # exactly the bits of 214 and 200, never a self-cross's clones or 86's bits.
        assert np.array_equal(np.sort(kids, axis=0), np.sort(parents, axis=0)), seed
