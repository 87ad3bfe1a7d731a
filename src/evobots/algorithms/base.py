"""The optimizer contract: a template whose subclasses write only their algorithm.

An optimizer proposes genomes (:meth:`Optimizer.ask`), takes their fitness
(:meth:`Optimizer.tell`), and keeps everything it needs to go on in :meth:`Optimizer.state`,
a plain dict including its bit generator, so a run resumes bit-identically after a kill.
That state is data: numpy arrays (of numbers or booleans) and plain values (numbers,
strings, None, lists, dicts with string keys; the bit generator's ``state`` dict), which a
checkpoint stores as JSON and ``.npy`` arrays (:mod:`evobots.runs.statedata`) and reads
back without unpickling anything.

The base owns what every optimizer shares, in the style of evosax and EvoTorch: the
generation and evaluation counters, the best so far and where it was measured, the
stopping rules (``generations``, ``target_fitness``, ``stagnation``), the checks on call
order and batch size, and :meth:`~Optimizer.state` / :meth:`~Optimizer.load_state`. A
subclass writes:

- ``_ask()``: the genomes to score next (an array), or a dict of arrays and plain values
  whose ``"asked"`` entry is that array (what it needs again in ``_tell``);
- ``_tell(fitness, proposal)``: update itself from the fitness of ``proposal["asked"]``
  (the generation being told is :attr:`~Optimizer.generation`). The base has already set
  :attr:`~Optimizer.population` to the genomes asked, :attr:`~Optimizer.fitness` to theirs
  and :attr:`~Optimizer.origin` to where they were measured; an optimizer that keeps
  others (survivors, a parent) sets them to its whole population;
- ``state_fields``: the names of its own attributes to checkpoint, each with the function
  that turns a value read back from data into the attribute (``float``, :func:`origin_of`,
  :func:`as_is`);
- optionally ``_incumbent()`` (which individual is its best now) and ``_stop_reason()``
  (its own stopping rules).

A quality-diversity optimizer sets ``needs_measures``: it is built with the measure space
the environment computes (``measure_space``: dimension names and ranges) and reads each
batch's behaviour measures from :attr:`~Optimizer.measures` in ``_tell``. Columns it adds
to the history (coverage, QD-score) are named in ``history_columns`` and computed by
:meth:`~Optimizer.metrics`.

It knows genome spaces and fitness, nothing of robots or run directories. Optimizers are
registered by name (:data:`evobots.registry.OPTIMIZERS`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ..genomes import GenomeSpace
from ..settings import Section
from .selection import beats, rank_values


class OptimizerSettings(Section):
    """The keys every optimizer has: how many to evaluate, and when to stop."""

    population: int = Field(100, ge=1, le=10_000_000)
    generations: int = Field(50, ge=1, le=100_000_000)
    target_fitness: float | None = Field(None, allow_inf_nan=False)
    #: Stop after this many generations without a new best (0 or unset: never).
    stagnation: int | None = Field(None, ge=0, le=100_000_000)


def as_is(value: Any) -> Any:
    """A state field kept as it was read (arrays, None, plain values)."""
    return value


def origin_of(value: Any) -> tuple[int, int]:
    """A (generation, index) pair, which data gives back as a list."""
    return int(value[0]), int(value[1])


#: The fields the base checkpoints, in the order they are written.
_BASE_FIELDS: dict[str, Callable[[Any], Any]] = {
    "generation": int,
    "evaluations": int,
    "population": as_is,
    "fitness": as_is,
    "origin": as_is,
    "best_genome": as_is,
    "best_fitness": float,
    "best_origin": origin_of,
    "last_improvement": int,
}


class Optimizer(ABC):
    """Ask/tell search over a :class:`GenomeSpace`.

    ``settings`` is the optimizer's config section (its ``Settings``), ``rng`` its only
    source of randomness. ``reevaluate`` (set from the environment, not the config) asks
    an optimizer that keeps survivors to re-score them each generation, for environments
    that change between generations; ``initial`` is generation 0 when the environment
    seeds it.
    """

    #: Set by the registry: the name of this optimizer.
    registered_name: ClassVar[str] = ""
    Settings: ClassVar[type[OptimizerSettings]] = OptimizerSettings
    #: The subclass's own checkpointed attributes: name -> how to read it back from data.
    state_fields: ClassVar[Mapping[str, Callable[[Any], Any]]] = {}
    #: True for an optimizer that maps behaviour measures (it is told them with fitness).
    needs_measures: ClassVar[bool] = False
    #: The history columns this optimizer adds, after the shared ones (see :meth:`metrics`).
    history_columns: ClassVar[tuple[str, ...]] = ()

    space: GenomeSpace
    s: Any
    rng: np.random.Generator
    reevaluate: bool
    #: Index of the last generation told; -1 before the first.
    generation: int
    evaluations: int
    #: The current population, its fitness and where each fitness was measured
    #: (generation, index in that generation's batch); None before the first tell.
    population: np.ndarray | None
    fitness: np.ndarray | None
    origin: np.ndarray | None
    best_genome: np.ndarray | None
    best_fitness: float
    best_origin: tuple[int, int]
    #: The generation of the last new best (-1 before any).
    last_improvement: int
    #: The behaviour measures of the genomes being told (one row each), during ``_tell``;
    #: None when the environment computes none.
    measures: np.ndarray | None
    #: Their labels (cheats, failures) as bits of the environment's label names, during
    #: ``_tell``; None when not told.
    labels: np.ndarray | None

    def __init__(self, space: GenomeSpace, settings: Any, rng: np.random.Generator, *,
                 reevaluate: bool = False, initial: np.ndarray | None = None) -> None:
        self.space = space
        self.s = settings
        self.rng = rng
        self.reevaluate = reevaluate
        self._initial = initial
        self.generation = -1
        self.evaluations = 0
        self.population = self.fitness = self.origin = None
        self.best_genome = None
        self.best_fitness = -np.inf
        self.best_origin = (-1, -1)
        self.last_improvement = -1
        self.measures = self.labels = None
        self._pending: dict[str, Any] | None = None

    @property
    def initial(self) -> np.ndarray | None:
        """The environment's own generation 0, when it seeds one."""
        return self._initial

    # ------------------------------------------------------------------ what subclasses write
    @abstractmethod
    def _ask(self) -> np.ndarray | dict[str, Any]:
        """The next genomes to score, or a dict whose ``"asked"`` entry they are."""

    @abstractmethod
    def _tell(self, fitness: np.ndarray, proposal: dict[str, Any]) -> None:
        """Learn from ``fitness`` (float64, one per row of ``proposal["asked"]``, kept as
        measured: NaN and ±inf included); set ``population``, ``fitness`` and ``origin``
        where the population is more than the genomes asked."""

    def _incumbent(self) -> tuple[np.ndarray, float, tuple[int, int]] | None:
        """This optimizer's best individual after a tell: (genome, fitness, origin). By
        default the best of :attr:`population` (NaN ranked lowest, the first of ties)."""
        if self.population is None or self.fitness is None or self.origin is None:
            return None
        i = int(np.argmax(rank_values(self.fitness)))
        return self.population[i], float(self.fitness[i]), origin_of(self.origin[i])

    def _stop_reason(self) -> str | None:
        """A stopping rule of the subclass's own (checked after the shared ones)."""
        return None

    def metrics(self) -> dict[str, float]:
        """The values of :attr:`history_columns` after the last tell."""
        return {}

    def archive_data(self) -> dict[str, np.ndarray] | None:
        """A map of elites as named arrays (the run's ``archive.npz``), for an optimizer
        that keeps one; None for the others."""
        return None

    # ------------------------------------------------------------------ ask / tell
    def ask(self) -> np.ndarray:
        """Genomes to evaluate next (asking again before telling returns the same)."""
        if self._pending is None:
            proposal = self._ask()
            self._pending = (dict(proposal) if isinstance(proposal, dict)
                             else {"asked": np.asarray(proposal)})
        asked: np.ndarray = self._pending["asked"]
        return asked

    def tell(self, fitness: np.ndarray, measures: np.ndarray | None = None,
             labels: np.ndarray | None = None) -> None:
        """Fitness of the genomes of the last :meth:`ask`, in the same order, their
        behaviour measures (one row each) where the environment computes them, and their
        labels as bits (see :func:`evobots.problem.label_bits`) where known."""
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        proposal = self._pending
        f = np.asarray(fitness, dtype=np.float64).reshape(-1)
        if f.size != len(proposal["asked"]):
            raise ValueError(f"expected {len(proposal['asked'])} fitness values, got {f.size}")
        if measures is not None:
            measures = np.asarray(measures, dtype=np.float64).reshape(f.size, -1)
        elif self.needs_measures:
            raise ValueError(f"{self.registered_name or type(self).__name__} needs the "
                             "behaviour measures of every batch told")
        self.measures = measures
        self.labels = None if labels is None else np.asarray(labels, np.int64).reshape(f.size)
        self.generation += 1
        self.evaluations += f.size
        self._pending = None
        self.population, self.fitness = proposal["asked"], f
        self.origin = np.stack([np.full(f.size, self.generation), np.arange(f.size)], axis=1)
        self._tell(f, proposal)
        best = self._incumbent()
        if best is None:
            return
        genome, value, where = best
        if beats(value, self.best_fitness) or self.best_genome is None:
            if beats(value, self.best_fitness):
                self.last_improvement = self.generation
            self.best_fitness = float(value)
            self.best_genome = genome.copy()
            self.best_origin = where

    # ------------------------------------------------------------------ termination
    def stop_reason(self) -> str | None:
        """Why the search should stop now, or None to go on (reaching the target is
        reported even when it happens in the last generation)."""
        s = self.s
        if s.target_fitness is not None and self.best_fitness >= s.target_fitness:
            return "target_fitness"
        if self.generation + 1 >= s.generations:
            return "generations"
        if s.stagnation and self.generation - self.last_improvement >= s.stagnation:
            return "stagnation"
        return self._stop_reason()

    @property
    def done(self) -> bool:
        return self.generation >= 0 and self.stop_reason() is not None

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """Everything needed to continue exactly from here, as data: arrays and plain
        values only (the pending ask's too), never an object that would need pickling."""
        out: dict[str, Any] = {}
        for name in (*_BASE_FIELDS, *self.state_fields):
            value = getattr(self, name)
            out[name] = list(value) if isinstance(value, tuple) else value
        out["rng"] = self.rng.bit_generator.state
        out["pending"] = None if self._pending is None else dict(self._pending)
        return out

    def load_state(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state`, also one read back from data (tuples then come
        back as lists)."""
        for name, read in (*_BASE_FIELDS.items(), *self.state_fields.items()):
            setattr(self, name, read(state[name]))
        self.rng.bit_generator.state = state["rng"]
        self._pending = state.get("pending")
