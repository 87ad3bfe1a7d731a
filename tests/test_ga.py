"""The ask/tell GA: generation gap, elitism, termination, state round trips."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.algorithms import GA, GASettings
from evobots.genomes import BitSpace, IntSpace


def settings(**kw) -> GASettings:
    base = dict(population=40, generations=30, mutation_rate=0.02, elitism=1)
    base.update(kw)
    return GASettings(**base)


def noisy_fitness(pop: np.ndarray) -> np.ndarray:
    """A deterministic but rugged function of the genome."""
    w = np.random.default_rng(7).normal(size=pop.shape[1])
    return np.sin(pop @ w) * 10 - pop.sum(axis=1) * 0.1


@pytest.mark.parametrize("gap", [0.1, 0.25, 0.5, 0.75, 1.0])
@pytest.mark.parametrize("elitism", [0, 1, 3])
def test_generation_gap_keeps_exactly_1_minus_g_parents(gap, elitism):
    n = 40
    ga = GA(BitSpace(30), settings(population=n, generation_gap=gap, elitism=elitism),
            np.random.default_rng(1))
    ga.tell(noisy_fitness(ga.ask()))
    for _ in range(5):
        old = ga.population.copy()
        old_fit = ga.fitness.copy()
        asked = ga.ask()
        keep = max(n - round(gap * n), elitism)
        assert len(asked) == n - keep  # only children are evaluated
        pending = ga._pending["population"]
        # The first `keep` rows are unchanged parents with their old fitness.
        kept = pending[:keep]
        for row in kept:
            assert (old == row).all(axis=1).any()
        # ...and they keep the fitness they had.
        for row, fit in zip(kept, ga._pending["fitness"][:keep], strict=True):
            match = (old == row).all(axis=1)
            assert np.isclose(old_fit[match], fit).any()
        ga.tell(noisy_fitness(asked))
        assert len(ga.population) == n


def test_survivors_are_parents_with_their_fitness():
    ga = GA(BitSpace(30), settings(population=20, generation_gap=0.5, elitism=2),
            np.random.default_rng(3))
    ga.tell(noisy_fitness(ga.ask()))
    prev_pop, prev_fit = ga.population.copy(), ga.fitness.copy()
    ga.tell(noisy_fitness(ga.ask()))
    for row, fit in zip(ga.population[:10], ga.fitness[:10], strict=True):
        match = np.nonzero((prev_pop == row).all(axis=1))[0]
        assert match.size and np.isclose(prev_fit[match], fit).any()


@pytest.mark.parametrize("selection", ["roulette", "tournament", "truncation", "rank"])
def test_elitism_never_loses_the_best(selection):
    for seed in range(5):
        ga = GA(BitSpace(24), settings(selection=selection, scaling="linear", mutation_rate=0.2,
                                       crossover_rate=1.0, elitism=1),
                np.random.default_rng(seed))
        best = -np.inf
        for _ in range(25):
            ga.tell(noisy_fitness(ga.ask()))
            assert ga.fitness.max() >= best
            best = ga.fitness.max()
            assert ga.best_fitness == pytest.approx(best)
            # The best genome itself survives, not only its score.
            assert (ga.population == ga.best_genome).all(axis=1).any()
            assert noisy_fitness(ga.best_genome[None])[0] == pytest.approx(best)


def test_without_elitism_the_best_can_be_lost():
    """The elitism test above can fail: with heavy mutation and no elite, the max drops."""
    drops = 0
    for seed in range(5):
        ga = GA(BitSpace(24), settings(selection="roulette", mutation_rate=0.3, elitism=0),
                np.random.default_rng(seed))
        best = -np.inf
        for _ in range(25):
            ga.tell(noisy_fitness(ga.ask()))
            drops += ga.fitness.max() < best
            best = ga.fitness.max()
    assert drops > 0


def test_ask_is_idempotent_and_tell_checks_size():
    ga = GA(BitSpace(8), settings(), np.random.default_rng(0))
    a = ga.ask()
    assert ga.ask() is a
    with pytest.raises(ValueError):
        ga.tell(np.zeros(3))
    with pytest.raises(RuntimeError):
        GA(BitSpace(8), settings(), np.random.default_rng(0)).tell(np.zeros(40))


def test_nan_fitness_ranks_worst_and_does_not_break_selection():
    """NaN is kept as measured and ranks worst; +inf is the best (tests/test_nan_fitness.py
    has the table of cases)."""
    ga = GA(BitSpace(8), settings(selection="roulette", scaling="linear"),
            np.random.default_rng(0))
    pop = ga.ask().copy()
    f = noisy_fitness(pop)
    f[:5] = np.nan
    f[5] = np.inf
    ga.tell(f)
    assert np.array_equal(ga.fitness, f, equal_nan=True)
    assert ga.best_fitness == np.inf and np.array_equal(ga.best_genome, pop[5])
    ga.tell(noisy_fitness(ga.ask()))
    assert ga.best_fitness == np.inf


def test_termination_target_and_stagnation():
    ga = GA(BitSpace(10), settings(generations=1000, target_fitness=10), np.random.default_rng(0))
    while not ga.done:
        ga.tell(ga.ask().sum(axis=1).astype(float))
    assert ga.stop_reason() == "target_fitness" and ga.best_fitness == 10
    ga = GA(BitSpace(10), settings(generations=1000, stagnation=5), np.random.default_rng(0))
    while not ga.done:
        ga.tell(np.zeros(len(ga.ask())))
    assert ga.stop_reason() == "stagnation" and ga.generation == 5
    ga = GA(BitSpace(10), settings(generations=7), np.random.default_rng(0))
    while not ga.done:
        ga.tell(np.zeros(len(ga.ask())))
    assert ga.generation + 1 == 7
    # A target reached in the very last generation is still the reason given.
    ga = GA(BitSpace(10), settings(generations=1, target_fitness=0), np.random.default_rng(0))
    ga.tell(np.zeros(len(ga.ask())))
    assert ga.done and ga.stop_reason() == "target_fitness"


def test_reevaluate_asks_for_the_whole_population():
    ga = GA(BitSpace(10), settings(generation_gap=0.3), np.random.default_rng(0), reevaluate=True)
    ga.tell(np.zeros(len(ga.ask())))
    assert len(ga.ask()) == 40


def test_state_round_trip_continues_identically():
    def make():
        return GA(IntSpace.uniform(7, 6, min_length=4), settings(mutations_per_generation=1,
                  generation_gap=0.6, selection="roulette", scaling="linear"),
                  np.random.default_rng(42))

    def f(pop):
        return np.where(pop >= 0, pop, 0).sum(axis=1).astype(float)

    a = make()
    for _ in range(5):
        a.tell(f(a.ask()))
    b = make()
    b.load_state(a.state())
    for _ in range(5):
        a.tell(f(a.ask()))
        b.tell(f(b.ask()))
        assert np.array_equal(a.population, b.population)
        assert np.array_equal(a.fitness, b.fitness)
