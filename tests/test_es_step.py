"""The (1+λ)-ES's generation kernel (plain Python, for a few rows) equals its numpy
reference on every kind of generation: ties, NaN, infinities, re-evaluated parents and
children skipped because they compute what the parent computes."""

from __future__ import annotations

import numpy as np
import pytest

from evobots.algorithms.es_step import SMALL_GENERATION, generation, reference_generation

SPECIAL = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1.0, 1.0, 2.5])


def _case(rng: np.random.Generator, n: int) -> tuple:
    reevaluate = bool(rng.integers(2))
    children = np.flatnonzero(rng.random(n - 1) < 0.7) + 1  # the rest "compute the same"
    asked = np.concatenate([[0] * reevaluate, children]).astype(np.int64)
    if rng.random() < 0.5:  # values from a small set: ties and specials are common
        values = rng.choice(SPECIAL, size=len(asked))
    else:
        values = rng.normal(size=len(asked))
    parent = float(rng.choice(SPECIAL)) if rng.random() < 0.3 else float(rng.normal())
    return n, asked, values, parent, (int(rng.integers(5)), int(rng.integers(9))), 7


@pytest.mark.parametrize("n", [2, 3, 5, 9, SMALL_GENERATION, SMALL_GENERATION + 3])
def test_the_kernel_is_the_reference_to_the_last_bit(n):
    rng = np.random.default_rng(n)
    for _ in range(400):
        case = _case(rng, n)
        got, want = generation(*case), reference_generation(*case)
        assert got.fitness.tobytes() == want.fitness.tobytes(), case
        assert np.array_equal(got.origin, want.origin), case
        assert (got.child, got.better, got.tie) == (want.child, want.better, want.tie), case


def test_the_reference_says_what_the_es_does():
    # Children 1..4; child 3 was not asked (it computes what the parent computes).
    g = reference_generation(5, np.array([1, 2, 4]), np.array([0.5, 2.0, 2.0]), 1.0,
                             (3, 1), 9)
    assert g.fitness.tolist() == [1.0, 0.5, 2.0, 1.0, 2.0]
    assert g.origin.tolist() == [[3, 1], [9, 0], [9, 1], [3, 1], [9, 2]]
    assert (g.child, g.better, g.tie) == (3, True, False)  # the last of the best
    nan = reference_generation(3, np.array([1, 2]), np.array([np.nan, -np.inf]), 0.0,
                               (0, 0), 1)
    assert (nan.child, nan.better, nan.tie) == (1, False, False)  # -inf ranks above NaN
