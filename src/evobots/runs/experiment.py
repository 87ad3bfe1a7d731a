"""An experiment assembled from its parts, and one generation of evolution without any I/O.

:func:`assemble` builds the parts a config names (the environment, with its controller
encoding, and the optimizer) from the registries; :class:`Experiment` steps them: ask,
evaluate, tell. The run directory, the checkpoint and the plots are the
:class:`~evobots.runs.run_loop.RunLoop`'s; tests, benchmarks and the Python API step an
experiment directly.

The optimizer's randomness comes from the run seed (:func:`run_seed_sequences`) and every
evaluation's from its key, so an experiment is a pure function of its config.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..algorithms import Optimizer, rank_values
from ..config import BaseConfig
from ..errors import UserError
from ..problem import Champion, Environment, EvalResult, environment_for, eval_keys, label_bits
from ..registry import OPTIMIZERS
from .generation_stats import fitness_stats, nan_count

#: Separates the optimizer's random stream from anything else seeded by the run.
GA_STREAM = 0x6A

Evaluate = Callable[[np.ndarray, np.ndarray], EvalResult]


def run_seed_sequences(seed: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """The seeds of the optimizer's own stream and of generation 0's sampling.

    They go in ``spawn_key``, not in the entropy list: SeedSequence pads a short entropy list
    with zeros, so ``[seed, s]``, ``[seed, s, 0]`` and the evaluation key
    ``[seed, s, 0, 0]`` of :func:`evobots.problem.rng_for` would all be one and the same
    stream.
    """
    return (np.random.SeedSequence(seed, spawn_key=(GA_STREAM,)),
            np.random.SeedSequence(seed, spawn_key=(GA_STREAM, 0)))


def build_environment(config: BaseConfig) -> Environment:
    """The environment a validated config names, built from its registered class (plain
    config data: :func:`evobots.problem.build_environment`)."""
    return environment_for(config)


def build_optimizer(config: BaseConfig, environment: Environment) -> Optimizer:
    """The optimizer a config names, over the environment's genome space (and, for one
    that maps behaviour, the measure space the environment computes)."""
    opt_seed, initial_seed = run_seed_sequences(config.seed)
    initial = environment.initial_population(np.random.default_rng(initial_seed),
                                             config.optimizer.population)
    cls = OPTIMIZERS.get(config.optimizer.kind)
    extra: dict[str, Any] = {}
    if cls.needs_measures:
        space = environment.measure_space()
        if not space[0]:
            have = ", ".join(type(environment).measures)
            how = (f"set environment.measures to some of {config.environment.kind}'s "
                   f"measures ({have})" if have else
                   "set function.measures to how many the function returns with the "
                   "fitness, as (fitness, measures)"
                   if config.environment.kind == "function" else
                   f"{config.environment.kind} computes no measures")
            raise UserError(f"optimizer.kind = {config.optimizer.kind!r} maps behaviour: "
                            f"{how}")
        extra["measure_space"] = space
        extra["label_names"] = type(environment).label_names
    optimizer: Optimizer = cls(environment.space, config.optimizer,
                               np.random.default_rng(opt_seed), reevaluate=environment.dynamic,
                               initial=initial, **extra)
    return optimizer


def history_row(optimizer: Optimizer, wall: float) -> dict[str, Any]:
    """The history.csv row of the generation ``optimizer`` has just been told."""
    fit = optimizer.fitness
    assert fit is not None and optimizer.population is not None
    if nan_count(fit):
        # NaN measured nothing: the statistics are of the numbers (NaN when there are none;
        # fitness.f64 keeps every value as measured).
        fit = fit[~np.isnan(fit)]
    best, mean, low, std = fitness_stats(fit) if fit.size else (math.nan,) * 4
    return {
        "generation": optimizer.generation,
        "evaluations": optimizer.evaluations,
        "best": best,
        "mean": mean,
        "min": low,
        "std": std,
        "diversity": round(optimizer.space.diversity(optimizer.population), 12),
        "best_ever": float(optimizer.best_fitness),
        "wall_s": round(wall, 6),
        **optimizer.metrics(),
    }


@dataclass
class Experiment:
    """The assembled parts of one config. ``history``: a list to which every generation's
    history row is added (None: rows are only returned; a run directory keeps its own)."""

    config: BaseConfig
    environment: Environment
    optimizer: Optimizer
    history: list[dict[str, Any]] | None = None

    @classmethod
    def assemble(cls, config: BaseConfig, history: bool = False) -> Experiment:
        environment = build_environment(config)
        return cls(config, environment, build_optimizer(config, environment),
                   [] if history else None)

    @property
    def best(self) -> Champion | None:
        """The best so far as the optimizer holds it (not re-scored; see :meth:`champion`),
        None before the first generation."""
        opt = self.optimizer
        if opt.best_genome is None:
            return None
        gen, idx = opt.best_origin
        return Champion(opt.best_genome, float(opt.best_fitness), gen, idx,
                        np.array([self.config.seed, gen, idx], dtype=np.int64))

    @property
    def done(self) -> bool:
        return self.optimizer.done

    def step(self, evaluate: Evaluate | None = None) -> dict[str, Any]:
        """One generation: ask, evaluate (in this process unless ``evaluate`` is given),
        tell; returns its history row."""
        t0 = time.perf_counter()
        genomes, keys = self.ask()
        # An optimizer may ask for nothing (every CGP child was neutral): no work to send.
        result = ((evaluate or self.environment.evaluate)(genomes, keys) if len(genomes)
                  else EvalResult(np.zeros(0)))
        return self.tell(result.fitness, time.perf_counter() - t0, result.measures,
                         self.labels_of(result))

    def labels_of(self, result: EvalResult) -> np.ndarray | None:
        """The batch's labels as bits, for an optimizer that keeps them with its elites."""
        if not self.optimizer.needs_measures:
            return None
        return label_bits(result.info, type(self.environment).label_names,
                          len(result.fitness))

    def ask(self) -> tuple[np.ndarray, np.ndarray]:
        """The genomes the optimizer wants scored next, and their evaluation keys."""
        opt = self.optimizer
        genomes = opt.ask()
        return genomes, eval_keys(self.config.seed, opt.generation + 1, len(genomes))

    def tell(self, fitness: np.ndarray, wall: float, measures: np.ndarray | None = None,
             labels: np.ndarray | None = None) -> dict[str, Any]:
        """Tell the optimizer the fitness (and the behaviour measures and labels, where
        the environment gives them) of what it asked for; returns the history row
        (``wall``: the generation's seconds)."""
        if measures is None and self.optimizer.needs_measures and len(fitness):
            raise UserError(f"environment {self.config.environment.kind} returned no "
                            "behaviour measures, which the optimizer maps")
        self.optimizer.tell(fitness, measures, labels)
        row = history_row(self.optimizer, wall)
        if self.history is not None:
            self.history.append(row)
        return row

    def evolve(self, evaluate: Evaluate | None = None) -> list[dict[str, Any]]:
        """Step until the optimizer stops; returns the history rows."""
        rows = []
        while not self.done:
            rows.append(self.step(evaluate))
        return rows

    def champion(self) -> Champion:
        """The best individual, re-scored with its own key for its details.

        For a static problem that is the best ever seen. When the problem changes between
        generations (a moving light), a best-ever score mostly says which generation was
        easy, so the champion is the best of the final population, which has survived the
        changes: seed 000's choice too.
        """
        opt = self.optimizer
        if self.environment.dynamic and opt.population is not None and opt.fitness is not None:
            assert opt.origin is not None
            i = int(np.argmax(rank_values(opt.fitness)))
            genome, fitness = opt.population[i], float(opt.fitness[i])
            gen, idx = int(opt.origin[i, 0]), int(opt.origin[i, 1])
        else:
            assert opt.best_genome is not None
            genome, fitness = opt.best_genome, float(opt.best_fitness)
            gen, idx = opt.best_origin
        key = np.array([self.config.seed, gen, idx], dtype=np.int64)
        res = self.environment.evaluate(genome[None], key[None])
        info = res.info[0] if res.info else {}
        return Champion(genome, fitness, gen, idx, key, info)


def step_together(experiments: Sequence[Experiment], evaluate: Evaluate,
                  history: bool = True) -> list[dict[str, Any]]:
    """One generation of every experiment, all their genomes scored in one ``evaluate``
    call: what each asks for, keyed by its own seed, then each told its own part. For
    experiments whose environment is a pure function of its settings and every
    individual's key (``Environment.seeded`` False) and whose configs differ only in the
    seed, each gets the history it gets stepped alone, and the batch fills a vectorised
    environment (the CGP kernel) many times better than one (1+λ)-ES's λ children do.
    Returns their history rows (``wall_s``: the batch's time, shared out by genomes);
    ``history=False``: none are made (a benchmark's like-for-like work with a peer that
    keeps no history)."""
    t0 = time.perf_counter()
    asked = [e.ask() for e in experiments]
    sizes = [len(g) for g, _ in asked]
    total = sum(sizes)
    result = (evaluate(np.concatenate([g for g, _ in asked]),
                       np.concatenate([k for _, k in asked])) if total
              else EvalResult(np.zeros(0)))
    cuts = np.cumsum(sizes)[:-1]
    parts = np.split(result.fitness, cuts)
    measures: list[np.ndarray | None] = (
        list(np.split(result.measures, cuts)) if result.measures is not None
        else [None] * len(experiments))
    bits = experiments[0].labels_of(result) if experiments else None
    labels: list[np.ndarray | None] = (list(np.split(bits, cuts)) if bits is not None
                                       else [None] * len(experiments))
    if not history:
        for e, part, m, lb in zip(experiments, parts, measures, labels, strict=True):
            e.optimizer.tell(part, m, lb)
        return []
    wall = time.perf_counter() - t0
    return [e.tell(part, wall * (n / total if total else 1 / len(experiments)), m, lb)
            for e, part, n, m, lb in zip(experiments, parts, sizes, measures, labels,
                                         strict=True)]
