"""The run loop in a run directory: step an experiment, record, checkpoint; exact resume.

An :class:`~evobots.runs.experiment.Experiment` is a pure function of its config, so the
worker count and any number of kill/resume cycles leave the history unchanged (wall time
aside). The runner adds what touches the disk: the store's append-only files and atomic
checkpoint, and the outputs written at the end.

The checkpoint also keeps the config the run was made with (all but ``[run]`` and the
description, which never change results) and its sha256. Every command that opens a run
from its config.toml (``resume``, ``export``, ``replay``, ``view``, ``export-model``)
refuses one edited since, naming the first changed key: resuming would mix two configs in
one history, and re-scoring the champion under other settings would describe another run.
``show``, ``plot`` and ``table`` read only what the run recorded and are not affected.
"""

from __future__ import annotations

import hashlib
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..algorithms import Optimizer
from ..artifacts import ArchiveMap, FitnessHistory, Output, render
from ..config import BaseConfig, load_run_config, run_config_header, to_toml, validate
from ..environments.function import code_by_value
from ..errors import UserError
from ..evaluation import make_evaluator
from ..files import writable_folder
from ..problem import Champion, Environment
from ..registry import STORES
from ..sim.backend import available_cores
from .config_record import UNRESULTED_KEYS as UNRESULTED_KEYS  # read from here too
from .config_record import config_record, first_change, shown_value
from .elites import elite_at, gallery_rows
from .experiment import Evaluate, Experiment, build_optimizer
from .generalisation import held_out_test
from .generation_stats import nan_count
from .robustness import robustness_test
from .store import RunStore, atomic_write_text, compress_sizes, expand_sizes

#: Seconds between two checkpoints: a run of many short generations (a (1+4)-ES) spends
#: its time evolving, not rewriting the checkpoint; resuming cuts the logs back to it.
CHECKPOINT_SECONDS = 1.0
#: How many of a map's gallery (``run.gallery`` elites, replayed as stills) are filmed.
GALLERY_VIDEOS = 2


def default_run_dir(name: str) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / f"{name}-{stamp}"
    out, i = base, 1
    while out.exists():
        out = base.with_name(f"{base.name}-{i}")
        i += 1
    return out


def worker_count(requested: int, population: int, warn: bool = True) -> int:
    """``requested`` workers capped at the population (more would have nothing to do);
    above the machine's cores, one line says the run will be slower, not faster."""
    n = max(1, min(requested, population))
    cores = available_cores()
    if warn and n > cores:
        print(f"evobots: warning: {n} workers on {cores} CPU cores; more workers than cores "
              "slows the run down", file=sys.stderr)
    return n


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


class RunLoop:
    """Runs (or resumes) one evolution in one run directory."""

    def __init__(self, config: BaseConfig, run_dir: Path, workers: int | None = None,
                 preset: str | None = None, environment: Environment | None = None, *,
                 trust: bool = False, hint: str | None = None) -> None:
        if not trust and (key := code_by_value(config)) is not None:
            how = hint or f"`evobots resume {run_dir} --trust`"
            raise UserError(f"{run_dir / 'config.toml'}: {key} holds code stored by value, "
                            f"which runs when loaded; only if you trust where the run came "
                            f"from, use {how}")
        self.config = config
        self.store: RunStore = STORES.get(config.store.kind)(run_dir)
        self.requested_workers = workers or config.run.workers
        self.preset = preset or config.environment.kind
        # ``environment``: one built for another run of the same settings, shared (runs
        # stepped together, see evobots.runs.lockstep); the optimizer is always this run's.
        self.experiment = (Experiment.assemble(config) if environment is None else
                           Experiment(config, environment,
                                      build_optimizer(config, environment)))
        # The history columns this run's optimizer adds (a map's coverage, QD-score).
        self.store.extra_columns = self.optimizer.history_columns
        #: What of the config the checkpoint keeps, to tell an edited config.toml.
        self.config_data, self.config_sha256 = config_record(config)
        self.rows: list[dict[str, Any]] = []
        self.sizes: list[int] = []
        #: history.csv as the checkpoint knows it: its length and a running sha256.
        self._history_bytes = 0
        self._history_hash = hashlib.sha256()
        #: When the checkpoint was last written (checkpoints are written at most once a
        #: CHECKPOINT_SECONDS; the logs are cut back to the last one on resume).
        self._saved_at = -math.inf
        self.stop_reason: str | None = None
        #: The run directory's lock while this runner may write to it (see RunStore.lock).
        self._lock: Any = None

    @property
    def environment(self) -> Environment:
        return self.experiment.environment

    @property
    def optimizer(self) -> Optimizer:
        return self.experiment.optimizer

    @property
    def workers(self) -> int:
        return worker_count(self.requested_workers, self.config.optimizer.population, warn=False)

    # ---------------------------------------------------------------- lifecycle
    @classmethod
    def create(cls, config: BaseConfig, run_dir: Path, *, preset: str, force: bool = False,
               workers: int | None = None, environment: Environment | None = None,
               trust: bool = False, hint: str | None = None) -> RunLoop:
        """A new run of ``config`` in ``run_dir``. A config holding code by value (a
        function pickled into it) is refused unless ``trust`` (``hint``: how to say so)."""
        store = RunStore(run_dir)
        if store.is_run():
            if not force:
                raise UserError(
                    f"{run_dir}: already holds a run; resume it with `evobots resume "
                    f"{run_dir}`, or pass --force to start over")
        elif others := store.foreign_entries():
            # Not ours: --force never deletes what evobots did not write.
            listed = ", ".join(others[:3]) + (", ..." if len(others) > 3 else "")
            raise UserError(
                f"--out {run_dir}: the folder holds files and no evobots run ({listed}); "
                "give a new or empty folder (--force starts over only in a run's folder)")
        # A bad config fails before any I/O.
        runner = cls(config, run_dir, workers, preset, environment, trust=trust,
                     hint=hint or "`evobots run ... --trust`")
        runner.environment.require()
        writable_folder(run_dir, f"--out {run_dir}")
        runner._lock = store.lock()
        # --force: nothing of the old run may outlive it (a stale best.json reads "finished",
        # an old environment's video passes for this run's champion).
        store.clear()
        header = run_config_header(preset)
        atomic_write_text(store.config, header + to_toml(config))
        # The checkpoint keeps config.toml as it will read back, so that only an edit of the
        # file, never a value TOML cannot hold as given, reads as a change.
        runner.config_data, runner.config_sha256 = config_record(
            load_run_config(store.config)[0])
        runner._logged(store.start_files(runner.optimizer.history_columns))
        return runner

    @classmethod
    def open(cls, run_dir: Path, workers: int | None = None, *, resume: bool = False,
             evaluator: dict[str, Any] | None = None,
             environment: Environment | None = None, trust: bool = False,
             hint: str | None = None) -> RunLoop:
        """Load a run from its directory. ``resume=True`` also repairs the append-only files
        to match the checkpoint (needed before continuing; read-only commands skip it).
        ``evaluator``: ``[evaluator]`` keys to use instead of config.toml's this time (where
        evaluation runs, e.g. ``{"kind": "ray", "address": "10.0.0.5:6379"}``); they never
        change the results, so config.toml is left as it is.

        Refused in one line, before anything is written: a config.toml edited since the
        run started (for every caller: the champion would be re-scored under other
        settings), and, to resume, logs holding less than the checkpoint records or a lost
        checkpoint whose history would be thrown away. Nothing in the run directory runs
        code: a config holding code by value, or a pickled checkpoint from an earlier
        evobots, is refused in one line unless ``trust`` (``hint``: how the caller says
        that, default ``evobots resume RUN --trust``)."""
        store = RunStore(run_dir)
        if not run_dir.is_dir():
            raise UserError(f"{run_dir}: no such run directory")
        config, preset = load_run_config(store.config)
        if evaluator:
            config = config.model_copy(update={
                "evaluator": config.evaluator.model_copy(update=evaluator)})
        address = config.evaluator.address
        if (resume and not trust and address and config.evaluator.kind == "ray"
                and "address" not in (evaluator or {})):
            how = hint or f"`evobots resume {run_dir} --trust`"
            raise UserError(f"{store.config}: evaluator.address = {address!r} would send this run "
                            "to that Ray cluster, whose replies are pickles (code); give "
                            f"`--address {address}` yourself, evaluate here with `--executor "
                            f"auto`, or use {how}")
        runner = cls(config, run_dir, workers, preset, environment, trust=trust, hint=hint)
        legacy = store.is_legacy_checkpoint()
        state = store.load_checkpoint(trust=trust, hint=hint)
        if state is not None:
            runner._check_config(state)
        if resume:
            writable_folder(run_dir)
            runner._lock = store.lock()
        if state is None:
            if resume:
                # Killed before the first checkpoint: at most generation 0 is written, and
                # starting over loses nothing. More than that means the checkpoint is lost.
                lost = store.history_generations()
                if lost > 1 or store.best.exists():
                    raise store.damaged(f"{store.checkpoint}: missing, yet history.csv holds "
                                        f"{lost} generations (resuming would start over)")
                runner._logged(store.start_files(runner.optimizer.history_columns))
        else:
            try:
                runner.optimizer.load_state(state["optimizer"])
                runner.sizes = expand_sizes(state["sizes"])
                runner.stop_reason = state.get("stop_reason")
                n_rows, n_bytes, digest = (int(state["rows"]), int(state["history_bytes"]),
                                           str(state["history_sha256"]))
            except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
                what = f"no {e}" if isinstance(e, KeyError) else str(e).splitlines()[0]
                raise store.damaged(f"{store.checkpoint}: not the state of this run's "
                                    f"{runner.config.optimizer.kind} ({what})") from None
            if resume:
                store.restore_appends(n_bytes, digest, n_rows, int(sum(runner.sizes)))
            runner.rows = store.read_history()[:n_rows]
            runner._history_bytes = n_bytes
            runner._history_hash = hashlib.sha256(store.history.read_bytes()[:n_bytes])
            if resume and legacy:
                runner.save()  # the trusted pickle, rewritten as data at once
        return runner

    def finished_champion(self) -> Champion:
        """The best of a finished run as the optimizer holds it (no re-simulation, unlike
        :meth:`champion`), or a one-line error saying to resume it: what the commands that
        take a finished run, ``adapt`` and ``robustness``, start from."""
        champ = self.experiment.best
        if not self.store.best.exists() or champ is None:
            raise UserError(f"{self.store.root}: the run has not finished; resume it first "
                            f"(`evobots resume {self.store.root}`)")
        return champ

    def _check_config(self, state: dict[str, Any]) -> None:
        """Refuse a config.toml edited since the run started: the checkpoint belongs to the
        config it was made with. (Checkpoints from before this record are not checked.)"""
        if state.get("config_sha256") in (None, self.config_sha256):
            return
        where = self.store.config
        recorded = state.get("config") or {}
        if recorded:
            # A checkpoint of an earlier evobots records its config in the earlier form
            # (``environment = "quadruped"``, ``[ga]``...): translated, it may be this one.
            try:
                translated, sha = config_record(validate(recorded, str(where)))
            except UserError:
                translated, sha = recorded, ""
            if sha == self.config_sha256:
                return
            recorded = translated
        change = first_change(recorded, self.config_data)
        if change is None and state.get("config"):
            # Only keys added since the checkpoint was written, each unset (a run from an
            # earlier evobots): the same config.
            return
        what = (f"{change[0]} changed from {shown_value(change[1])} to {shown_value(change[2])}"
                if change else "changed")
        raise UserError(f"{where}: {what} since the run started; undo the edit or start a "
                        "new run")

    # ---------------------------------------------------------------- loop
    def run(self, progress: Progress | None = None, quiet: bool = True) -> RunResult:
        """Evolve to the end, then write the outputs (``quiet=False``: say what is slow)."""
        if not self.optimizer.done:  # a finished run only rewrites its outputs
            self.environment.require()
            # Ray's workers are the cluster's CPUs, not this machine's: it warns itself.
            workers = worker_count(self.requested_workers, self.config.optimizer.population,
                                   warn=self.config.evaluator.kind != "ray")
            evaluator = make_evaluator(self.environment, workers, self.config.evaluator.kind)
            try:
                while not self.optimizer.done:
                    self.step(evaluator.evaluate)
                    if progress:
                        progress(self.rows[-1])
            except BaseException:
                # The run stops here (a failing function, a run of NaN, Ctrl-C): it is
                # written up to its last checkpoint, and another process may resume it.
                self.release()
                raise
            finally:
                evaluator.close()
        return self.complete(quiet)

    def release(self) -> None:
        """Let go of the run directory's lock now (another runner in this process may then
        take the run over); this runner must not write to it again."""
        if self._lock is not None:
            self.store.unlock(self._lock)
            self._lock = None

    def complete(self, quiet: bool = True) -> RunResult:
        """Write the outputs of a run whose evolution has ended (:meth:`finish`)."""
        self.stop_reason = self.optimizer.stop_reason() or "generations"
        outputs, champ = self.finish(quiet)
        # The run is written: its lock (and the lock file with this process's id) goes.
        self.release()
        return RunResult(self.store.root, champ.fitness, self.optimizer.generation + 1,
                         self.optimizer.evaluations, self.stop_reason, outputs)

    def step(self, evaluate: Evaluate | None = None) -> None:
        """One generation of the experiment, appended to the run directory; the checkpoint
        follows at most once a :data:`CHECKPOINT_SECONDS`, and always at the end."""
        self.record(self.experiment.step(evaluate))

    def record(self, row: dict[str, Any]) -> None:
        """Append the generation the optimizer was just told (its history ``row``) to the
        run directory, and checkpoint when due."""
        fitness = self.optimizer.fitness
        assert fitness is not None
        if nans := nan_count(fitness):
            gen = self.optimizer.generation
            if math.isnan(self.optimizer.best_fitness):
                # Nothing but NaN so far: nothing to select on, and no champion to write.
                raise UserError(f"{self._function_name()}: every fitness value was NaN "
                                f"({nans} of {len(fitness)} in generation {gen}); the run "
                                "stops, as there is nothing to select on")
            print(f"evobots: warning: {nans} of {len(fitness)} fitness values were NaN in "
                  f"generation {gen} (ranked worst)", file=sys.stderr)
        self.rows.append(row)
        self.sizes.append(len(fitness))
        self._logged(self.store.append_generation(row, fitness))
        now = time.monotonic()
        if self.optimizer.done or now - self._saved_at >= CHECKPOINT_SECONDS:
            self.save()
            self._saved_at = now

    def _function_name(self) -> str:
        """What scores this run, for messages: the function's reference, else the
        environment."""
        section = getattr(self.config, "function", None)
        name = getattr(section, "name", None)
        return str(name) if name else f"environment {self.config.environment.kind}"

    def _logged(self, data: bytes) -> None:
        self._history_bytes += len(data)
        self._history_hash.update(data)

    def save(self) -> None:
        """Write the checkpoint: everything to continue exactly from this generation."""
        self.store.save_checkpoint({
            "optimizer": self.optimizer.state(),
            "rows": len(self.rows),
            "sizes": compress_sizes(self.sizes),
            "history_bytes": self._history_bytes,
            "history_sha256": self._history_hash.hexdigest(),
            "stop_reason": self.optimizer.stop_reason(),
            "config": self.config_data,
            "config_sha256": self.config_sha256,
        })

    # ---------------------------------------------------------------- outputs
    def champion(self) -> Champion:
        return self.experiment.champion()

    def evaluations_to_success(self) -> int | None:
        """Evaluations until the best fitness first reached ``target_fitness`` (the
        literature's measure of a CGP benchmark); None without a target or success."""
        target = self.config.optimizer.target_fitness
        if target is None:
            return None
        return next((int(r["evaluations"]) for r in self.rows if r["best_ever"] >= target),
                    None)

    def finish(self, quiet: bool = True) -> tuple[list[Path], Champion]:
        """Write fitness.png, the environment's and the controller's outputs and best.json;
        returns them and the champion. The pictures and programs are artifacts, rendered
        by the renderer the layer above installed (:func:`evobots.artifacts.render`)."""
        champ = self.champion()
        space = self.optimizer.space
        best = {
            "environment": self.config.environment.kind,
            "preset": self.preset,
            "seed": self.config.seed,
            "fitness": _jsonable(champ.fitness),
            "generation": champ.generation,
            "index": champ.index,
            "genome": space.to_json(champ.genome),
            "phenotype": self.environment.decode(champ.genome),
            "info": _jsonable(champ.info),
            "generations": self.optimizer.generation + 1,
            "evaluations": self.optimizer.evaluations,
            "stop_reason": self.stop_reason,
            "evaluations_to_success": self.evaluations_to_success(),
            "wall_s": round(sum(r["wall_s"] for r in self.rows), 3),
            # A map's coverage, QD-score and size (a QD optimizer's history columns).
            **self.optimizer.metrics(),
        }
        if (test := held_out_test(self.environment, champ)) is not None:
            best["test"] = test
        if (gap := robustness_test(self.environment, champ)) is not None:
            best["robustness"] = gap
        root = self.store.root
        try:
            history = FitnessHistory(self.rows, self.store.read_fitness_log(self.sizes),
                                     title=f"{self.preset} (seed {self.config.seed})")
            items: list[Output] = [history]
            if (archive := self.optimizer.archive_data()) is not None:
                saved = self.store.write_archive(archive)
                items += [saved, ArchiveMap(saved, title=history.title)]
            items += self.environment.write_outputs(root, champ, quiet=quiet)
            if archive is not None and self.config.run.gallery:
                rows = gallery_rows(archive, self.config.run.gallery)
                items += self.environment.elite_outputs(
                    root, [(r, elite_at(archive, r, self.config.seed, space)) for r in rows],
                    videos=GALLERY_VIDEOS)
            items += self.environment.controller_outputs(champ)
            outputs = render(items, root, quiet=quiet, video=self.config.run.video)
            # best.json last: it marks the run finished, so a run killed while its video
            # renders is still unfinished, and `evobots resume` writes the outputs again.
            self.store.write_best(best)
        except OSError as e:
            where = e.filename or self.store.root
            raise UserError(f"{where}: cannot write ({e.strerror or e})") from None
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
