"""A generation's fitness statistics for history.csv: numpy's reference, and the plain-Python
kernel that gives the same bits for the few values of a (1+λ)-ES generation.

:func:`fitness_stats` is the one seam the run loop calls; :func:`reference_stats` is what it
must equal (numpy's reductions), and what it falls back to beyond :data:`SMALL_STATS` values.
"""

from __future__ import annotations

import math

import numpy as np


def reference_stats(fit: np.ndarray) -> tuple[float, float, float, float]:
    """(max, mean, min, std) of a generation's fitness, as numpy computes them."""
    with np.errstate(invalid="ignore", over="ignore"):  # inf - inf: NaN, said no more
        return float(fit.max()), float(fit.mean()), float(fit.min()), float(fit.std())


#: Populations up to this size get their statistics in plain Python (see fitness_stats).
SMALL_STATS = 7


def fitness_stats(fit: np.ndarray) -> tuple[float, float, float, float]:
    """(max, mean, min, std) of a generation's fitness, equal to numpy's to the last bit.

    A (1+4)-ES generation lasts about a quarter of a millisecond, and four numpy reductions
    of five values took a fifth of it. Below eight values numpy adds them one by one from
    0, which plain floats repeat exactly; zeros (whose sign numpy's max and min may pick
    otherwise on ties), NaN and larger populations go to numpy
    (:func:`reference_stats`; ``tests/test_history_stats.py`` checks the two agree bit for
    bit)."""
    xs = fit.tolist()
    n = len(xs)
    if 0 < n <= SMALL_STATS and all(x == x and x != 0.0 for x in xs):
        total = 0.0
        for x in xs:
            total += x
        mean = total / n
        var = 0.0
        for x in xs:
            d = x - mean
            var += d * d
        return max(xs), mean, min(xs), math.sqrt(var / n)
    return reference_stats(fit)


def nan_count(fit: np.ndarray) -> int:
    """How many of a generation's fitness values are NaN (a few values: counted in plain
    Python, which is quicker than numpy's calls on them)."""
    if fit.size <= SMALL_STATS:
        return sum(x != x for x in fit.tolist())
    return int(np.count_nonzero(np.isnan(fit)))
