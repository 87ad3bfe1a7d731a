"""Bounded real vectors (sine-gait parameters, body dimensions)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from . import operators as ops
from .base import GenomeSpace


@dataclass(frozen=True)
class RealSpace(GenomeSpace):
    """Vectors with ``low[j] <= x[j] <= high[j]``; Gaussian mutation with
    ``sigma`` given as a fraction of each gene's range, clipped to the bounds."""

    low: tuple[float, ...]
    high: tuple[float, ...]
    sigma: float = 0.1

    def __post_init__(self) -> None:
        if len(self.low) != len(self.high):
            raise ValueError("low and high must have the same length")
        if any(h < lo for lo, h in zip(self.low, self.high, strict=True)):
            raise ValueError("every high bound must be >= its low bound")

    @classmethod
    def box(cls, low: float, high: float, n: int, sigma: float = 0.1) -> RealSpace:
        """``n`` genes, each in [low, high]."""
        call = f"RealSpace.box(low={low!r}, high={high!r}, n={n!r})"
        for name, v in (("low", low), ("high", high), ("sigma", sigma)):
            if isinstance(v, bool) or not isinstance(v, int | float | np.number) or not (
                    math.isfinite(v)):
                raise UserError(f"{call}: {name} = {v!r}: must be a finite number")
        if high < low:
            raise UserError(f"{call}: high must be >= low (the genes lie in [low, high])")
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise UserError(f"{call}: n must be an int >= 1 (how many genes)")
        if sigma <= 0:
            raise UserError(f"{call}: sigma = {sigma!r}: must be > 0 (a fraction of the range)")
        return cls((low,) * int(n), (high,) * int(n), sigma)

    @property
    def width(self) -> int:
        return len(self.low)

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.float64)

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.low, dtype=np.float64)

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.high, dtype=np.float64)

    def real_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo, self.hi

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self.lo + rng.random((n, self.width)) * (self.hi - self.lo)

    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return ops.gaussian(rng, pop, mask, self.sigma * (self.hi - self.lo), self.lo, self.hi)

    def diversity(self, pop: np.ndarray) -> float:
        """Mean per-gene std relative to a uniform spread over the bounds (uniform ≈ 1)."""
        if len(pop) < 2:
            return 0.0
        span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        return float((pop.std(axis=0) / (span / np.sqrt(12.0))).mean())

    def to_json(self, genome: np.ndarray) -> list:
        return [float(x) for x in genome]

    def from_json(self, data: list) -> np.ndarray:
        return np.asarray(data, dtype=np.float64)
