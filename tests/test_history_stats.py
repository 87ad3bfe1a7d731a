"""A generation's statistics in plain Python equal numpy's, bit for bit."""

from __future__ import annotations

import numpy as np

from evobots.runs.generation_stats import SMALL_STATS, fitness_stats, reference_stats


def _bits(values) -> list[bytes]:
    return [np.float64(v).tobytes() for v in values]


def test_small_populations_give_numpys_statistics_to_the_last_bit():
    rng = np.random.default_rng(7)
    specials = [0.0, -0.0, 1.0, -1.0, 1e300, -1e300, 1e-300, 0.1, 3.0, np.nan, np.inf]
    for t in range(20_000):
        n = int(rng.integers(1, SMALL_STATS + 3))
        kind = t % 4
        if kind == 0:
            fit = rng.normal(size=n)
        elif kind == 1:
            fit = rng.choice(specials, size=n)
        elif kind == 2:
            fit = np.round(rng.normal(size=n) * 8) / 8  # ties
        else:
            fit = rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, size=n)
        with np.errstate(all="ignore"):
            want = (fit.max(), fit.mean(), fit.min(), fit.std())
            got = fitness_stats(fit)
        assert _bits(got) == _bits(want) == _bits(reference_stats(fit)), (fit.tolist(), got,
                                                                         want)
