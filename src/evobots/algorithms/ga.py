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

from ..genomes import GenomeSpace
from .base import Optimizer, OptimizerSettings
from .selection import ScalingKind, SelectionKind, beats, rank_values, select


class GASettings(OptimizerSettings):
    """The ``[ga]`` config section."""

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
                f"ga.elitism = {self.elitism}: must be smaller than ga.population "
                f"({self.population})"
            )
        if round(self.generation_gap * self.population) < 1:
            # Otherwise every parent survives and no child is ever bred: a run that stands still.
            raise ValueError(
                f"ga.generation_gap = {self.generation_gap}: replaces nobody in a population "
                f"of {self.population}; must be > {0.5 / self.population:.4g}"
            )
        return self


class GA(Optimizer):
    """Ask/tell GA over any :class:`GenomeSpace`.

    ``reevaluate`` (set from the environment, not the config) re-scores survivors each
    generation, for environments that change between generations.
    """

    Settings = GASettings

    def __init__(
        self,
        space: GenomeSpace,
        settings: GASettings,
        rng: np.random.Generator,
        *,
        reevaluate: bool = False,
        initial: np.ndarray | None = None,
    ) -> None:
        self.space = space
        self.s = settings
        self.rng = rng
        self.reevaluate = reevaluate
        self._initial = initial
        self.generation = -1  # index of the last generation told; -1 before the first
        self.evaluations = 0
        self.population: np.ndarray | None = None
        self.fitness: np.ndarray | None = None
        # Where each individual's current fitness was measured: (generation, batch index).
        self.origin: np.ndarray | None = None
        self.best_genome: np.ndarray | None = None
        self.best_fitness = -np.inf
        self.best_origin = (-1, -1)
        self.last_improvement = -1
        self._pending: dict[str, Any] | None = None

    # ------------------------------------------------------------------ ask / tell
    def ask(self) -> np.ndarray:
        """Genomes to evaluate for the next generation (repeated asks return the same)."""
        if self._pending is None:
            self._pending = self._breed()
        return self._pending["asked"]

    def tell(self, fitness: np.ndarray) -> None:
        """Fitness of the genomes returned by :meth:`ask`, in the same order."""
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        p = self._pending
        f = np.asarray(fitness, dtype=np.float64).reshape(-1)
        if f.size != len(p["asked"]):
            raise ValueError(f"expected {len(p['asked'])} fitness values, got {f.size}")
        # Kept as measured (NaN, ±inf too): selection and survival rank them (rank_values).
        gen = self.generation + 1
        pop, fit, origin = p["population"], p["fitness"].copy(), p["origin"].copy()
        fit[p["asked_rows"]] = f
        origin[p["asked_rows"]] = np.stack([np.full(f.size, gen), np.arange(f.size)], axis=1)
        self.population, self.fitness, self.origin = pop, fit, origin
        self.generation = gen
        self.evaluations += f.size
        self._pending = None
        i = int(np.argmax(rank_values(fit)))
        if beats(fit[i], self.best_fitness) or self.best_genome is None:
            if beats(fit[i], self.best_fitness):
                self.last_improvement = gen
            self.best_fitness = float(fit[i])
            self.best_genome = pop[i].copy()
            self.best_origin = (int(origin[i, 0]), int(origin[i, 1]))

    # ------------------------------------------------------------------ termination
    def stop_reason(self) -> str | None:
        """Why the run should stop now, or None to go on (reaching the target is reported
        even when it happens in the last generation)."""
        if self.s.target_fitness is not None and self.best_fitness >= self.s.target_fitness:
            return "target_fitness"
        if self.generation + 1 >= self.s.generations:
            return "generations"
        if self.s.stagnation and self.generation - self.last_improvement >= self.s.stagnation:
            return "stagnation"
        return None

    # ------------------------------------------------------------------ breeding
    def _breed(self) -> dict[str, Any]:
        n = self.s.population
        if self.population is None:
            pop = self._initial if self._initial is not None else self.space.sample(self.rng, n)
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
        fit = self.fitness
        keep = self.survivors()
        n_child = n - keep.size
        children = self.breed_children(n_child)
        pop = np.concatenate([self.population[keep], children])
        fitness = np.concatenate([fit[keep], np.zeros(n_child)])
        origin = np.concatenate([self.origin[keep], np.full((n_child, 2), -1)])
        rows = np.arange(n) if self.reevaluate else np.arange(keep.size, n)
        return {
            "population": pop,
            "fitness": fitness,
            "origin": origin,
            "asked": pop[rows],
            "asked_rows": rows,
        }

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

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """Everything needed to continue exactly where this GA is now, as data: arrays and
        plain values only (the pending ask's arrays too), never an object to pickle."""
        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "population": self.population,
            "fitness": self.fitness,
            "origin": self.origin,
            "best_genome": self.best_genome,
            "best_fitness": self.best_fitness,
            "best_origin": list(self.best_origin),
            "last_improvement": self.last_improvement,
            "rng": self.rng.bit_generator.state,
            "pending": None if self._pending is None else dict(self._pending),
        }

    def load_state(self, st: dict[str, Any]) -> None:
        self.generation = int(st["generation"])
        self.evaluations = int(st["evaluations"])
        self.population = st["population"]
        self.fitness = st["fitness"]
        self.origin = st["origin"]
        self.best_genome = st["best_genome"]
        self.best_fitness = float(st["best_fitness"])
        self.best_origin = (int(st["best_origin"][0]), int(st["best_origin"][1]))
        self.last_improvement = int(st["last_improvement"])
        self.rng.bit_generator.state = st["rng"]
        self._pending = st.get("pending")
