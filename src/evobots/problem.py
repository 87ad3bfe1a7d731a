"""The problem interface: a task owns its genome space, its evaluation and its outputs.

Evaluators and the run loop only see this interface; algorithms only see the genome space.
A task is pickled once into every worker process, so keep compiled engine models in caches
that ``__getstate__`` drops and rebuilds lazily.

Every individual's randomness comes from its evaluation key ``(run seed, generation, index)``
through :func:`rng_for`, so results never depend on worker count, chunking or scheduling.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel

from .genomes import GenomeSpace
from .settings import NoSettings


@dataclass
class EvalResult:
    """Fitness of a batch, plus optional per-individual details (distance, labels, ...)."""

    fitness: np.ndarray
    info: list[dict[str, Any]] | None = None

    def __post_init__(self) -> None:
        self.fitness = np.asarray(self.fitness, dtype=np.float64)

    @staticmethod
    def concat(parts: list[EvalResult]) -> EvalResult:
        fit = np.concatenate([p.fitness for p in parts]) if parts else np.zeros(0)
        if any(p.info is None for p in parts):
            return EvalResult(fit, None)
        info: list[dict[str, Any]] = []
        for p in parts:
            assert p.info is not None
            info.extend(p.info)
        return EvalResult(fit, info)


def eval_keys(seed: int, generation: int, n: int, start: int = 0) -> np.ndarray:
    """Evaluation keys (seed, generation, index) for a batch of ``n`` individuals."""
    keys = np.empty((n, 3), dtype=np.int64)
    keys[:, 0] = seed
    keys[:, 1] = generation
    keys[:, 2] = np.arange(start, start + n)
    return keys


def rng_for(key: np.ndarray | tuple[int, int, int], stream: int = 0) -> np.random.Generator:
    """The evaluation RNG of one individual; ``stream`` separates independent uses."""
    k = [int(x) for x in key]
    return np.random.default_rng(np.random.SeedSequence([*k, stream]))


@dataclass
class Champion:
    """The best individual of a run, as handed to a task to write its outputs."""

    genome: np.ndarray
    fitness: float
    generation: int
    index: int
    key: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)


class Task(ABC):
    """A problem to evolve solutions for. Subclasses set ``name`` and ``Settings``.

    ``Settings`` is a pydantic model whose fields are the task's own config sections, for
    example ``light: LightSettings`` gives the keys ``light.mode`` and so on.
    """

    name: ClassVar[str]
    Settings: ClassVar[type[BaseModel]] = NoSettings
    #: True when a genome's fitness may change between generations (a moving light): the
    #: GA then re-evaluates survivors instead of trusting their old fitness.
    dynamic: ClassVar[bool] = False

    def __init__(self, settings: Any, seed: int) -> None:
        # The whole validated run config: the task reads its own sections from it.
        self.settings: Any = settings
        self.seed = seed

    @property
    @abstractmethod
    def space(self) -> GenomeSpace:
        """The genome space evolved for this task."""

    @abstractmethod
    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        """Fitness of each row of ``genomes`` (higher is better); ``keys[i]`` seeds row i.

        Must be a pure function of (genome, key), so that any split of the batch gives the
        same results. A simulation that blows up gives that individual a low fitness and an
        ``unstable`` label; it never raises.
        """

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Generation 0; random unless the task's settings seed it."""
        return self.space.sample(rng, n)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        """A human-readable phenotype of one genome, for best.json."""
        return {}

    def write_outputs(self, run_dir: Path, champion: Champion, quiet: bool = False) -> list[Path]:
        """Write task-specific outputs (paths, programs, videos) into the run directory."""
        return []

    #: Formats accepted by ``evobots export RUN_DIR --format F``.
    export_formats: ClassVar[tuple[str, ...]] = ()

    def export(self, champion: Champion, fmt: str, out: Path) -> Path:
        """Write the champion in an external format (a robot program, a model file)."""
        raise NotImplementedError(fmt)

    def close(self) -> None:  # noqa: B027 - optional hook, most tasks hold nothing
        """Release engine resources (thread pools, renderers)."""
