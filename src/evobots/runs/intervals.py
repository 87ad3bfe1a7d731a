"""The Student t interval of a mean, the one evobots computes: a sweep's cell tables here,
a report's fitness bands in report/stats.py."""

from __future__ import annotations

import math

import numpy as np


def t_interval(samples: np.ndarray, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray,
                                                                        np.ndarray]:
    """The mean over the first axis of ``samples`` and its Student t interval: for values
    (n,) numbers, for curves (runs, generations) one per generation; the mean itself, as
    both ends, with a single sample."""
    from scipy import stats

    mean = samples.mean(axis=0)
    n = samples.shape[0]
    if n < 2:
        return mean, mean.copy(), mean.copy()
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * samples.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half
