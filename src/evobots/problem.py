"""The environment interface: where a phenotype is evaluated and how it is scored.

An environment (EvoTorch's "problem": it owns evaluation) declares its config sections, the
genome space it evolves (its own, or the one of the controller encoding it drives), scores
batches of genomes and hands back its outputs: data files it writes itself and artifacts
(:mod:`evobots.artifacts`) that report/ renders. Evaluators and the run loop only see this
interface; optimizers only see the genome space. Worker processes build their own
environment from plain config data (:func:`build_environment`, never a pickled instance),
so engine models live in lazy caches.

Every individual's randomness comes from its evaluation key ``(run seed, generation, index)``
through :func:`rng_for` (:mod:`evobots.keys`), so results never depend on worker count,
chunking or scheduling.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel

from .artifacts import Artifact, Output
from .config import validate
from .genomes import GenomeSpace
from .keys import eval_keys as eval_keys
from .keys import rng_for as rng_for
from .registry import CONTROLLERS, ENVIRONMENTS
from .settings import NoSettings

if TYPE_CHECKING:
    from .controllers.base import ControllerIO, Encoding


@dataclass
class EvalResult:
    """Fitness of a batch, plus optional per-individual details (distance, labels, ...) and
    behaviour measures (``measures[i]``: row i's point in the measure space the config
    picked, from the same rollout as its fitness; None when it picked none)."""

    fitness: np.ndarray
    info: list[dict[str, Any]] | None = None
    measures: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.fitness = np.asarray(self.fitness, dtype=np.float64)
        if self.measures is not None:
            self.measures = np.asarray(self.measures, dtype=np.float64).reshape(
                self.fitness.size, -1)

    @staticmethod
    def concat(parts: list[EvalResult]) -> EvalResult:
        fit = np.concatenate([p.fitness for p in parts]) if parts else np.zeros(0)
        measures = (np.concatenate([p.measures for p in parts])
                    if parts and all(p.measures is not None for p in parts) else None)
        if any(p.info is None for p in parts):
            return EvalResult(fit, None, measures)
        info: list[dict[str, Any]] = []
        for p in parts:
            assert p.info is not None
            info.extend(p.info)
        return EvalResult(fit, info, measures)

    def over_draws(self, k: int) -> EvalResult:
        """One row per ``k`` consecutive rows (one individual's k independent draws of its
        evaluation): the mean fitness and measures; its info is its first draw's with
        every float field averaged, the labels of any draw, and ``draws``, each draw's
        fitness."""
        n = self.fitness.size // k
        fit = self.fitness.reshape(n, k)
        measures = (None if self.measures is None
                    else self.measures.reshape(n, k, -1).mean(axis=1))
        info: list[dict[str, Any]] | None = None
        if self.info is not None:
            info = []
            for i in range(n):
                rows = self.info[i * k:(i + 1) * k]
                merged = dict(rows[0])
                for key, value in rows[0].items():
                    if isinstance(value, float):
                        merged[key] = round(float(np.mean([r[key] for r in rows])), 6)
                labels = [lb for r in rows for lb in r.get("labels") or ()]
                if labels or "labels" in merged:
                    merged["labels"] = list(dict.fromkeys(labels))
                merged["draws"] = [round(float(f), 6) for f in fit[i]]
                info.append(merged)
        return EvalResult(fit.mean(axis=1), info, measures)


def label_bits(info: list[dict[str, Any]] | None, names: Sequence[str], n: int) -> np.ndarray:
    """Each individual's labels (``info[i]["labels"]``) as bits of ``names`` (bit k:
    ``names[k]``), int64; 0 where there are none."""
    bits = np.zeros(n, dtype=np.int64)
    if not info or not names:
        return bits
    where = {name: 1 << k for k, name in enumerate(names)}
    for i, d in enumerate(info):
        for label in d.get("labels") or ():
            bits[i] |= where.get(label, 0)
    return bits


@dataclass(frozen=True)
class Measure:
    """A behaviour measure an environment can compute: the names of its dimensions and the
    range each usually spans (a QD archive's bounds unless the optimizer sets its own)."""

    dims: tuple[str, ...]
    ranges: tuple[tuple[float, float], ...]
    doc: str = ""

    def __post_init__(self) -> None:
        if len(self.dims) != len(self.ranges):
            raise ValueError("a Measure needs one range per dimension")


@dataclass
class Champion:
    """The best individual of a run: its genome, fitness, where it was measured (generation,
    index in that batch) and its evaluation key; ``info``: details of its evaluation
    (distance, cheat labels...); ``phenotype``: what its genome decodes to, as a finished
    run's best.json keeps it."""

    genome: np.ndarray
    fitness: float
    generation: int
    index: int
    key: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)
    phenotype: dict[str, Any] = field(default_factory=dict)


class Environment(ABC):
    """Where genomes are scored. Subclasses set ``Settings`` and are registered by name
    (:data:`evobots.registry.ENVIRONMENTS`).

    ``Settings`` is a pydantic model whose fields are the environment's own config sections,
    for example ``light: LightSettings`` gives the keys ``light.mode`` and so on. An
    environment that drives a controller lists the controller kinds it accepts in
    ``controllers`` (``("*",)``: any registered one); the config's ``[controller]`` section
    then picks one by ``kind``, and :attr:`encoding` turns genomes into that controller.
    """

    #: Set by the registry: the name this environment was registered under.
    registered_name: ClassVar[str] = ""
    Settings: ClassVar[type[BaseModel]] = NoSettings
    #: Controller kinds this environment can drive; empty: it takes no ``[controller]``.
    controllers: ClassVar[tuple[str, ...]] = ()
    #: The controller kind used when the config names none.
    default_controller: ClassVar[str | None] = None
    #: Sections and keys of this environment renamed since (old dotted key -> new): a
    #: config of the earlier form is translated on read (:func:`evobots.config.upgrade`).
    renamed: ClassVar[dict[str, str]] = {}
    #: True when a genome's fitness may change between generations (a moving light): the
    #: optimizer then re-evaluates survivors instead of trusting their old fitness.
    dynamic: ClassVar[bool] = False
    #: Formats accepted by ``evobots export RUN_DIR --format F``.
    export_formats: ClassVar[tuple[str, ...]] = ()
    #: Whether ``evaluate`` depends on the run's seed (a rock layout drawn from it), not
    #: only on the settings and each individual's key. False lets the runs of one sweep
    #: cell share one environment and be scored in one batch (evobots.runs.lockstep).
    seeded: ClassVar[bool] = True
    #: The behaviour measures this environment computes, by name; ``[environment]
    #: measures`` picks some, and :meth:`evaluate` then returns them with the fitness.
    measures: ClassVar[dict[str, Measure]] = {}
    #: The labels its evaluations may give (``info["labels"]``: cheats, failures), in a
    #: fixed order: a map keeps each elite's as bits of this tuple.
    label_names: ClassVar[tuple[str, ...]] = ()

    def __init__(self, settings: Any, seed: int) -> None:
        # The whole validated run config: the environment reads its own sections from it.
        self.settings: Any = settings
        self.seed = seed
        self._encoding: Encoding | None = None
        #: The plain config data this environment was built from and the parts it names
        #: (``{kind: name}``), set by :func:`build_environment`: what a worker process
        #: builds its own from. Empty for one made by hand.
        self.data: dict[str, Any] = {}
        self.parts: dict[str, str] = {}

    # ------------------------------------------------------------------ measures
    @property
    def measure_names(self) -> list[str]:
        """The measures the config picked (``[environment] measures``), in order."""
        section = getattr(self.settings, "environment", None)
        return list(getattr(section, "measures", None) or [])

    def measure_space(self) -> tuple[list[str], np.ndarray]:
        """The picked measures' dimensions, named ``measure.dim`` (``duty-factor.FL``), and
        their (low, high) ranges, one row per dimension."""
        names: list[str] = []
        ranges: list[tuple[float, float]] = []
        for m in self.measure_names:
            spec = type(self).measures[m]
            names += [f"{m}.{d}" if d else m for d in spec.dims]
            ranges += spec.ranges
        return names, np.array(ranges, dtype=np.float64).reshape(-1, 2)

    # ------------------------------------------------------------------ genome
    def controller_io(self) -> ControllerIO:
        """The inputs and outputs a controller of this environment has."""
        raise NotImplementedError(f"{type(self).__name__} drives no controller")

    @property
    def encoding(self) -> Encoding:
        """The controller encoding picked by ``[controller] kind`` (built once)."""
        if self._encoding is None:
            section = self.settings.controller
            self._encoding = CONTROLLERS.get(section.kind)(section, self.controller_io())
        return self._encoding

    @property
    def space(self) -> GenomeSpace:
        """The genome space evolved here: by default the controller encoding's."""
        return self.encoding.space

    @abstractmethod
    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        """Fitness of each row of ``genomes`` (higher is better); ``keys[i]`` seeds row i.

        Must be a pure function of (genome, key), so that any split of the batch gives the
        same results. A simulation that blows up gives that individual a low fitness and an
        ``unstable`` label; it never raises.
        """

    @property
    def drives_controller(self) -> bool:
        """Whether this run has a ``[controller]`` (an environment whose controller is
        optional, ``default_controller`` None, may run without one)."""
        return bool(self.controllers) and getattr(self.settings, "controller", None) is not None

    def controller_genome(self, genome: np.ndarray) -> np.ndarray:
        """The part of a genome the controller encoding reads: all of it, unless the
        genome carries more (a creature's body before its brain)."""
        return genome

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Generation 0; random (or as its controller encoding starts) unless the
        environment's settings seed it."""
        if self.drives_controller:
            return self.encoding.initial_population(rng, n)
        return self.space.sample(rng, n)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        """A human-readable phenotype of one genome, for best.json."""
        if self.drives_controller:
            return self.encoding.decode(self.controller_genome(genome))
        return {}

    def write_outputs(self, run_dir: Path, champion: Champion,
                      quiet: bool = False) -> Sequence[Output]:
        """The champion's outputs, in order: data files written here into ``run_dir``
        (robot.json, replay.npz) and artifacts for report/ to render there (a replay's
        video, the paths on a field, a program). ``quiet``: kept for environments that
        render files of their own and say what is slow."""
        return []

    def elite_outputs(self, run_dir: Path, elites: Sequence[tuple[int, Champion]],
                      videos: int = 0) -> Sequence[Output]:
        """A map's gallery: outputs of the elites given as (number, champion), the first
        ``videos`` of them filmed (physics environments replay them into ``elites/``);
        none by default."""
        return []

    def controller_outputs(self, champion: Champion) -> list[Artifact]:
        """What the champion's controller shows of itself (a CGP graph: its diagram and
        code), as artifacts."""
        if not self.drives_controller:
            return []
        return self.encoding.artifacts(self.controller_genome(champion.genome),
                                       self._note(champion))

    def _note(self, champion: Champion) -> str:
        """Where an exported controller came from, for its header comment."""
        return (f"evobots {self.registered_name}: seed {self.seed}, fitness "
                f"{champion.fitness:g}, generation {champion.generation}")

    def formats(self) -> tuple[str, ...]:
        """What ``evobots export --format`` can write: the environment's own formats (a
        model file, a robot program) and its controller's (code for a real robot)."""
        own = type(self).export_formats
        return own + (self.encoding.export_formats if self.drives_controller else ())

    def export(self, champion: Champion, fmt: str, out: Path) -> Path | Artifact:
        """The champion in an external format: a file written here (a model file) and its
        path, or the artifact report/ renders in ``fmt`` to ``out`` (a program); here the
        controller's formats."""
        if not self.drives_controller or fmt not in self.encoding.export_formats:
            raise NotImplementedError(fmt)
        for artifact in self.encoding.artifacts(self.controller_genome(champion.genome),
                                                self._note(champion)):
            if fmt in artifact.formats:
                return artifact
        raise NotImplementedError(fmt)

    def require(self) -> None:  # noqa: B027 - optional hook, most need nothing optional
        """Raise a one-line :class:`~evobots.errors.UserError` when this install lacks an
        optional package the settings need (an engine's extra). The runner asks before a
        run writes a file or starts a worker; reading a run never asks."""

    def close(self) -> None:  # noqa: B027 - optional hook, most environments hold nothing
        """Release engine resources (thread pools, renderers)."""


def build_environment(data: dict[str, Any], source: str = "config") -> Environment:
    """The environment that plain config data names, validated (errors are blamed on
    ``source``) and built from its registered class; a worker process builds its own this
    way from :attr:`Environment.data` once it has registered the parts."""
    return environment_for(validate(data, source), data)


def environment_for(config: Any, data: dict[str, Any] | None = None) -> Environment:
    """The environment a validated config names (``data``: the plain data it was validated
    from, else the config's own)."""
    env: Environment = ENVIRONMENTS.get(config.environment.kind)(config, config.seed)
    env.data = data if data is not None else config.model_dump(mode="json")
    env.parts = config.parts()
    return env
