"""The genome-space interface: how a population is sampled, varied, measured and serialised.

Every population is a 2-D numpy array, one row per individual, so the GA can index, stack and
checkpoint any genome type the same way. Variable-length strings pad their rows with ``-1``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Protocol, runtime_checkable

import numpy as np

from . import operators as ops


class GenomeSpace(ABC):
    """A genome type plus its variation operators. Spaces are small frozen dataclasses."""

    @property
    @abstractmethod
    def width(self) -> int:
        """Number of columns of a population array."""

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.int64)

    @abstractmethod
    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` random genomes."""

    def gene_counts(self, pop: np.ndarray) -> np.ndarray:
        """Number of genes of each individual (all equal unless lengths vary)."""
        return np.full(len(pop), self.width, dtype=np.int64)

    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        """Pairwise crossover of matched rows; fixed-length position-wise by default."""
        return ops.crossover(rng, a, b, kind, rate)

    @abstractmethod
    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Mutate the genes where ``mask`` is True (mask has the population's shape)."""

    def mutate_rate(
        self, rng: np.random.Generator, pop: np.ndarray, rate: float, probability: float = 1.0
    ) -> np.ndarray:
        """Per-gene mutation: each gene of each eligible row mutates with ``rate``."""
        if rate <= 0 or len(pop) == 0:
            return pop
        mask = ops.sparse_mask(rng, pop.shape, rate)
        mask &= ops.row_mask(rng, len(pop), probability)[:, None]
        mask &= self._valid(pop)
        return self.mutate(rng, pop, mask)

    def mutate_points(self, rng: np.random.Generator, pop: np.ndarray, n: int) -> np.ndarray:
        """Exactly ``n`` point mutations spread uniformly over all genes of the population."""
        if n <= 0 or len(pop) == 0:
            return pop
        rows, cols = ops.point_positions(rng, self.gene_counts(pop), n)
        mask = np.zeros(pop.shape, dtype=bool)
        mask[rows, cols] = True
        return self.mutate(rng, pop, mask)

    def real_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(low, high) of every gene when the genomes are fixed-length real vectors in a
        box (what a continuous optimizer such as CMA-ES needs), else None."""
        return None

    def vary(self, rng: np.random.Generator, pop: np.ndarray) -> np.ndarray:
        """Variation of this genome type beyond crossover and mutation, applied to bred
        children last (variable-length DNA gains and loses genes); none by default, and
        then no random draws, so other spaces' runs are unchanged."""
        return pop

    def _valid(self, pop: np.ndarray) -> np.ndarray:
        """Mask of real (non-padding) genes."""
        return np.ones(pop.shape, dtype=bool)

    @abstractmethod
    def diversity(self, pop: np.ndarray) -> float:
        """A population diversity measure: 0 when all genomes are equal, about 1 (at most a
        small multiple of 1) for a random population."""

    def to_json(self, genome: np.ndarray) -> list[Any]:
        """A JSON-able form of one genome."""
        return [g.item() for g in genome[self._valid(genome[None])[0]]]

    def from_json(self, data: list[Any]) -> np.ndarray:
        row = np.full(self.width, -1, dtype=self.dtype)
        row[: len(data)] = data
        return row



@runtime_checkable
class ExpressedGenes(Protocol):
    """A genome space whose genomes carry genes they do not express (CGP's inactive nodes):
    what a (1+λ)-ES needs to skip children that compute what their parent computes, and to
    mutate until an expressed gene changes. A space without these hooks compares whole
    genomes instead."""

    def phenotype(self, pop: np.ndarray) -> np.ndarray:
        """The genomes with every unexpressed gene blanked: equal rows compute the same."""

    def same_phenotype(self, parent: np.ndarray, kids: np.ndarray) -> np.ndarray:
        """Which ``kids`` (rows) compute exactly what ``parent`` computes."""

    def family(self, rng: np.random.Generator, parent: np.ndarray, n: int, rate: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """The parent (row 0) and ``n`` children by per-gene mutation with ``rate``, and
        which children have its phenotype: the draws and answers of mutating ``n`` copies
        and comparing them, done at once."""

    def mutate_active(self, rng: np.random.Generator, pop: np.ndarray) -> np.ndarray:
        """Mutate each genome until one of its expressed genes has changed."""


def categorical_diversity(pop: np.ndarray, valid: np.ndarray | None = None) -> float:
    """Mean over positions of the fraction of genes that differ from the position's mode.

    A population of clones scores 0. Counted with one scatter-add over the whole array, so it
    is O(N·L) with no Python loop.
    """
    if len(pop) < 2:
        return 0.0
    n, width = pop.shape
    if valid is None:
        valid = np.ones(pop.shape, dtype=bool)
    rows, cols = np.nonzero(valid)
    vals = pop[rows, cols].astype(np.int64)
    if vals.size == 0:
        return 0.0
    vals -= vals.min()
    k = int(vals.max()) + 1
    counts = np.zeros((width, k), dtype=np.int64)
    np.add.at(counts, (cols, vals), 1)
    present = counts.sum(axis=1)
    keep = present >= 2
    if not keep.any():
        return 0.0
    frac = 1.0 - counts[keep].max(axis=1) / present[keep]
    return float(frac.mean())
