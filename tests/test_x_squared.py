"""Seed 000's x² story, statistically: inbreeding gets stuck, population + mutation find 255."""

from __future__ import annotations

import numpy as np

from evobots.genomes import bits_to_int

from .conftest import evolve

SEEDS = range(60)


def test_inbreeding_story_gets_stuck_below_255():
    finals, clones = [], 0
    for s in SEEDS:
        ga = evolve("x-squared-inbreeding", seed=s)
        finals.append(int(bits_to_int(ga.best_genome[None])[0]))
        clones += ga.space.diversity(ga.population) == 0.0
        assert ga.stop_reason() == "stagnation"  # "until the fitness no longer rises"
    finals = np.array(finals)
    # Crossover alone cannot create the ones that 200 and 86 both lack (their OR is 222)...
    assert finals.max() <= 222 and (finals != 255).all()
    # ...yet it does recombine them: most runs end above the better parent, 200...
    assert np.mean(finals > 200) > 0.4
    # ...and the population of 4 collapses onto clones of one local optimum.
    assert clones >= 0.95 * len(SEEDS)


def test_larger_population_with_mutation_finds_255():
    found = 0
    for s in SEEDS:
        ga = evolve("x-squared-inbreeding",
                    ["ga.population=40", "ga.mutation_rate=0.02", "ga.selection=roulette",
                     "ga.generations=60", "ga.stagnation=0", "ga.elitism=1"], seed=s)
        found += int(bits_to_int(ga.best_genome[None])[0]) == 255
    assert found >= 0.95 * len(SEEDS)


def test_default_preset_finds_255_for_every_seed():
    for s in SEEDS:
        ga = evolve("x-squared", seed=s)
        assert ga.best_fitness == 65025
