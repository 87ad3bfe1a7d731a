"""Variation operators: gene conservation, mutation rates, variable-length strings."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.genomes import PAD, BitSpace, IntSpace, RealSpace
from evobots.genomes import operators as ops

KINDS = ["one_point", "two_point", "uniform"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "space", [BitSpace(40), IntSpace((3, 5, 7, 2, 9, 4, 6, 8)), RealSpace.box(-1, 1, 12)],
    ids=["bits", "ints", "reals"],
)
def test_crossover_conserves_genes_position_wise(space, kind, rng):
    a, b = space.sample(rng, 500), space.sample(rng, 500)
    c1, c2 = space.crossover(rng, a, b, kind, 1.0)
    assert c1.shape == a.shape and c1.dtype == a.dtype
    # At every position the children hold exactly the parents' two genes, in some order.
    same = (c1 == a) & (c2 == b)
    swapped = (c1 == b) & (c2 == a)
    assert np.all(same | swapped)
    # And crossover really mixes: some positions swapped, some not.
    assert swapped[a != b].any() and same[a != b].any()


def test_one_point_reproduces_the_seed_example(rng):
    """200 x 86 gives exactly the children of the 7 cut points; cut 1 is the seed's 72, 214."""
    from evobots.genomes import bits_to_int, int_to_bits

    a, b = np.repeat(int_to_bits([200], 8), 3000, axis=0), np.repeat(int_to_bits([86], 8), 3000,
                                                                     axis=0)
    c1, c2 = ops.crossover(rng, a, b, "one_point", 1.0)
    pairs = set(zip(bits_to_int(c1).tolist(), bits_to_int(c2).tolist(), strict=True))
    pa, pb = "11001000", "01010110"
    expected = {(int(pa[:c] + pb[c:], 2), int(pb[:c] + pa[c:], 2)) for c in range(1, 8)}
    assert pairs == expected and (214, 72) in pairs


def test_crossover_rate_is_the_chance_a_pair_crosses(rng):
    space = BitSpace(64)
    a = np.zeros((4000, 64), dtype=np.uint8)
    b = np.ones((4000, 64), dtype=np.uint8)
    c1, _ = space.crossover(rng, a, b, "two_point", 0.3)
    crossed = (c1 != a).any(axis=1).mean()
    assert abs(crossed - 0.3) < 4 * np.sqrt(0.3 * 0.7 / 4000)
    c1, c2 = space.crossover(rng, a, b, "one_point", 0.0)
    assert np.array_equal(c1, a) and np.array_equal(c2, b)


def test_cut_points_are_uniform(rng):
    # One point: child 1 keeps a's prefix up to a cut uniform in 1..L-1.
    m = ops.crossover_mask(rng, 20000, 10, "one_point")
    cuts = m.sum(axis=1)
    assert cuts.min() == 1 and cuts.max() == 9
    counts = np.bincount(cuts, minlength=10)[1:]
    assert counts.min() > 0.8 * 20000 / 9
    # Two points (DEAP's convention, cuts in 1..L): every position after the first is
    # sometimes inside the swapped segment; swapping the rest instead is the same pair.
    m = ops.crossover_mask(rng, 20000, 10, "two_point")
    frac = (~m).mean(axis=0)
    assert np.all(frac[1:] > 0.1) and np.all(frac < 0.95)
    assert (~m).any(axis=1).all()  # the segment is never empty
    u = ops.crossover_mask(rng, 20000, 10, "uniform").mean()
    assert abs(u - 0.5) < 0.01


@pytest.mark.parametrize("rate", [0.001, 0.01, 0.05, 0.3])
@pytest.mark.parametrize(
    "space", [BitSpace(200), IntSpace.uniform(7, 200), RealSpace.box(0, 1, 200)],
    ids=["bitflip", "reset", "gaussian"],
)
def test_empirical_mutation_rate_matches(space, rate, rng):
    pop = space.sample(rng, 500)
    out = space.mutate_rate(rng, pop, rate)
    changed = (out != pop).mean()
    n = pop.size
    # Within 5 standard errors of the configured per-gene rate.
    assert abs(changed - rate) < 5 * np.sqrt(rate * (1 - rate) / n) + 1e-9
    # Spread evenly over the genes: no column's count strays beyond 5 binomial s.d.
    per_col = (out != pop).sum(axis=0)
    rows = len(pop)
    assert np.abs(per_col - rows * rate).max() < 5 * np.sqrt(rows * rate * (1 - rate)) + 1


def test_mutation_probability_limits_which_individuals_mutate(rng):
    space = BitSpace(100)
    pop = space.sample(rng, 5000)
    out = space.mutate_rate(rng, pop, 0.05, probability=0.2)
    rows = (out != pop).any(axis=1).mean()
    # P(row touched) = 0.2 * (1 - 0.95**100)
    expect = 0.2 * (1 - 0.95**100)
    assert abs(rows - expect) < 5 * np.sqrt(expect * (1 - expect) / 5000)
    assert abs((out != pop).mean() - 0.2 * 0.05) < 0.002


@pytest.mark.parametrize("n", [0, 1, 7, 100])
def test_mutations_per_generation_is_exact(n, rng):
    for space in (BitSpace(8), IntSpace.uniform(7, 6)):
        pop = space.sample(rng, 50)
        out = space.mutate_points(rng, pop, n)
        assert int((out != pop).sum()) == n


def test_mutations_spread_over_the_whole_population(rng):
    space = BitSpace(8)
    pop = np.zeros((10, 8), dtype=np.uint8)
    hits = np.zeros((10, 8))
    for _ in range(4000):
        hits += space.mutate_points(rng, pop, 1)
    # Uniform over all 80 genes: each expects 50 hits.
    assert hits.min() > 20 and hits.max() < 90


def test_random_reset_stays_in_each_alphabet(rng):
    space = IntSpace((2, 3, 10, 1))
    pop = space.sample(rng, 1000)
    out = space.mutate_rate(rng, pop, 0.5)
    assert np.all(out >= 0) and np.all(out < space.sizes)
    assert np.all(out[:, 3] == 0)  # a one-symbol alphabet cannot change


def test_gaussian_mutation_clips_to_bounds(rng):
    space = RealSpace((0.0, -5.0), (1.0, 5.0), sigma=2.0)
    out = space.mutate_rate(rng, space.sample(rng, 2000), 1.0)
    assert np.all(out >= space.lo) and np.all(out <= space.hi)


def _check_variable(space: IntSpace, pop: np.ndarray) -> None:
    lengths = space.lengths(pop)
    assert lengths.min() >= space.min_length and lengths.max() <= space.width
    # Genes first, padding after: no gaps inside a row.
    for row, n in zip(pop, lengths, strict=True):
        assert np.all(row[:n] != PAD) and np.all(row[n:] == PAD)
        assert np.all(row[:n] < space.alphabet[0])


def test_variable_length_strings_grow_and_shrink(rng):
    space = IntSpace.uniform(7, 7, min_length=4, indel_rate=0.5)
    pop = space.sample(rng, 400)
    _check_variable(space, pop)
    before = space.lengths(pop)
    for kind in KINDS:
        c1, c2 = space.crossover(rng, pop[:200], pop[200:], kind, 1.0)
        _check_variable(space, c1)
        _check_variable(space, c2)
        # Cut-and-splice keeps the total number of genes of each pair.
        assert np.array_equal(space.lengths(c1) + space.lengths(c2), before[:200] + before[200:])
    mutated = space.mutate_rate(rng, pop, 0.3)
    _check_variable(space, mutated)
    assert (space.lengths(mutated) != before).any()
    first = space.to_json(pop[0])
    assert space.to_json(space.from_json(first)) == first


def test_diversity_is_zero_for_clones_and_high_for_random(rng):
    for space in (BitSpace(50), IntSpace.uniform(5, 50), RealSpace.box(0, 1, 50)):
        clones = np.repeat(space.sample(rng, 1), 30, axis=0)
        assert space.diversity(clones) == pytest.approx(0.0)
        assert space.diversity(space.sample(rng, 300)) > 0.5
