"""Parent selection and fitness scaling (Goldberg's linear scaling, seed 000's range
scaling), vectorised.

Every method accepts any fitness: negative values and all-equal populations work and never
divide by zero. Higher fitness is better, so +inf is the best there is and -inf the worst
number; NaN (no measurement: an exploded simulation, a function that failed) ranks below
every number, -inf included (:func:`rank_values`). Roulette gives NaN and -inf no chance,
and +inf all of it.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

SelectionKind = Literal["roulette", "tournament", "truncation", "rank", "best"]
ScalingKind = Literal["none", "linear", "range"]

#: Truncation selection breeds from this top fraction of the population.
TRUNCATION_FRACTION = 0.5


def rank_values(fitness: np.ndarray) -> np.ndarray:
    """Finite stand-ins with the order selection uses: NaN < -inf < every finite value <
    +inf (ties stay ties). All-finite fitness comes back as it is. Otherwise the finite
    values keep theirs, +inf becomes one span (of the finite values, at least 1) above the
    best, -inf one below the worst, NaN two below."""
    f = np.asarray(fitness, dtype=np.float64)
    finite = np.isfinite(f)
    if finite.all():
        return f
    good = f[finite]
    lo, hi = (float(good.min()), float(good.max())) if good.size else (0.0, 0.0)
    span = max(hi - lo, 1.0)
    out = f.copy()
    out[np.isposinf(f)] = hi + span
    out[np.isneginf(f)] = lo - span
    out[np.isnan(f)] = lo - 2 * span
    return out


def beats(a: float, b: float) -> bool:
    """``a`` ranks above ``b`` (NaN below everything, -inf included)."""
    return a > b or (b != b and a == a)


def ties(a: float, b: float) -> bool:
    """``a`` and ``b`` rank the same (two NaNs do)."""
    return a == b or (a != a and b != b)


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


def range_scaling(fitness: np.ndarray, difference: float = 9.0,
                  floor: float = 1.0) -> np.ndarray:
    """Seed 000's scaling: the generation's fitness re-scaled so that max - min = ``difference``.

    Seed 000 (000_bb4c17d2725c2faa.txt, "Genetic algorithm robot breeding", mechanism 3,
    "Scaling"): "fitnesses of a run are 're-scaled' to a fixed maximum difference between
    max and min fitness. The selection mechanism is therefor more even throughout the
    entire run." The map is affine and increasing, ``f' = floor + difference·(f - min) /
    (max - min)``: the worst maps to ``floor``, the best to ``floor + difference``, in every
    generation. The seed fixes only the difference; where the range sits is our reading
    (docs/seed000.md): a fixed floor above 0, so that roulette's chances of the best and
    the worst keep the same ratio ``(floor + difference) / floor`` all run long and the
    worst never has none. An all-equal population maps to ``floor`` everywhere (uniform
    roulette), with no division by zero. Roulette is blind to a common factor, so only
    ``difference / floor`` matters to selection.
    """
    f = np.asarray(fitness, dtype=np.float64)
    if f.size == 0:
        return f.copy()
    fmin, fmax = float(f.min()), float(f.max())
    span = fmax - fmin
    if not span > 1e-12 * max(1.0, abs(fmax), abs(fmin)):
        return np.full(f.shape, float(floor))
    return floor + difference * ((f - fmin) / span)


def scale(fitness: np.ndarray, scaling: ScalingKind, *, scaling_c: float = 2.0,
          scaling_range: float = 9.0) -> np.ndarray:
    """The roulette weights' fitness under ``scaling`` (``none`` returns it as it is)."""
    if scaling == "linear":
        return linear_scaling(fitness, scaling_c)
    if scaling == "range":
        return range_scaling(fitness, scaling_range)
    return np.asarray(fitness, dtype=np.float64)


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


def _roulette(raw: np.ndarray, f: np.ndarray, scaling: ScalingKind, scaling_c: float,
              scaling_range: float) -> np.ndarray:
    """Roulette's probabilities: of the scaled fitness; with non-finite values, +inf takes
    every chance (shared), else NaN and -inf get none and the numbers theirs among
    themselves, as if the others were not there."""
    if f is raw:  # all finite
        return roulette_weights(scale(f, scaling, scaling_c=scaling_c,
                                      scaling_range=scaling_range))
    best = np.isposinf(raw)
    if best.any():
        return best / best.sum()
    finite = np.isfinite(raw)
    if not finite.any():
        return np.full(raw.size, 1.0 / raw.size)
    p = np.zeros(raw.size)
    p[finite] = roulette_weights(scale(raw[finite], scaling, scaling_c=scaling_c,
                                       scaling_range=scaling_range))
    return p


def select(
    rng: np.random.Generator,
    fitness: np.ndarray,
    n: int,
    kind: SelectionKind,
    *,
    tournament_size: int = 3,
    scaling: ScalingKind = "none",
    scaling_c: float = 2.0,
    scaling_range: float = 9.0,
) -> np.ndarray:
    """Indices of ``n`` selected parents (with replacement, except ``best``).

    ``scaling`` only matters to roulette: the other methods depend on the order of the
    fitness values alone, which both scalings keep. ``best`` takes the ``n`` best in order
    (best first, cycling when ``n`` exceeds the population), so the GA's pairs are the best
    with the second best, the third with the fourth...: seed 000's x² example, where "the
    best performers (parent1 and child2) are selected to cross over again"
    (000_bb4c17d2725c2faa.txt, "Genetic Algorithms").
    """
    raw = np.asarray(fitness, dtype=np.float64)
    f = rank_values(raw)
    size = f.size
    if n <= 0:
        return np.zeros(0, dtype=np.int64)
    if kind == "roulette":
        return rng.choice(size, size=n, p=_roulette(raw, f, scaling, scaling_c, scaling_range))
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
    if kind == "best":
        order = np.argsort(-f, kind="stable")
        return order[np.arange(n) % size]
    raise ValueError(f"unknown selection {kind!r}")
