"""Two genome spaces in one row: the first's columns, then the second's.

A genome that is two things at once (a body and its brain, a brain and where its sensors
sit) is a :class:`PairSpace`: each part keeps its own sampling, mutation, crossover,
structural variation and JSON, and the GA indexes, stacks and checkpoints the joined rows
as any other population. The row's dtype is float64 when either part's is (an integer
part's genes are exact as floats below 2**53), else the first's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import operators as ops
from .base import GenomeSpace


@dataclass(frozen=True)
class PairSpace(GenomeSpace):
    """``first`` then ``second``, each varied by its own operators."""

    first: GenomeSpace
    second: GenomeSpace

    @property
    def width(self) -> int:
        return self.first.width + self.second.width

    @property
    def dtype(self) -> np.dtype:
        kinds = {self.first.dtype, self.second.dtype}
        return np.dtype(np.float64) if np.dtype(np.float64) in kinds else self.first.dtype

    @property
    def cut(self) -> int:
        """The first column of the second part."""
        return self.first.width

    def parts(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each part's columns, in its own dtype."""
        pop = np.atleast_2d(pop)
        return (pop[:, : self.cut].astype(self.first.dtype, copy=False),
                pop[:, self.cut :].astype(self.second.dtype, copy=False))

    def join(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        return np.concatenate([first.astype(self.dtype, copy=False),
                               second.astype(self.dtype, copy=False)], axis=1)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        first = self.first.sample(rng, n)
        return self.join(first, self.second.sample(rng, n))

    def gene_counts(self, pop: np.ndarray) -> np.ndarray:
        a, b = self.parts(pop)
        return self.first.gene_counts(a) + self.second.gene_counts(b)

    def _valid(self, pop: np.ndarray) -> np.ndarray:
        a, b = self.parts(pop)
        return np.concatenate([self.first._valid(a), self.second._valid(b)], axis=1)

    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        a, b = self.parts(pop)
        return self.join(self.first.mutate(rng, a, mask[:, : self.cut]),
                         self.second.mutate(rng, b, mask[:, self.cut :]))

    def mutate_points(self, rng: np.random.Generator, pop: np.ndarray, n: int) -> np.ndarray:
        """Exactly ``n`` point mutations spread uniformly over both parts' real genes (a
        part's come first in its columns, padding after them)."""
        if n <= 0 or len(pop) == 0:
            return pop
        valid = self._valid(pop)
        own = valid[:, : self.cut].sum(axis=1)
        rows, cols = ops.point_positions(rng, valid.sum(axis=1), n)
        cols = np.where(cols >= own[rows], self.cut + cols - own[rows], cols)
        mask = np.zeros(np.shape(pop), dtype=bool)
        mask[rows, cols] = True
        return self.mutate(rng, pop, mask)

    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Each part crossed by its own operator, the same pairs."""
        (a1, a2), (b1, b2) = self.parts(a), self.parts(b)
        c1, d1 = self.first.crossover(rng, a1, b1, kind, rate)
        c2, d2 = self.second.crossover(rng, a2, b2, kind, rate)
        return self.join(c1, c2), self.join(d1, d2)

    def vary(self, rng: np.random.Generator, pop: np.ndarray) -> np.ndarray:
        if len(pop) == 0:
            return pop
        a, b = self.parts(pop)
        return self.join(self.first.vary(rng, a), self.second.vary(rng, b))

    def diversity(self, pop: np.ndarray) -> float:
        """The mean of the parts' diversity."""
        a, b = self.parts(pop)
        return 0.5 * (self.first.diversity(a) + self.second.diversity(b))

    def to_json(self, genome: np.ndarray) -> list[Any]:
        """``[first, second]``, each part as its space writes it."""
        a, b = self.parts(genome)
        return [self.first.to_json(a[0]), self.second.to_json(b[0])]

    def from_json(self, data: list[Any]) -> np.ndarray:
        if len(data) != 2:
            raise ValueError("a genome of two parts is [first, second]")
        a = np.asarray(self.first.from_json(data[0]))
        b = np.asarray(self.second.from_json(data[1]))
        if int(self.second._valid(b[None]).sum()) != len(data[1]):  # padded or cut
            raise ValueError(f"the second part has {len(data[1])} genes; it needs "
                             f"{self.second.width}")
        return self.join(a[None], b[None])[0]
