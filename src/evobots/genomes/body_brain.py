"""A body and a brain in one genome: seed 001's creature DNA followed by a CGP graph.

Seed 002 (5.2.2) names evolving the morphology together with the controller (Sims 1994,
Golem) as future work. A row of a :class:`BodyBrainSpace` population is the
:class:`~evobots.genomes.creature.CreatureSpace` row (NaN-padded genes) followed by the
:class:`~evobots.genomes.cgp.CGPSpace` row (its integer genes held as floats), a
:class:`~evobots.genomes.pair.PairSpace`.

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

import numpy as np

from . import operators as ops
from .cgp import CGPSpace
from .creature import CreatureSpace
from .pair import PairSpace


@dataclass(frozen=True)
class BodyBrainSpace(PairSpace):
    """Creature DNA (``first``, the body) and one CGP graph (``second``, the brain)."""

    first: CreatureSpace
    second: CGPSpace

    def crossover(self, rng: np.random.Generator, a: np.ndarray, b: np.ndarray,
                  kind: ops.CrossoverKind, rate: float) -> tuple[np.ndarray, np.ndarray]:
        (ba, ga), (bb, gb) = self.parts(a), self.parts(b)
        c1, c2 = self.first.crossover(rng, ba, bb, kind, rate)
        return self.join(c1, ga), self.join(c2, gb)

    def gene_counts(self, pop: np.ndarray) -> np.ndarray:
        """The body's gene count (its DNA length): the brain's size never changes."""
        return self.first.gene_counts(self.parts(pop)[0])
