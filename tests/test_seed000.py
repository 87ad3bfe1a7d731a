"""Seed 000's predictions about its x² example, checked: the two-peak curve, where mutation
lets a small population jump from the wrong peak, and the inbreeding example's "most likely
outcome will be 11011110 (222)" (000_bb4c17d2725c2faa.txt, "Genetic Algorithms"). The
numbers are in docs/seed000.md; benchmarks/seed000.py measures them over more seeds."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from evobots.environments.x_squared import on_right_peak, two_peaks

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "seed000.py"


@pytest.fixture(scope="module")
def seed000():
    spec = importlib.util.spec_from_file_location("bench_seed000", SCRIPT)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_the_two_peak_curve():
    x = np.arange(256)
    f = two_peaks(x)
    peaks = [i for i in range(1, 255) if f[i - 1] < f[i] > f[i + 1]]
    assert peaks == [64, 192] and int(np.argmax(f)) == 192
    assert f[64] == pytest.approx(75.0, abs=1e-3) and f[192] == pytest.approx(100.0, abs=1e-3)
    assert 64 ^ 192 == 0b10000000  # the peaks are one flip of the top bit apart: the "jump"
    valley = 64 + int(np.argmin(f[64:193]))
    assert valley == 126 and f[valley] < 5
    assert np.array_equal(on_right_peak(x), x > valley)


def test_mutation_lets_a_small_population_jump_from_the_wrong_peak(seed000):
    """The seed: a too small population gets "stuck in one of the two peaks" and "a random
    mutation can help to get unstuck". Over the same 100 seeds, the preset's 1% mutation
    ends on the right peak clearly more often than the same GA without mutation."""
    seeds = range(100)
    with_mutation = sum(seed000.two_peak_runs(seeds))
    without = sum(seed000.two_peak_runs(seeds, ["ga.mutation_rate=0"]))
    print(f"right peak: {with_mutation}/100 with mutation, {without}/100 without")
    table = [[with_mutation, 100 - with_mutation], [without, 100 - without]]
    assert stats.fisher_exact(table, alternative="greater").pvalue < 0.01
    # The wrong peak does trap a population without mutation, in a fair share of runs...
    assert 100 - without >= 10
    # ...and mutation rescues nearly all of them.
    assert with_mutation >= 90


def test_the_seeds_own_process_rarely_reaches_222(seed000):
    """222 is the bit-wise OR of 200 and 86, the most crossover can reach, not the likely
    end: worked through exactly from the seed's table (200, 86, 72, 214), the seed's process
    (the two best cross, the two best of four survive) ends on 222 in 1/6 of runs at best
    (survivors always two different strings) and 1/49 when clones count as two creatures,
    and most often on 214 either way."""
    distinct = seed000.inbreeding_chain("table", "seed", distinct=True)
    clones = seed000.inbreeding_chain("table", "seed", distinct=False)
    assert distinct[222] == pytest.approx(1 / 6, abs=1e-9)
    assert clones[222] == pytest.approx(1 / 49, abs=1e-9)
    for d in (distinct, clones):
        assert sum(d.values()) == pytest.approx(1.0, abs=1e-9)
        assert max(d, key=d.__getitem__) == 214
        assert max(d) == 222  # crossover alone never exceeds the parents' OR
    # From a random first cut (the preset's generation 0) it is rarer still.
    assert seed000.inbreeding_chain("random", "seed", distinct=True)[222] == \
        pytest.approx(1 / 12, abs=1e-9)


def test_the_inbreeding_preset_is_the_seeds_process(seed000):
    """The preset's final best over 500 seeds fits the exact chain of the seed's process
    (random first cut, the two best crossed, clones kept as in a population of creatures)."""
    seeds = 500
    measured = seed000.measured_inbreeding(seeds)
    chain = seed000.inbreeding_chain("random", "seed", distinct=False)
    outcomes = [x for x, p in chain.items() if p > 1e-9]
    assert set(measured) <= set(outcomes)
    observed = np.array([measured.get(x, 0) for x in outcomes], dtype=float)
    expected = np.array([chain[x] for x in outcomes]) * seeds
    assert stats.chisquare(observed, expected * observed.sum() / expected.sum()).pvalue > 1e-3
