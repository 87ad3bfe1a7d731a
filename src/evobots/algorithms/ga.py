"""The ask/tell genetic algorithm: selection, scaling, De Jong generation gap, elitism.

The GA knows genomes and fitness, nothing of robots. Its whole state (population, fitness,
counters, best-so-far and the bit generator's state) is a plain dict from :meth:`GA.state`,
so a run can be checkpointed after any generation and resumed bit-identically.

One generation, given the evaluated population P of size N:

1. ``n_keep = max(N - round(G·N), elitism)`` parents survive: the ``elitism`` best, then
   the rest drawn uniformly without replacement (De Jong's overlapping populations; G = 1
   with no elitism is the classic generational GA).
2. ``N - n_keep`` children are bred: parents are selected from P, paired, crossed with
   probability ``crossover_rate``, mutated per gene (``mutation_rate``, for a child picked
   with ``mutation_probability``), then ``mutations_per_generation`` point mutations are
   spread over all children's genes (seed 000's "1 mutation in every generation").
3. Children are evaluated (and survivors too when the problem is dynamic).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from .base import Optimizer, OptimizerSettings
from .selection import ScalingKind, SelectionKind, rank_values, select


class GASettings(OptimizerSettings):
    """The GA's keys (``[optimizer] kind = "ga"``)."""

    population: int = Field(100, ge=2, le=10_000_000)
    crossover_rate: float = Field(0.7, ge=0.0, le=1.0)
    crossover: Literal["one_point", "two_point", "uniform"] = "two_point"
    mutation_rate: float = Field(0.01, ge=0.0, le=1.0)
    mutations_per_generation: int = Field(0, ge=0, le=1_000_000_000)
    #: Chance that a child is eligible for per-gene mutation at all (DEAP's mutpb).
    mutation_probability: float = Field(1.0, ge=0.0, le=1.0)
    selection: SelectionKind = "tournament"
    tournament_size: int = Field(3, ge=1, le=10_000_000)
    #: Roulette's fitness scaling: ``linear`` (Goldberg: mean kept, max = scaling_c·mean) or
    #: ``range`` (seed 000: max - min = scaling_range, the worst at 1; docs/seed000.md).
    scaling: ScalingKind = "none"
    scaling_c: float = Field(2.0, ge=1.0, le=100.0)
    scaling_range: float = Field(9.0, gt=0.0, le=1e6, allow_inf_nan=False)
    generation_gap: float = Field(1.0, gt=0.0, le=1.0)
    elitism: int = Field(1, ge=0, le=10_000_000)

    @model_validator(mode="after")
    def _consistent(self) -> GASettings:
        if self.elitism >= self.population:
            raise ValueError(
                f"optimizer.elitism = {self.elitism}: must be smaller than optimizer.population "
                f"({self.population})"
            )
        if round(self.generation_gap * self.population) < 1:
            # Otherwise every parent survives and no child is ever bred: a run that stands still.
            raise ValueError(
                f"optimizer.generation_gap = {self.generation_gap}: replaces nobody in a "
                f"population of {self.population}; must be > {0.5 / self.population:.4g}"
            )
        return self


class GA(Optimizer):
    """Ask/tell GA over any :class:`GenomeSpace`.

    ``reevaluate`` (set from the environment, not the config) re-scores survivors each
    generation, for environments that change between generations.
    """

    Settings = GASettings
    s: GASettings

    def _ask(self) -> dict[str, Any]:
        n = self.s.population
        if self.population is None:
            pop = self.initial if self.initial is not None else self.space.sample(self.rng, n)
            if len(pop) != n:
                raise ValueError(f"initial population has {len(pop)} rows, expected {n}")
            return {
                "population": pop,
                "fitness": np.zeros(n),
                "origin": np.full((n, 2), -1),
                "asked": pop,
                "asked_rows": np.arange(n),
            }
        assert self.fitness is not None and self.origin is not None
        keep = self.survivors()
        n_child = n - keep.size
        children = self.breed_children(n_child)
        pop = np.concatenate([self.population[keep], children])
        fitness = np.concatenate([self.fitness[keep], np.zeros(n_child)])
        origin = np.concatenate([self.origin[keep], np.full((n_child, 2), -1)])
        rows = np.arange(n) if self.reevaluate else np.arange(keep.size, n)
        return {
            "population": pop,
            "fitness": fitness,
            "origin": origin,
            "asked": pop[rows],
            "asked_rows": rows,
        }

    def _tell(self, fitness: np.ndarray, proposal: dict[str, Any]) -> None:
        # Kept as measured (NaN, ±inf too): selection and survival rank them (rank_values).
        fit, origin = proposal["fitness"].copy(), proposal["origin"].copy()
        rows = proposal["asked_rows"]
        fit[rows] = fitness
        origin[rows] = np.stack([np.full(fitness.size, self.generation),
                                 np.arange(fitness.size)], axis=1)
        self.population, self.fitness, self.origin = proposal["population"], fit, origin

    def n_survivors(self) -> int:
        n = self.s.population
        return min(n, max(n - int(round(self.s.generation_gap * n)), self.s.elitism))

    def survivors(self) -> np.ndarray:
        """Indices of the parents kept: the elite first, then uniformly drawn others."""
        assert self.fitness is not None
        n_keep = self.n_survivors()
        if n_keep == 0:  # the classic generational GA: nothing to rank or draw
            return np.zeros(0, dtype=np.intp)
        order = np.argsort(-rank_values(self.fitness), kind="stable")
        elite = order[: self.s.elitism]
        rest = order[self.s.elitism :]
        extra = n_keep - elite.size
        if extra > 0:
            rest = np.sort(self.rng.choice(rest, size=extra, replace=False))
            return np.concatenate([elite, rest])
        return elite[:n_keep]

    def breed_children(self, n_child: int) -> np.ndarray:
        """Select, cross and mutate ``n_child`` new genomes from the current population."""
        assert self.population is not None and self.fitness is not None
        if n_child <= 0:
            return self.population[:0]
        s = self.s
        n_pairs = (n_child + 1) // 2
        idx = select(
            self.rng,
            self.fitness,
            2 * n_pairs,
            s.selection,
            tournament_size=s.tournament_size,
            scaling=s.scaling,
            scaling_c=s.scaling_c,
            scaling_range=s.scaling_range,
        )
        a, b = self.population[idx[0::2]], self.population[idx[1::2]]
        c1, c2 = self.space.crossover(self.rng, a, b, s.crossover, s.crossover_rate)
        # Interleave so that truncating an odd count drops one child, not a whole side.
        kids = np.empty((2 * n_pairs, self.population.shape[1]), dtype=self.population.dtype)
        kids[0::2], kids[1::2] = c1, c2
        kids = kids[:n_child]
        kids = self.space.mutate_rate(self.rng, kids, s.mutation_rate, s.mutation_probability)
        kids = self.space.mutate_points(self.rng, kids, s.mutations_per_generation)
        return self.space.vary(self.rng, kids)
