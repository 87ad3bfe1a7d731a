"""The sweep driver: every cell × seed through an executor, each run recorded in the
results database as it starts, beats and ends, then the sweep's tables.

Runs live in ``OUT/<name>/``, each a normal run directory. Running a sweep again skips the
finished runs, resumes the unfinished ones and starts the missing ones, so a killed sweep
goes on where it stopped. Before the first run, ``OUT/sweep.json`` says what the sweep is
and which run is which cell (for reports). Every run is a row of the results database
(``OUT/results.db``, or ``--db``; see runs/db.py and docs/results.md), which the driver
alone writes: pending, running (with a heartbeat), finished or failed. A run that raises is
recorded failed with its one-line error while the others go on (its Note in table.md reads
"failed: <error>"), and the next sweep retries it.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..config import build_config
from ..errors import UserError
from .store import RunStore, atomic_write_text
from .summary import read_run_summary
from .sweep_folder import (
    SWEEP_ID_FILE,
    check_out,
    check_runs,
    new_folders,
    read_sweep_id,
    remove_new,
    sweep_identity,
    sweep_record,
)
from .sweep_spec import MAX_RUNS, Cell, Sweep
from .sweep_tables import write_outputs

if TYPE_CHECKING:
    from .db import Heartbeat, ResultsDB, RunState
    from .executors import Executor, RunJob, RunOutcome

Report = Callable[[str], None]


@dataclass
class SweepResult:
    """What a sweep did: its outputs, and the runs that failed (name -> one-line error)."""

    out: Path
    outputs: list[Path]
    runs: int
    failed: dict[str, str]
    #: Runs another live driver holds (left alone).
    elsewhere: list[str]
    db: str


def run_sweep(sweep: Sweep, out: Path, *, seeds: int | None = None, quick: bool = False,
              workers: int | None = None, report: Report | None = None,
              executor: str = "local", address: str | None = None,
              db: str | None = None, force: bool = False,
              max_runs: int | None = MAX_RUNS, trust: bool = False) -> list[Path]:
    """Run every cell (skipping finished runs), then write the table and the plot.
    :func:`execute_sweep` does the same and also says which runs failed."""
    return execute_sweep(sweep, out, seeds=seeds, quick=quick, workers=workers,
                         report=report, executor=executor, address=address, db=db,
                         force=force, max_runs=max_runs, trust=trust).outputs


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this machine (one of another user counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return True
    return True


def _silent(text: str) -> None:
    pass


def cell_configs(sweep: Sweep, cells: list[Cell], quick: bool) -> dict[str, Any]:
    """Every cell's config (and preset), built before the first run starts: a typo in the
    last axis value must not cost the hours the first runs take."""
    configs = {}
    for c in cells:
        configs[c.name] = build_config(sweep.spec.base, seed=c.seed, overrides=c.overrides,
                                       overrides_from=f"{sweep.source}: run {c.name}")
    if sweep.spec.quick and not quick and cells:
        # [quick]'s keys are checked even when this sweep is not quick.
        build_config(sweep.spec.base, seed=cells[0].seed,
                     overrides=cells[0].overrides | sweep.spec.quick,
                     overrides_from=f"{sweep.source}: quick")
    return configs


def check_engines(sweep: Sweep, configs: dict[str, Any]) -> None:
    """A cell whose physics engine this install lacks (PyBullet without its extra) is one
    line naming the run and the extra, before the first run starts; not, hours later, every
    such run recorded failed."""
    from ..sim.backend import require_engine

    for name, (config, _) in configs.items():
        engine = getattr(getattr(config, "physics", None), "engine", None)
        if isinstance(engine, str):
            try:
                require_engine(engine, f"physics.engine = {engine!r}")
            except UserError as e:
                raise UserError(f"{sweep.source}: run {name}: {e}") from None


def execute_sweep(sweep: Sweep, out: Path, *, seeds: int | None = None, quick: bool = False,
                  workers: int | None = None, report: Report | None = None,
                  executor: str = "local", address: str | None = None,
                  db: str | None = None, force: bool = False,
                  max_runs: int | None = MAX_RUNS, trust: bool = False,
                  hint: str | None = None) -> SweepResult:
    """Run every cell × seed through ``executor``, recording each run in the results
    database ``db`` (default OUT/results.db): finished runs are skipped, unfinished and
    stale ones resumed from their checkpoints, and a run that raises is recorded failed
    while the others go on.

    Refused in one line before anything is written: more than ``max_runs`` runs, a bad
    config in any cell (or in [quick]), a folder that is another sweep's, a run directory
    or (without ``force``) a folder of other files, and a finished or checkpointed run
    whose config is not the one the sweep now gives it. ``trust``: read what only a trusted
    run directory may hold (a pickled checkpoint of an earlier evobots, code by value);
    ``hint``: how a run refused for it says so (default ``evobots sweep SWEEP --trust``)."""
    from ..files import writable_folder
    from ..registry import EXECUTORS
    from .db import ResultsDB, database_url, shown_url

    cells = sweep.cells(seeds, quick, max_runs)
    configs = cell_configs(sweep, cells, quick)
    if executor == "local":  # a cluster's machines have their own installs
        check_engines(sweep, configs)
    url = database_url(db, out)
    check_out(sweep, out, force)
    check_runs(sweep, out, cells, configs, quick)
    read_sweep_id(out / SWEEP_ID_FILE)
    origin = f"--db {shown_url(url)}" if db else str(out / "results.db")
    # The executor and the database before anything is written: a bad --address or an
    # unreachable --db is one line, with nothing left behind.
    runner = EXECUTORS.get(executor)(address=address, workers=workers)
    made = new_folders(out)
    try:
        writable_folder(out, f"--out {out}")
        results = ResultsDB(url, writer=True, origin=origin)
    except BaseException:
        runner.close()
        remove_new(made)
        raise
    try:
        try:
            sweep_id, ids = record_sweep(results, sweep, out, cells, configs, db)
        except BaseException:
            if made:
                results.close()
                remove_new(made)
            raise
        driver = SweepDriver(results, sweep_id, ids, cells, out, report or _silent)
        spec = sweep.label if sweep.source == f"sweep {sweep.label}" else sweep.source
        jobs = driver.plan(configs, workers=workers, trust=trust,
                           hint=hint or f"`evobots sweep {spec} --out {out} --trust`")
        driver.run(runner, jobs)
    finally:
        try:
            runner.close()
        finally:
            results.close()
    outputs = write_outputs(sweep, out, cells, driver.failed)
    return SweepResult(out, outputs, len(cells), driver.failed, driver.elsewhere, url)


def record_sweep(results: ResultsDB, sweep: Sweep, out: Path, cells: list[Cell],
                 configs: dict[str, Any], db: str | None) -> tuple[int, dict[str, int]]:
    """sweep.json, sweep-id.json and the sweep's rows in the database: its id, and each
    run's id by name."""
    from .config_record import config_record

    atomic_write_text(out / "sweep.json", json.dumps(sweep_record(sweep, cells), indent=2)
                      + "\n")
    sweep_id = results.ensure_sweep(
        sweep_identity(out, db), name=sweep.label, description=sweep.spec.description,
        source=sweep.source, spec=sweep.text or sweep.spec.model_dump_json(),
        base=sweep.spec.base, metrics=sweep.spec.metrics, out=out)
    ids = results.ensure_runs(sweep_id, cells, {
        c.name: config_record(configs[c.name][0])[1] for c in cells})
    return sweep_id, ids


class SweepDriver:
    """The runs of one sweep as its driver dispatches them: which to skip, which another
    live driver holds, which to run; each run claimed as it starts and recorded as it
    ends."""

    def __init__(self, results: ResultsDB, sweep_id: int, ids: dict[str, int],
                 cells: list[Cell], out: Path, say: Report) -> None:
        self.results = results
        self.sweep_id = sweep_id
        self.ids = ids
        self.cells = cells
        self.out = out
        self.say = say
        self.host = socket.gethostname()
        self.index = {c.name: i for i, c in enumerate(cells, 1)}
        #: Runs that failed here: name -> one-line error.
        self.failed: dict[str, str] = {}
        #: Runs another live driver holds (left alone).
        self.elsewhere: list[str] = []
        #: Runs held by a process of this machine that is gone: claimed from it.
        self.orphans: dict[str, int] = {}
        self.jobs: dict[str, RunJob] = {}
        self.heart: Heartbeat | None = None

    def head(self, name: str) -> str:
        return f"[{self.index[name]}/{len(self.cells)}] {name}"

    def plan(self, configs: dict[str, Any], *, workers: int | None, trust: bool,
             hint: str) -> list[RunJob]:
        """The jobs to run: every run but the finished ones (recorded finished, where the
        database did not know) and those another live sweep process holds."""
        from ..registry import parts_of
        from .executors import RunJob

        states = {s.name: s for s in self.results.states(self.sweep_id)}
        with self.results.begin() as conn:
            now = self.results.now(conn)
            stale_before = self.results.stale_before(conn)
        jobs: list[RunJob] = []
        for c in self.cells:
            run_dir = self.out / c.name
            store = RunStore(run_dir)
            if store.best.exists():
                self.say(f"{self.head(c.name)}: finished before, skipped")
                self._adopt_finished(c.name, run_dir, states[c.name])
                continue
            if self._held_elsewhere(c.name, states[c.name], now, stale_before):
                continue
            config, preset = configs[c.name]
            jobs.append(RunJob(name=c.name, run_dir=str(run_dir.resolve()),
                               config=config.model_dump(mode="json"),
                               parts=parts_of(config.parts()), preset=preset,
                               workers=workers, resume=store.checkpoint.exists(),
                               trust=trust, hint=hint))
        self.jobs = {j.name: j for j in jobs}
        return jobs

    def _adopt_finished(self, name: str, run_dir: Path, state: RunState) -> None:
        """A run finished without the database knowing (a driver killed between best.json
        and its write, or a new --db): the run directory decides."""
        if state.status == "finished":
            return
        self.results.record(self.ids[name], status="finished", error=None, host=state.host,
                            started=None, finished=RunStore(run_dir).best.stat().st_mtime,
                            data=read_run_summary(run_dir))

    def _held_elsewhere(self, name: str, state: RunState, now: float,
                        stale_before: float) -> bool:
        """Whether another live sweep process holds the run (then left alone); one of this
        machine whose process is gone is taken over."""
        if state.status != "running" or (state.heartbeat or 0) < stale_before:
            return False
        if (state.host == self.host and state.pid is not None
                and state.pid != os.getpid() and not pid_alive(state.pid)):
            self.say(f"{self.head(name)}: its sweep process ({self.host}, pid {state.pid}) "
                     "is gone; taking it over")
            self.orphans[name] = state.pid
            return False
        who = (state.host or "?") + (f", pid {state.pid}" if state.pid else "")
        age = max(0.0, now - (state.heartbeat or now))
        self.say(f"{self.head(name)}: another sweep process ({who}) holds it, left alone "
                 f"(last heartbeat {age:.0f} s ago; if that process is gone, the run is "
                 f"stale {now - stale_before:.0f} s after it)")
        self.elsewhere.append(name)
        return True

    def run(self, executor: Executor, jobs: list[RunJob]) -> None:
        """The jobs through ``executor``, their heartbeats kept while they execute; what
        this driver still holds when it stops (Ctrl-C, an error) is pending again."""
        from .db import Heartbeat

        with Heartbeat(self.results, warn=self.say) as heart:
            self.heart = heart
            try:
                if jobs:
                    executor.run(jobs, self.done, self.start)
            finally:
                self.results.release(heart.held())

    def start(self, job: RunJob) -> bool:
        """Claim a run just before it begins; False leaves it to whoever has it."""
        assert self.heart is not None
        head = self.head(job.name)
        if (Path(job.run_dir) / "best.json").exists():
            # Another sweep process finished it since this one listed its runs.
            self.say(f"{head}: finished meanwhile by another sweep process, skipped")
            return False
        # The folder says the run is unfinished, so a "finished" row is stale: the run
        # folder wins. (A driver records a run finished only after its best.json.)
        if not self.results.claim(self.ids[job.name], self.host, pid=os.getpid(),
                                  orphan_of=self.orphans.get(job.name), finished=True):
            self.say(f"{head}: another sweep process holds it, left alone")
            self.elsewhere.append(job.name)
            return False
        self.heart.add(self.ids[job.name])
        self.say(f"{head}: {'resuming' if job.resume else 'running'}")
        return True

    def done(self, outcome: RunOutcome) -> None:
        """Record a run's outcome with what its directory holds, in one transaction."""
        from .executors import error_line, unpack_run

        assert self.heart is not None
        job = self.jobs[outcome.name]
        head = self.head(job.name)
        status, error = outcome.status, outcome.error
        try:
            if outcome.files is not None:
                unpack_run(outcome.files, Path(job.run_dir))
            data = read_run_summary(Path(job.run_dir))
        except (UserError, OSError, ValueError) as e:
            status, error = "failed", f"cannot read the run's files: {error_line(e)}"
            data = read_run_summary(Path(job.run_dir))
        if status == "finished" and data.best is None:
            status, error = "failed", "the run ended without writing best.json"
        self.results.record(self.ids[job.name], status=status, error=error,
                            host=outcome.host, started=outcome.started,
                            finished=outcome.finished, data=data)
        self.heart.discard(self.ids[job.name])
        if status == "failed":
            self.failed[job.name] = error or "failed"
            self.say(f"{head}: failed: {error}")
        else:
            fitness = (data.best or {}).get("fitness")
            shown = f"{fitness:.6g}" if isinstance(fitness, int | float) else str(fitness)
            self.say(f"{head}: best fitness {shown}")
