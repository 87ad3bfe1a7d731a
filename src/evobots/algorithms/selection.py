"""Parent selection and Goldberg linear fitness scaling, vectorised.

Every method accepts any fitness: negative values and all-equal populations work and never
divide by zero, and non-finite values (NaN, ±inf: an exploded simulation) rank as the worst.
Higher fitness is better.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

SelectionKind = Literal["roulette", "tournament", "truncation", "rank"]

#: Truncation selection breeds from this top fraction of the population.
TRUNCATION_FRACTION = 0.5


def sanitise(fitness: np.ndarray) -> np.ndarray:
    """Non-finite fitness replaced by the worst finite value (0 when none is finite)."""
    f = np.asarray(fitness, dtype=np.float64)
    bad = ~np.isfinite(f)
    if not bad.any():
        return f
    good = f[~bad]
    out = f.copy()
    out[bad] = float(good.min()) if good.size else 0.0
    return out


def linear_scaling(fitness: np.ndarray, c: float = 2.0) -> np.ndarray:
    """Goldberg's linear scaling ``f' = a·f + b``.

    The mean is kept and the maximum maps to ``c·mean``; when that would push the minimum
    below zero, the fallback keeps the mean and maps the minimum to 0 instead. Negative raw
    fitness is first shifted so its minimum is 0 (roulette weights must be non-negative).
    All-equal fitness is returned unchanged (a = 1, b = 0).
    """
    f = np.asarray(fitness, dtype=np.float64)
    if f.size == 0:
        return f
    if f.min() < 0:
        f = f - f.min()
    fmin, fmax, favg = f.min(), f.max(), f.mean()
    spread = fmax - favg
    if spread <= 1e-12 * max(1.0, abs(fmax)):
        return f.copy()
    normal = c <= 1.0 or fmin > (c * favg - fmax) / (c - 1.0)
    if normal:
        # Normal case: max -> c·mean, mean kept, and min stays >= 0.
        a = (c - 1.0) * favg / spread
        b = favg * (fmax - c * favg) / spread
    else:
        # Fallback: min -> 0, mean kept.
        d = favg - fmin
        a = favg / d
        b = -fmin * favg / d
    return np.maximum(a * f + b, 0.0)


def roulette_weights(fitness: np.ndarray) -> np.ndarray:
    """Selection probabilities proportional to fitness (shifted to >= 0); uniform if all 0."""
    f = np.asarray(fitness, dtype=np.float64)
    if f.size and f.min() < 0:
        f = f - f.min()
    total = f.sum()
    if not np.isfinite(total) or total <= 0:
        return np.full(f.size, 1.0 / f.size)
    return f / total


def ranks(fitness: np.ndarray) -> np.ndarray:
    """1-based ranks (1 = worst), ties sharing their average rank."""
    f = np.asarray(fitness, dtype=np.float64)
    order = np.argsort(f, kind="stable")
    r = np.empty(f.size, dtype=np.float64)
    r[order] = np.arange(1, f.size + 1)
    # Average ranks over ties so equal fitness gets equal chance.
    uniq, inv = np.unique(f, return_inverse=True)
    if uniq.size != f.size:
        sums = np.bincount(inv, weights=r)
        counts = np.bincount(inv)
        r = (sums / counts)[inv]
    return r


def select(
    rng: np.random.Generator,
    fitness: np.ndarray,
    n: int,
    kind: SelectionKind,
    *,
    tournament_size: int = 3,
    scaling: Literal["none", "linear"] = "none",
    scaling_c: float = 2.0,
) -> np.ndarray:
    """Indices of ``n`` selected parents (with replacement).

    ``scaling`` only matters to roulette: the other methods depend on the order of the
    fitness values alone, which linear scaling keeps.
    """
    f = sanitise(fitness)
    size = f.size
    if n <= 0:
        return np.zeros(0, dtype=np.int64)
    if kind == "roulette":
        weights = linear_scaling(f, scaling_c) if scaling == "linear" else f
        return rng.choice(size, size=n, p=roulette_weights(weights))
    if kind == "tournament":
        entrants = rng.integers(0, size, size=(n, max(1, tournament_size)))
        winner = np.argmax(f[entrants], axis=1)
        return entrants[np.arange(n), winner]
    if kind == "truncation":
        keep = max(1, int(round(TRUNCATION_FRACTION * size)))
        top = np.argsort(-f, kind="stable")[:keep]
        return top[rng.integers(0, keep, size=n)]
    if kind == "rank":
        r = ranks(f)
        return rng.choice(size, size=n, p=r / r.sum())
    raise ValueError(f"unknown selection {kind!r}")
