"""Evaluation keys and the random numbers of each individual.

An individual's key is ``(run seed, generation, index)``; everything random about its
evaluation comes from :func:`rng_for` of that key, so results never depend on worker
count, chunking or scheduling. This sits below every part (environments, controllers,
evaluators) because each of them may draw an individual's numbers.
"""

from __future__ import annotations

import numpy as np


def eval_keys(seed: int, generation: int, n: int, start: int = 0) -> np.ndarray:
    """Evaluation keys (seed, generation, index) for a batch of ``n`` individuals."""
    keys = np.empty((n, 3), dtype=np.int64)
    keys[:, 0] = seed
    keys[:, 1] = generation
    keys[:, 2] = np.arange(start, start + n)
    return keys


def rng_for(key: np.ndarray | tuple[int, int, int], stream: int = 0,
            *sub: int) -> np.random.Generator:
    """The evaluation RNG of one individual; ``stream`` separates independent uses, and
    ``sub`` independent draws of one use (none: the use's first)."""
    k = [int(x) for x in key]
    return np.random.default_rng(np.random.SeedSequence([*k, stream, *map(int, sub)]))
