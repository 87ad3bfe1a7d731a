"""The Python API: assemble an experiment in memory, evolve a function, run a preset or a
config, run a sweep, open a finished run, write a report.

Everything the CLI does is here too, with the same run directories: a run started from
Python is shown, plotted and resumed by ``evobots show|plot|resume``, and the other way
round. Conventions follow scikit-learn and pyribs: plain functions with keyword arguments,
numpy arrays in and out, results as small objects with attributes.

- :func:`make`: an :class:`~evobots.runs.experiment.Experiment` that steps without I/O
  (``ask``/``tell``/``step``, ``best``, ``history``);
- :func:`run`, :func:`evolve`: a run directory, returned as a :class:`Run`;
- :func:`sweep`: a grid of runs and its tables; :func:`report`: the HTML report of a run or
  sweep folder.

A run's best individual is a :class:`~evobots.problem.Champion` everywhere.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .artifacts import install_renderer
from .errors import UserError
from .genomes import GenomeSpace
from .problem import Champion
from .report.render import render

# Runs hand back artifacts (a fitness history, a replay, a program) and never import
# report/; the layer above both plugs report's renderer in, in every process that imports
# evobots (a pool worker, a sweep's Ray task), so every run writes the same files.
install_renderer(render)


#: The earlier name of a run's :class:`~evobots.problem.Champion` in this API.
Best = Champion


class Run:
    """A run directory, opened for reading (and resuming).

    ``history`` holds the columns of ``history.csv`` as numpy arrays; ``individuals`` the
    fitness of every individual of every generation; ``champion`` (also ``best``) the best
    individual once the run has finished (None before).
    """

    def __init__(self, path: str | Path) -> None:
        from .runs.store import RunStore

        self.path = Path(path)
        if not self.path.is_dir():
            raise UserError(f"{self.path}: no such run directory")
        self.store = RunStore(self.path)

    def __repr__(self) -> str:
        best = self.champion
        done = f"best {best.fitness:g}" if best else "unfinished"
        return f"Run({str(self.path)!r}, {len(self)} generations, {done})"

    def __len__(self) -> int:
        return len(self.store.read_history())

    @property
    def config(self) -> Any:
        """The validated config the run was made from."""
        from .config import load_run_config

        return load_run_config(self.store.config)[0]

    @property
    def history(self) -> dict[str, np.ndarray]:
        rows = self.store.read_history()
        return {c: np.array([r[c] for r in rows]) for c in self.store.columns}

    @property
    def individuals(self) -> list[np.ndarray]:
        """Fitness of each individual, one array per generation."""
        return self.store.individuals()

    @property
    def finished(self) -> bool:
        return self.store.best.exists()

    @property
    def champion(self) -> Champion | None:
        """The run's best individual as its best.json keeps it (None until it finishes)."""
        if not self.finished:
            return None
        from .runs.experiment import build_environment

        config = self.config
        return self._champion(config, build_environment(config).space)

    def _champion(self, config: Any, space: Any) -> Champion:
        """The champion best.json keeps, its genome read in ``space``."""
        from .runs.store import fitness_value

        data = self.store.read_best()
        gen, idx = int(data.get("generation", -1)), int(data.get("index", -1))
        return Champion(space.from_json(data.get("genome") or []),
                        fitness_value(data.get("fitness")), gen, idx,
                        np.array([config.seed, gen, idx], dtype=np.int64),
                        data.get("info") or {}, data.get("phenotype") or {})

    @property
    def best(self) -> Champion | None:
        """:attr:`champion` (its earlier name)."""
        return self.champion

    def export(self, fmt: str, out: str | Path | None = None) -> Path:
        """Write the champion in ``fmt``, a format its environment exports (``c`` and
        ``python`` for a CGP controller, ``lasm`` for seed 000's Scout, ``mjcf`` or ``urdf``
        for a body...), to ``out`` (default ``RUN_DIR/best.FMT``); returns the file."""
        from .runs import RunLoop

        with _api_words("Run.export()", self.path, "Run.resume()"):
            runner = RunLoop.open(self.path, hint="Run.resume(trust=True)")
            formats = runner.environment.formats()
            if fmt not in formats:
                runner.environment.close()
                raise UserError(f"Run.export(): fmt = {fmt!r}: environment "
                                f"{runner.config.environment.kind} exports "
                                f"{', '.join(formats) or 'nothing'}")
            return export_champion(runner, fmt, Path(out) if out is not None else None,
                                   f"best.{fmt}", "Run.export(out=...)")

    def replay(self, seconds: float | None = None, fps: int = 30) -> Any:
        """The champion re-simulated (:class:`~evobots.sim.replay.Replay`) for physics
        environments: render it with :func:`evobots.report.video.render_video`. A finished
        run's champion is read from ``best.json`` (its checkpoint is not needed); an
        unfinished run's best so far from its checkpoint."""
        from .runs import RunLoop
        from .runs.experiment import build_environment

        champion: Champion | None = None
        if self.finished:
            config = self.config
            env = build_environment(config)
            champion = self._champion(config, env.space)
        else:
            runner = RunLoop.open(self.path, hint="Run.resume(trust=True)")
            config, env = runner.config, runner.environment
        try:
            if not callable(getattr(env, "replay", None)):
                raise UserError(f"{self.path}: environment {config.environment.kind} is not "
                                "a physics simulation; it has nothing to replay")
            if champion is None:
                if runner.optimizer.best_genome is None:
                    raise UserError(f"{self.path}: the run has no champion yet")
                champion = runner.champion()
            return env.replay(champion, seconds=seconds, fps=fps)  # type: ignore[attr-defined]
        finally:
            env.close()

    def adapt(self, damage: str, trials: int = 20, engine: str | None = None,
              out: str | Path | None = None, video: bool = True) -> Any:
        """Recover from ``damage`` (``"missing:FL"``, ``"weak:RR_hip=0.3,friction=0.3"``...)
        by Intelligent Trial and Error over this finished run's map of elites, as
        ``evobots adapt`` does; returns the :class:`~evobots.runs.adapt.Recovery` (its
        trials, the best, the files written to ``out``, default the run directory)."""
        from .runs.adapt import adapt

        with _api_words("Run.adapt()", self.path, "Run.resume()"):
            return adapt(self.path, damage, trials=trials, engine=engine,
                         out=Path(out) if out is not None else None, video=video)

    def resume(self, workers: int | None = None, quiet: bool = True,
               trust: bool = False) -> Run:
        """Continue the run to its end (rewrites the outputs of a finished one).
        ``trust=True``: also a run holding code by value (``store_function="value"``) or a
        pickled checkpoint from an earlier evobots; loading either runs code, so only for a
        run whose author you trust."""
        from .runs import RunLoop

        with _api_words("Run.resume()", self.path, "Run.resume()"):
            RunLoop.open(self.path, workers=workers, resume=True, trust=trust,
                        hint="Run.resume(trust=True)").run(quiet=quiet)
        return self

    def plot(self, out: str | Path | None = None) -> Path:
        """Draw the fitness graph (default ``RUN_DIR/fitness.png``); returns its path, the
        file written. ``out`` needs a picture suffix (.png, .svg, .pdf...) and may not be a
        file a run owns (but this run's fitness.png)."""
        from .report.plots import plot_fitness

        rows = self.store.read_history()
        if not rows:
            raise UserError(f"{self.path}: nothing to plot yet")
        target = self._plot_target(out) if out else self.store.fitness_png
        return plot_fitness(rows, self.individuals, target, title=str(self.path))

    def _plot_target(self, out: str | Path) -> Path:
        """``out`` once it can take the plot; else a UserError naming ``out=``."""
        from .files import picture_file
        from .runs.store import OWNED, RunStore

        if not isinstance(out, str | os.PathLike):
            raise UserError(f"Run.plot(out={out!r}): must be a file path, not "
                            f"{type(out).__name__}")
        target = Path(out)
        where = f"Run.plot(out={str(out)!r})"
        if target.is_dir():
            raise UserError(f"{where}: is a folder; give a file name, such as "
                            f"{str(target / 'fitness.png')!r}")
        try:
            picture_file(target)
        except UserError as e:
            raise UserError(f"{where}: {str(e).removeprefix(f'{target}: ')}") from None
        real = Path(os.path.realpath(target))
        folder = real.parent
        if (real.name in OWNED and real != Path(os.path.realpath(self.store.fitness_png))
                and ((folder / "history.csv").exists() or RunStore(folder).exists())):
            raise UserError(f"{where}: belongs to the run {folder}; give another file name")
        return target


def run(preset: Any, *, overrides: Mapping[str, Any] | None = None, seed: int | None = None,
        out: str | Path | None = None, workers: int | None = None, force: bool = False,
        quiet: bool = True, quick: bool = False) -> Run:
    """Run a preset, a config ``.toml``, a config dict (as TOML would give it) or a
    validated config, with ``overrides`` such as ``{"optimizer.population": 50}``
    (``quick``: the config's ``[quick]`` table first, a small run); returns the finished
    :class:`Run`."""
    from .config import BaseConfig, build_config
    from .runs import RunLoop, default_run_dir

    if isinstance(preset, Mapping | BaseConfig):
        config = _config("run()", preset, overrides, seed, workers, quick=quick)
        name = config.environment.kind
        folder = Path(out) if out is not None else default_run_dir(name)
        with _api_words("run()", folder, "evobots.open_run({out}).resume()"):
            RunLoop.create(config, folder, preset=name, force=force).run(quiet=quiet)
        return Run(folder)
    if not isinstance(preset, str | os.PathLike):
        raise UserError(f"run(): preset = {_short(preset)}: give a preset name "
                        "(`evobots presets` lists them), the path of a config .toml or a "
                        "config dict")
    _check_arguments("run()", overrides, seed)
    given = Path(out) if out is not None else None
    with _api_words("run()", given, "evobots.open_run({out}).resume()"):
        config, name = build_config(os.fspath(preset), seed=seed, workers=workers,
                                    overrides=overrides, quick=quick)
        target = given if given is not None else default_run_dir(name)
        RunLoop.create(config, target, preset=name, force=force).run(quiet=quiet)
    return Run(target)


def evolve(fitness: Callable[[np.ndarray], Any], space: GenomeSpace, *, population: int = 100,
           generations: int = 50, seed: int = 0, out: str | Path | None = None,
           workers: int = 1, force: bool = False, resume: bool = False, quiet: bool = True,
           store_function: str = "reference", trust: bool = False, optimizer: str = "ga",
           **options: Any) -> Run:
    """Evolve genomes of ``space`` to maximise ``fitness``, a function of a whole batch
    (``(n, genes)`` array in, ``n`` numbers out), with the ``optimizer`` of that name
    (``"ga"``, ``"es"``, ``"cma-es"`` or a registered one); ``options`` are its other keys
    (``mutation_rate=0.05``, ``selection="rank"`` for the GA; ``sigma=0.2`` for CMA-ES...).

    The run directory (default ``runs/<function>-<time>``) is a normal run: with
    ``resume=True`` an unfinished run there continues; ``force=True`` starts it over.
    ``store_function``: ``"reference"`` keeps ``module:qualname`` and the sha256 of the
    function's source (a function defined in ``__main__`` then resumes only here, through
    ``evolve(..., resume=True)``); ``"value"`` also keeps the function itself (cloudpickle),
    which ``evobots resume --trust`` and ``Run.resume(trust=True)`` load. ``trust=True``
    lets ``resume`` read a pickled checkpoint written by an earlier evobots.
    """
    from .config import validate
    from .environments.function import function_keys, live_function, space_keys
    from .runs import RunLoop, default_run_dir

    name = getattr(fitness, "__name__", "function")
    if not callable(fitness):
        raise UserError(f"evolve(): fitness must be a function, not {type(fitness).__name__}")
    data = {
        "environment": {"kind": "function"},
        "seed": seed,
        "description": f"evobots.evolve({name})",
        "optimizer": {"kind": optimizer, "population": population,
                      "generations": generations, **options},
        "run": {"workers": workers},
        "function": {**function_keys(fitness, store_function),  # type: ignore[arg-type]
                     **space_keys(space)},
    }
    path = Path(out) if out is not None else default_run_dir(
        name if name.isidentifier() else "function")
    if isinstance(workers, int) and workers > 1:
        _sendable(fitness, workers)
    with live_function(fitness), _api_words("evolve()", path, "evolve(..., resume=True)"):
        config = validate(data, "evolve()")
        if resume and (path / "checkpoint").exists():
            RunLoop.open(path, workers=workers, resume=True, trust=trust,
                        hint="evolve(..., trust=True)").run(quiet=quiet)
        else:
            RunLoop.create(config, path, preset="function", force=force).run(quiet=quiet)
    return Run(path)


def open_run(path: str | Path) -> Run:
    """Open a run directory (finished or not) to read its history and champion."""
    return Run(path)


def _short(value: Any) -> str:
    """``repr(value)``, cut to fit one line of a message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _sendable(fitness: Callable[..., Any], workers: int) -> None:
    """A UserError unless ``fitness`` can be sent to worker processes (pickled by value)."""
    import cloudpickle

    try:
        cloudpickle.dumps(fitness)
    except Exception as e:  # noqa: BLE001 - whatever it holds that cannot be sent
        name = getattr(fitness, "__qualname__", None) or type(fitness).__name__
        raise UserError(f"evolve(workers={workers}): the fitness function {name} cannot be "
                        f"sent to worker processes ({type(e).__name__}: {e}); use workers=1, "
                        "or make what it holds at module level".splitlines()[0]) from None


#: The command line's flags as the API's arguments, in messages of the layers below.
_FLAGS = (("evolve(): optimizer.kind = ", "evolve(): optimizer = "),
          ("--force", "force=True"), ("--seed: ", "{call}: "),
          ("--workers: run.workers = ", "{call}: workers = "), ("--workers: ", "{call}: "),
          ("evolve(): run.workers = ", "evolve(): workers = "))
#: evolve()'s optimizer keys are its own keyword arguments: ``population``, not
#: ``optimizer.population``.
_GA_KEY = re.compile(r"^evolve\(\): optimizer\.(\w+) = ")


@contextlib.contextmanager
def _api_words(call: str, path: Path | None, resume: str) -> Iterator[None]:
    """UserErrors raised inside, told in the API's argument names (``out=``, ``force=True``,
    ``resume``) instead of the command line's (``--out``, ``--force``, ``evobots resume``)."""
    try:
        yield
    except UserError as e:
        text = str(e)
        if path is not None:
            text = text.replace(f"`evobots resume {path}`",
                                resume.format(out=repr(str(path))))
            text = text.replace(f"--out {path}", f"{call}: out={str(path)!r}")
        for flag, words in _FLAGS:
            text = text.replace(flag, words.format(call=call))
        text = _GA_KEY.sub(r"evolve(): \1 = ", text)
        if text != str(e):
            e.args = (text, *e.args[1:])
        raise


def export_champion(runner: Any, fmt: str, out: Path | None, default_name: str,
                    flag: str = "--out") -> Path:
    """Write the champion of an opened run in ``fmt`` (a format its environment exports) to
    ``out`` (default ``RUN_DIR/default_name``); returns the file written. ``flag``: how a
    bad ``out`` is named in the message."""
    from .files import writable_file
    from .report.render import export

    try:
        if runner.optimizer.best_genome is None:
            raise UserError(f"{runner.store.root}: the run has no champion yet")
        out = writable_file(out, flag) if out else runner.store.root / default_name
        try:
            made = runner.environment.export(runner.champion(), fmt, out)
            # A model file is written by the environment; a program is an artifact that
            # report/ writes.
            return made if isinstance(made, Path) else export(made, fmt, out)
        except OSError as e:
            raise UserError(f"{flag} {out}: cannot write ({e.strerror})") from None
    finally:
        runner.environment.close()


def make(config: Any, *, overrides: Mapping[str, Any] | None = None,
         seed: int | None = None, quick: bool = False) -> Any:
    """An experiment assembled in memory, stepped without any I/O: ``ask()`` / ``tell()``,
    ``step()``, ``evolve()``, ``best``, ``history`` (the rows ``history.csv`` would get).

    ``config``: a dict (a config as TOML would give it, either form), a preset name, the
    path of a config ``.toml``, or a validated config; ``overrides``: dotted keys to values
    (``{"optimizer.kind": "cma-es"}``); ``seed``: the run's seed; ``quick``: apply the
    config's ``[quick]`` table (a small run), before ``overrides``."""
    from .runs.experiment import Experiment

    validated = _config("make()", config, overrides, seed, quick=quick)
    with _api_words("make()", None, ""):
        return Experiment.assemble(validated, history=True)


def _config(call: str, config: Any, overrides: Mapping[str, Any] | None,
            seed: int | None, workers: int | None = None, quick: bool = False) -> Any:
    """A validated config from what :func:`make` and :func:`run` accept."""
    from .config import BaseConfig, build_config, resolve

    _check_arguments(call, overrides, seed)
    with _api_words(call, None, ""):
        if isinstance(config, BaseConfig):
            if not overrides and seed is None and workers is None and not quick:
                return config
            config = config.model_dump(mode="json", exclude_none=True)
        if isinstance(config, Mapping):
            return resolve(config, call, seed=seed, workers=workers, overrides=overrides,
                           overrides_from=f"{call}: overrides", quick=quick)
        if isinstance(config, str | os.PathLike):
            return build_config(os.fspath(config), seed=seed, workers=workers,
                                overrides=overrides, overrides_from=f"{call}: overrides",
                                quick=quick)[0]
    raise UserError(f"{call}: config = {_short(config)}: give a dict, a preset name "
                    "(`evobots presets` lists them), the path of a config .toml or a "
                    "validated config")


def _check_arguments(call: str, overrides: Any, seed: Any) -> None:
    """One-line UserErrors for ``overrides`` that are no mapping and a ``seed`` that is no
    int >= 0 (None is fine for both)."""
    if overrides is not None and not isinstance(overrides, Mapping):
        raise UserError(f"{call}: overrides = {_short(overrides)}: must be a dict of dotted "
                        "keys to values, e.g. {'optimizer.population': 50}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise UserError(f"{call}: seed = {_short(seed)}: must be an int >= 0 (or None: the "
                        "preset's seed)")


def sweep(spec: str | os.PathLike[str], *, out: str | Path | None = None,
          seeds: int | None = None, quick: bool = False, workers: int | None = None,
          executor: str = "local", address: str | None = None, db: str | None = None,
          force: bool = False, trust: bool = False, quiet: bool = True) -> Any:
    """Run a sweep (a name from ``evobots sweeps`` or a sweep ``.toml``) as ``evobots
    sweep`` does: finished runs are kept, unfinished ones resumed, the tables and plots
    written. Returns its :class:`~evobots.runs.sweep_driver.SweepResult`: ``out``,
    ``outputs`` (the files written), ``runs``, ``failed`` (run -> one-line error), ``db``."""
    import sys

    from .runs.sweep import default_out, execute_sweep, load_sweep

    if not isinstance(spec, str | os.PathLike):
        raise UserError(f"sweep(): spec = {_short(spec)}: give a sweep's name (`evobots "
                        "sweeps` lists them) or the path of a sweep .toml")
    with _api_words("sweep()", Path(out) if out is not None else None, "sweep()"):
        loaded = load_sweep(os.fspath(spec))
        folder = Path(out) if out is not None else default_out(loaded.label, quick)

        def say(text: str) -> None:
            print(text, file=sys.stderr, flush=True)

        return execute_sweep(loaded, folder, seeds=seeds, quick=quick, workers=workers,
                             report=None if quiet else say, executor=executor,
                             address=address, db=db, force=force, trust=trust,
                             hint="sweep(..., trust=True)")


def report(folder: str | Path, out: str | Path | None = None, *,
           force: bool = False) -> list[Path]:
    """Write the HTML report of a run or sweep folder (default ``FOLDER/report.html``, as
    ``evobots report``); returns the files written."""
    from .report.html import write_report

    with _api_words("report()", None, ""):
        return list(write_report(Path(folder), Path(out) if out is not None else None,
                                 force=force))
