"""Fixed-length bit strings (the seed's 8-bit x² genes, OneMax)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import operators as ops
from .base import GenomeSpace


@dataclass(frozen=True)
class BitSpace(GenomeSpace):
    """``length`` bits per individual, stored as uint8 0/1."""

    length: int

    @property
    def width(self) -> int:
        return self.length

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.uint8)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.integers(0, 2, size=(n, self.length), dtype=np.uint8)

    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return ops.flip_bits(pop, mask)

    def diversity(self, pop: np.ndarray) -> float:
        """Mean minority-allele fraction per position, scaled to [0, 1]."""
        if len(pop) < 2:
            return 0.0
        p = pop.mean(axis=0)
        return float(2.0 * np.minimum(p, 1.0 - p).mean())

    def from_json(self, data: list) -> np.ndarray:
        return np.asarray(data, dtype=np.uint8)


def bits_to_int(pop: np.ndarray) -> np.ndarray:
    """Decode each row as an unsigned big-endian integer (most significant bit first)."""
    weights = 1 << np.arange(pop.shape[1] - 1, -1, -1, dtype=np.int64)
    return pop.astype(np.int64) @ weights


def int_to_bits(values: np.ndarray | list[int], length: int) -> np.ndarray:
    """Encode integers as big-endian bit rows of ``length`` bits."""
    v = np.asarray(values, dtype=np.int64)[:, None]
    shifts = np.arange(length - 1, -1, -1, dtype=np.int64)
    return ((v >> shifts) & 1).astype(np.uint8)
