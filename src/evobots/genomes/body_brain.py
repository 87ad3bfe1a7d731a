"""A body and a brain in one genome: seed 001's creature DNA followed by a CGP graph.

Seed 002 (5.2.2) names evolving the morphology together with the controller (Sims 1994,
Golem) as future work. A row of a :class:`BodyBrainSpace` population is the
:class:`~evobots.genomes.creature.CreatureSpace` row (NaN-padded genes) followed by the
:class:`~evobots.genomes.cgp.CGPSpace` row (its integer genes held as floats, exact below
2**53), so the GA indexes, stacks and checkpoints it as any other population.

Variation is joint, each part by its own operators:

- **mutation**: a per-gene rate reaches the body's values (the creature's step mutation)
  and the brain's genes (CGP's redraws) alike; point mutations spread over both;
- **crossover**: the bodies are cut and spliced as seed 001 does; each child keeps the
  brain of the parent it takes its first genes from (child 1 ``a``'s, child 2 ``b``'s).
  The brain is one graph run once per joint on that joint's own signals, so it drives
  any body: no pairing of a brain with a body can be inconsistent, and the brain that
  rides on a body is the one evolved with its front;
- **structure**: the body grows and shrinks (seed 001's grow and shrink); the brain's
  size is fixed, whatever the joint count.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import operators as ops
from .base import GenomeSpace
from .cgp import CGPSpace
from .creature import GENE_LENGTH, CreatureSpace


@dataclass(frozen=True)
class BodyBrainSpace(GenomeSpace):
    """Creature DNA (``body``) and one CGP graph (``brain``) per row."""

    body: CreatureSpace
    brain: CGPSpace

    @property
    def width(self) -> int:
        return self.body.width + self.brain.width

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.float64)

    @property
    def cut(self) -> int:
        """The first column of the brain."""
        return self.body.width

    def parts(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(bodies as the DNA space keeps them, brains as integer CGP genomes)."""
        pop = np.atleast_2d(pop)
        return pop[:, : self.cut], pop[:, self.cut :].astype(np.int64)

    def join(self, bodies: np.ndarray, brains: np.ndarray) -> np.ndarray:
        return np.concatenate([bodies, brains.astype(np.float64)], axis=1)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        bodies = self.body.sample(rng, n)
        return self.join(bodies, self.brain.sample(rng, n))

    def gene_counts(self, pop: np.ndarray) -> np.ndarray:
        """The body's gene count (its DNA length): the brain's size never changes."""
        return self.body.gene_counts(self.parts(pop)[0])

    def _valid(self, pop: np.ndarray) -> np.ndarray:
        bodies, brains = self.parts(pop)
        return np.concatenate([self.body._valid(bodies), np.ones(brains.shape, bool)], axis=1)

    def mutate(self, rng: np.random.Generator, pop: np.ndarray, mask: np.ndarray) -> np.ndarray:
        bodies, brains = self.parts(pop)
        return self.join(self.body.mutate(rng, bodies, mask[:, : self.cut]),
                         self.brain.mutate(rng, brains, mask[:, self.cut :]))

    def mutate_points(self, rng: np.random.Generator, pop: np.ndarray, n: int) -> np.ndarray:
        """Exactly ``n`` point mutations spread uniformly over the body's values and the
        brain's genes."""
        if n <= 0 or len(pop) == 0:
            return pop
        values = self.body.gene_counts(self.parts(pop)[0]) * GENE_LENGTH
        rows, cols = ops.point_positions(rng, values + self.brain.width, n)
        # A body's values are the first columns of its row; past them, the brain's.
        past = cols >= values[rows]
        cols = np.where(past, self.cut + cols - values[rows], cols)
        mask = np.zeros(np.shape(pop), dtype=bool)
        mask[rows, cols] = True
        return self.mutate(rng, pop, mask)

    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        (ba, ga), (bb, gb) = self.parts(a), self.parts(b)
        c1, c2 = self.body.crossover(rng, ba, bb, kind, rate)
        return self.join(c1, ga), self.join(c2, gb)

    def vary(self, rng: np.random.Generator, pop: np.ndarray) -> np.ndarray:
        if len(pop) == 0:
            return pop
        bodies, brains = self.parts(pop)
        return self.join(self.body.vary(rng, bodies), brains)

    def diversity(self, pop: np.ndarray) -> float:
        """The mean of the bodies' and the brains' diversity."""
        bodies, brains = self.parts(pop)
        return 0.5 * (self.body.diversity(bodies) + self.brain.diversity(brains))

    def to_json(self, genome: np.ndarray) -> list[Any]:
        """``[dna, brain]``: the list of genes (17 floats each) and the CGP genes."""
        body, brain = self.parts(genome)
        return [self.body.to_json(body[0]), [int(g) for g in brain[0]]]

    def from_json(self, data: list[Any]) -> np.ndarray:
        if len(data) != 2:
            raise ValueError("a body-and-brain genome is [dna, brain]")
        body = self.body.from_json(data[0])
        brain = np.asarray(data[1], dtype=np.int64)
        if brain.shape != (self.brain.width,):
            raise ValueError(f"the brain has {brain.size} genes; the graph needs "
                             f"{self.brain.width}")
        return self.join(body[None], brain[None])[0]
