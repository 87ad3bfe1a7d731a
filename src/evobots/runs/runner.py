"""The run loop: ask, evaluate, tell, record, checkpoint; and exact resume.

The GA's randomness comes from the run seed (see :func:`run_seed_sequences`) and every
evaluation's from its key, so a run is a pure function of its config: the worker count and
any number of kill/resume cycles leave the history unchanged (wall time aside).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..algorithms import GA
from ..config import BaseConfig, load_run_config, run_config_header, to_toml
from ..errors import UserError
from ..evaluation import make_evaluator
from ..files import writable_folder
from ..problem import Champion, Task, eval_keys
from ..tasks import get_task_class
from .store import RunStore, atomic_write_text

GA_STREAM = 0x6A  # separates the GA's random stream from anything else seeded by the run


def default_run_dir(name: str) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / f"{name}-{stamp}"
    out, i = base, 1
    while out.exists():
        out = base.with_name(f"{base.name}-{i}")
        i += 1
    return out


def build_task(config: BaseConfig) -> Task:
    return get_task_class(config.task)(config, config.seed)


def run_seed_sequences(seed: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """The seeds of the GA's own stream and of generation 0's sampling.

    They go in ``spawn_key``, not in the entropy list: SeedSequence pads a short entropy list
    with zeros, so ``[seed, s]``, ``[seed, s, 0]`` and the evaluation key
    ``[seed, s, 0, 0]`` of :func:`evobots.problem.rng_for` would all be one and the same
    stream.
    """
    return (np.random.SeedSequence(seed, spawn_key=(GA_STREAM,)),
            np.random.SeedSequence(seed, spawn_key=(GA_STREAM, 0)))


def make_ga(config: BaseConfig, task: Task) -> GA:
    ga_seed, initial_seed = run_seed_sequences(config.seed)
    initial = task.initial_population(np.random.default_rng(initial_seed), config.ga.population)
    return GA(task.space, config.ga, np.random.default_rng(ga_seed), reevaluate=task.dynamic,
              initial=initial)


def history_row(ga: GA, wall: float) -> dict[str, Any]:
    """The history.csv row of the generation ``ga`` has just been told."""
    fit = ga.fitness
    assert fit is not None and ga.population is not None
    return {
        "generation": ga.generation,
        "evaluations": ga.evaluations,
        "best": float(fit.max()),
        "mean": float(fit.mean()),
        "min": float(fit.min()),
        "std": float(fit.std()),
        "diversity": round(ga.space.diversity(ga.population), 12),
        "best_ever": float(ga.best_fitness),
        "wall_s": round(wall, 6),
    }


@dataclass
class RunResult:
    run_dir: Path
    #: The champion's fitness (for a moving target, the final population's best).
    best_fitness: float
    generations: int
    evaluations: int
    stop_reason: str
    outputs: list[Path]


Progress = Callable[[dict[str, Any]], None]


class Runner:
    """Runs (or resumes) one evolution in one run directory."""

    def __init__(self, config: BaseConfig, run_dir: Path, workers: int | None = None,
                 preset: str | None = None) -> None:
        self.config = config
        self.store = RunStore(run_dir)
        self.workers = workers or config.run.workers
        self.preset = preset or config.task
        self.task = build_task(config)
        self.ga = make_ga(config, self.task)
        self.rows: list[dict[str, Any]] = []
        self.stop_reason: str | None = None
        #: The run directory's lock while this runner may write to it (see RunStore.lock).
        self._lock: Any = None

    # ---------------------------------------------------------------- lifecycle
    @classmethod
    def create(cls, config: BaseConfig, run_dir: Path, *, preset: str, force: bool = False,
               workers: int | None = None) -> Runner:
        store = RunStore(run_dir)
        if store.exists() and not force:
            raise UserError(
                f"{run_dir}: already holds a run; resume it with `evobots resume {run_dir}`, "
                "or pass --force to start over"
            )
        runner = cls(config, run_dir, workers, preset)  # a bad task config fails before any I/O
        writable_folder(run_dir, f"--out {run_dir}")
        runner._lock = store.lock()
        # --force: nothing of the old run may outlive it (a stale best.json reads "finished").
        for old in (store.checkpoint, store.best, store.fitness_png):
            old.unlink(missing_ok=True)
        header = run_config_header(preset)
        atomic_write_text(store.config, header + to_toml(config))
        store.start_files()
        return runner

    @classmethod
    def open(cls, run_dir: Path, workers: int | None = None, *, resume: bool = False) -> Runner:
        """Load a run from its directory. ``resume=True`` also repairs the append-only files
        to match the checkpoint (needed before continuing; read-only commands skip it)."""
        store = RunStore(run_dir)
        if not run_dir.is_dir():
            raise UserError(f"{run_dir}: no such run directory")
        config, preset = load_run_config(store.config)
        runner = cls(config, run_dir, workers, preset)
        if resume:
            runner._lock = store.lock()
        state = store.load_checkpoint()
        if state is None:
            if resume:
                store.start_files()  # killed before the first generation finished
        else:
            runner.ga.load_state(state["ga"])
            runner.rows = state["rows"]
            runner.stop_reason = state.get("stop_reason")
            if resume:
                store.restore_appends(runner.rows, int(state["n_values"]))
        return runner

    # ---------------------------------------------------------------- loop
    def run(self, progress: Progress | None = None, quiet: bool = True) -> RunResult:
        """Evolve to the end, then write the outputs (``quiet=False``: say what is slow)."""
        if not self.ga.done:  # a finished run only rewrites its outputs: no workers needed
            evaluator = make_evaluator(self.task, self.workers)
            try:
                while not self.ga.done:
                    self.step(evaluator.evaluate)
                    if progress:
                        progress(self.rows[-1])
            finally:
                evaluator.close()
        self.stop_reason = self.ga.stop_reason() or "generations"
        outputs, champ = self.finish(quiet)
        return RunResult(self.store.root, champ.fitness, self.ga.generation + 1,
                         self.ga.evaluations, self.stop_reason, outputs)

    def step(self, evaluate: Callable[..., Any]) -> None:
        t0 = time.perf_counter()
        genomes = self.ga.ask()
        keys = eval_keys(self.config.seed, self.ga.generation + 1, len(genomes))
        result = evaluate(genomes, keys)
        self.ga.tell(result.fitness)
        row = history_row(self.ga, time.perf_counter() - t0)
        self.rows.append(row)
        assert self.ga.fitness is not None
        self.store.append_generation(row, self.ga.fitness)
        self.store.save_checkpoint({
            "ga": self.ga.state(),
            "rows": self.rows,
            "n_values": self.config.ga.population * len(self.rows),
            "stop_reason": self.ga.stop_reason(),
        })

    # ---------------------------------------------------------------- outputs
    def champion(self) -> Champion:
        """The run's best individual, re-scored with its own key for its details.

        For a static problem that is the best ever seen. When the problem changes between
        generations (a moving light), a best-ever score mostly says which generation was
        easy, so the champion is the best of the final population, which has survived the
        changes: seed 000's choice too.
        """
        ga = self.ga
        if self.task.dynamic and ga.population is not None and ga.fitness is not None:
            assert ga.origin is not None
            i = int(np.argmax(ga.fitness))
            genome, fitness = ga.population[i], float(ga.fitness[i])
            gen, idx = int(ga.origin[i, 0]), int(ga.origin[i, 1])
        else:
            assert ga.best_genome is not None
            genome, fitness = ga.best_genome, float(ga.best_fitness)
            gen, idx = ga.best_origin
        key = np.array([self.config.seed, gen, idx], dtype=np.int64)
        res = self.task.evaluate(genome[None], key[None])
        info = res.info[0] if res.info else {}
        return Champion(genome, fitness, gen, idx, key, info)

    def finish(self, quiet: bool = True) -> tuple[list[Path], Champion]:
        """Write fitness.png, the task's outputs and best.json; returns them and the champion."""
        from ..report.plots import plot_fitness

        champ = self.champion()
        space = self.ga.space
        best = {
            "task": self.config.task,
            "preset": self.preset,
            "seed": self.config.seed,
            "fitness": _jsonable(champ.fitness),
            "generation": champ.generation,
            "index": champ.index,
            "genome": space.to_json(champ.genome),
            "phenotype": self.task.decode(champ.genome),
            "info": _jsonable(champ.info),
            "generations": self.ga.generation + 1,
            "evaluations": self.ga.evaluations,
            "stop_reason": self.stop_reason,
            "wall_s": round(sum(r["wall_s"] for r in self.rows), 3),
        }
        sizes = [self.config.ga.population] * len(self.rows)
        plot_fitness(self.rows, self.store.read_fitness_log(sizes), self.store.fitness_png,
                     title=f"{self.preset} (seed {self.config.seed})")
        outputs = [self.store.fitness_png]
        outputs += self.task.write_outputs(self.store.root, champ, quiet=quiet)
        # best.json last: it marks the run finished, so a run killed while its video renders
        # is still unfinished, and `evobots resume` writes the outputs again.
        self.store.write_best(best)
        return [self.store.best, *outputs], champ


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        f = float(v)
        if f.is_integer() and abs(f) < 2**53:
            return int(f)
        return f if np.isfinite(f) else str(f)
    return v
