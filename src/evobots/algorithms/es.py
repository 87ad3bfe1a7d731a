"""The (1+λ) evolution strategy of CGP, with neutral drift.

Generation 0 evaluates ``population + 1`` random genomes and keeps the best as the parent.
Every later generation mutates the parent into ``population`` (λ) children; the best child
replaces the parent when it is at least as good (``>=``: neutral drift, which lets CGP's
inactive genes wander, seed 002 2.2.1). Children whose expressed genes equal the parent's
(the genome space's ``phenotype``, when it has one) compute the same as the parent: they
keep its fitness and are not evaluated, so ``evaluations`` counts only real evaluations.

Mutation is per gene with ``mutation_rate`` (``probabilistic``), exactly
``mutation_points`` genes per child (``point``) or Goldman & Punch's ``single-active``:
random genes until one that is expressed changes (CGP genomes only).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from ..genomes import ExpressedGenes, GenomeSpace
from .base import Optimizer, OptimizerSettings, as_is, origin_of
from .es_step import generation
from .selection import rank_values


class ESSettings(OptimizerSettings):
    """The (1+λ)-ES's keys (``[optimizer] kind = "es"``); ``population`` is λ, the
    children per generation."""

    population: int = Field(4, ge=1, le=1_000_000)
    generations: int = Field(10_000, ge=1, le=100_000_000)
    mutation: Literal["probabilistic", "point", "single-active"] = "probabilistic"
    mutation_rate: float = Field(0.05, ge=0.0, le=1.0)
    mutation_points: int = Field(1, ge=1, le=1_000_000)
    #: A child as good as the parent replaces it (CGP's neutral drift); off: only better.
    neutral_drift: bool = True


class ES(Optimizer):
    """(1+λ)-ES over any genome space (an :class:`ExpressedGenes` space such as CGP's
    skips the children that compute what their parent computes)."""

    Settings = ESSettings
    s: ESSettings
    state_fields = {"parent": as_is, "parent_fitness": float, "parent_origin": origin_of}

    def __init__(self, space: GenomeSpace, settings: ESSettings, rng: np.random.Generator, *,
                 reevaluate: bool = False, initial: np.ndarray | None = None) -> None:
        if settings.mutation == "single-active" and not isinstance(space, ExpressedGenes):
            raise ValueError(f"optimizer.mutation = 'single-active' needs CGP genomes, not "
                             f"{type(space).__name__}")
        super().__init__(space, settings, rng, reevaluate=reevaluate, initial=initial)
        self.parent: np.ndarray | None = None
        self.parent_fitness = -np.inf
        self.parent_origin = (-1, -1)

    # ------------------------------------------------------------------ ask
    def _ask(self) -> dict[str, Any]:
        lam = self.s.population
        if self.parent is None:
            pop = self._first(lam + 1)
            return {"population": pop, "asked_rows": np.arange(len(pop)), "asked": pop,
                    "same": np.zeros(len(pop), dtype=bool)}
        pop, same = self._family(lam)
        # Row 0 is the parent: re-scored only when the environment changes under it. (A
        # few rows: their lists are quicker to read than numpy's calls on them.)
        flags = [False, *same.tolist()]
        rows = np.array([0] * self.reevaluate + [i for i, s in enumerate(flags) if i and not s],
                        dtype=np.int64)
        return {"population": pop, "asked_rows": rows, "asked": pop[rows],
                "same": np.array(flags, dtype=bool)}

    def _family(self, lam: int) -> tuple[np.ndarray, np.ndarray]:
        """The parent and ``lam`` mutants of it, and which of those compute what it
        computes. A space that does it all at once for per-gene mutation (CGP's
        ``family``, the same draws and answers) is asked to."""
        assert self.parent is not None
        if isinstance(self.space, ExpressedGenes) and self.s.mutation == "probabilistic":
            pop, same = self.space.family(self.rng, self.parent, lam, self.s.mutation_rate)
            return pop, np.asarray(same, dtype=bool)
        kids = self._mutate(np.repeat(self.parent[None], lam, axis=0))
        return np.concatenate([self.parent[None], kids]), self._same(kids)

    def _same(self, kids: np.ndarray) -> np.ndarray:
        """Which children compute exactly what the parent computes: equal phenotypes
        (found without decoding the children), else equal genomes."""
        assert self.parent is not None
        if isinstance(self.space, ExpressedGenes):
            return np.asarray(self.space.same_phenotype(self.parent, kids), dtype=bool)
        return np.all(kids == self.parent[None], axis=1)

    def _first(self, n: int) -> np.ndarray:
        init = self.initial
        if init is None or len(init) == 0:
            return self.space.sample(self.rng, n)
        if len(init) >= n:
            return init[:n]
        return np.concatenate([init, self.space.sample(self.rng, n - len(init))])

    def _mutate(self, kids: np.ndarray) -> np.ndarray:
        s = self.s
        if s.mutation == "single-active":
            assert isinstance(self.space, ExpressedGenes)
            return self.space.mutate_active(self.rng, kids)
        if s.mutation == "point":
            out = kids.copy()
            for i in range(len(kids)):  # exactly N points per child, not per batch
                out[i] = self.space.mutate_points(self.rng, kids[i : i + 1], s.mutation_points)[0]
            return out
        return self.space.mutate_rate(self.rng, kids, s.mutation_rate)

    # ------------------------------------------------------------------ tell
    def _tell(self, fitness: np.ndarray, proposal: dict[str, Any]) -> None:
        pop = proposal["population"]
        g = generation(len(pop), proposal["asked_rows"], fitness, self.parent_fitness,
                       self.parent_origin, self.generation)
        self.population, self.fitness, self.origin = pop, g.fitness, g.origin
        if self.parent is None:
            # Ties go to the last one, as in drift.
            i = len(pop) - 1 - int(np.argmax(rank_values(g.fitness)[::-1]))
            self._adopt(pop[i], g.fitness[i], g.origin[i])
            return
        if self.reevaluate:
            self.parent_fitness = float(g.fitness[0])
        if g.better or (self.s.neutral_drift and g.tie):
            self._adopt(pop[1 + g.child], g.fitness[1 + g.child], g.origin[1 + g.child])

    def _incumbent(self) -> tuple[np.ndarray, float, tuple[int, int]] | None:
        """The parent: the best so far as the ES sees it (the last of equals, by drift)."""
        assert self.parent is not None
        return self.parent, self.parent_fitness, self.parent_origin

    def _adopt(self, genome: np.ndarray, fitness: float,
               origin: np.ndarray | tuple[int, int]) -> None:
        self.parent = genome.copy()
        self.parent_fitness = float(fitness)
        self.parent_origin = (int(origin[0]), int(origin[1]))
