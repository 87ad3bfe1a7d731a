"""The optimizer interface: ask/tell with explicit state, in the style of pyribs and evosax.

An optimizer proposes genomes (:meth:`Optimizer.ask`), takes their fitness
(:meth:`Optimizer.tell`), and keeps everything it needs to go on in :meth:`Optimizer.state`,
a plain dict including its bit generator, so a run resumes bit-identically after a kill.
That state is data: numpy arrays (of numbers or booleans) and plain values (numbers,
strings, None, lists, dicts with string keys; the bit generator's ``state`` dict), which a
checkpoint stores as JSON and ``.npy`` arrays (:mod:`evobots.runs.statedata`) and reads
back without unpickling anything. It knows genome spaces and fitness, nothing of robots or
run directories. Optimizers are
registered by name (:data:`evobots.registry.OPTIMIZERS`) and their settings are the config
section of that name (``[ga]``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ..genomes import GenomeSpace
from ..settings import Section


class OptimizerSettings(Section):
    """The keys every optimizer has: how many to evaluate, and when to stop."""

    population: int = Field(100, ge=1, le=10_000_000)
    generations: int = Field(50, ge=1, le=100_000_000)
    target_fitness: float | None = Field(None, allow_inf_nan=False)
    #: Stop after this many generations without a new best (0 or unset: never).
    stagnation: int | None = Field(None, ge=0, le=100_000_000)


class Optimizer(ABC):
    """Ask/tell search over a :class:`GenomeSpace`.

    ``reevaluate`` (set from the environment, not the config) re-scores survivors each
    generation, for environments that change between generations; ``initial`` is
    generation 0 when the environment seeds it.
    """

    #: Set by the registry: the name (and config section) of this optimizer.
    registered_name: ClassVar[str] = ""
    Settings: ClassVar[type[OptimizerSettings]]

    space: GenomeSpace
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

    @abstractmethod
    def __init__(self, space: GenomeSpace, settings: Any, rng: np.random.Generator, *,
                 reevaluate: bool = False, initial: np.ndarray | None = None) -> None: ...

    @abstractmethod
    def ask(self) -> np.ndarray:
        """Genomes to evaluate next (asking again before telling returns the same)."""

    @abstractmethod
    def tell(self, fitness: np.ndarray) -> None:
        """Fitness of the genomes of the last :meth:`ask`, in the same order."""

    @abstractmethod
    def stop_reason(self) -> str | None:
        """Why the search should stop now, or None to go on."""

    @property
    def done(self) -> bool:
        return self.generation >= 0 and self.stop_reason() is not None

    @abstractmethod
    def state(self) -> dict[str, Any]:
        """Everything needed to continue exactly from here, as data: arrays and plain
        values only, never an object that would need pickling."""

    @abstractmethod
    def load_state(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state`, also one read back from data (tuples then come
        back as lists)."""
