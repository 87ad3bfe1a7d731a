"""Runs of one sweep cell stepped together: every seed's genomes scored in one batch.

A sweep repeats each cell over seeds. Where the environment is a pure function of its
settings and every individual's key (``Environment.seeded`` False: the CGP benchmarks, the
light field, OneMax, x²), the seeds of a cell share one environment and
one evaluator, and every generation all their genomes go to it at once
(:func:`~evobots.runs.experiment.step_together`). Each run is still a run of its own: its
own optimizer, run directory, history, checkpoints and outputs, exactly those it gets run
alone (``tests/test_lockstep.py``). What it buys is a full batch for a vectorised
environment: one (1+4)-ES asks for 4 CGP graphs a generation and pays Python's cost per
generation for them; 20 seeds fill one kernel call with 80 (``docs/benchmarks.md``: 1.4 to
1.6 times the evaluations per second, history rows included).

If anything in a batch raises, which run caused it cannot be told: the runs that had not
finished let go of their folders and are run one at a time instead, each resuming from its
own checkpoint, so a failing run fails alone and the others lose nothing.
"""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .jobs import Done, RunJob, RunOutcome, Start, error_line, execute, open_runner

if TYPE_CHECKING:
    from .run_loop import RunLoop

#: Fewer jobs than this in a group are run one at a time (nothing to batch).
MIN_GROUP = 2


def lockstep_key(job: RunJob) -> str | None:
    """Jobs of equal keys can be stepped together: the same config but for the seed (and
    ``[run]`` and the description, which never change results), the same preset and
    workers, and an environment that ``seeded`` says ignores the run's seed. None: the job
    runs alone."""
    from ..registry import ENVIRONMENTS, register_parts

    register_parts(job.parts)
    try:
        env_class = ENVIRONMENTS.get(job.config["environment"]["kind"])
    except Exception:  # noqa: BLE001 - a config the run itself will refuse: alone
        return None
    if getattr(env_class, "seeded", True):
        return None
    rest = {k: v for k, v in job.config.items()
            if k not in ("seed", "run", "description", "evaluator")}
    return json.dumps([rest, job.config.get("evaluator", {}).get("kind"), job.preset,
                       job.workers], sort_keys=True, default=str)


def groups(jobs: Sequence[RunJob]) -> list[list[RunJob]]:
    """The jobs in groups to step together (first-come order), singletons for the rest."""
    keyed: dict[str, list[RunJob]] = {}
    out: list[list[RunJob]] = []
    for job in jobs:
        key = lockstep_key(job)
        if key is None:
            out.append([job])
        elif key in keyed:
            keyed[key].append(job)
        else:
            keyed[key] = [job]
            out.append(keyed[key])
    return out


def run_group(jobs: Sequence[RunJob], done: Done, start: Start | None = None,
              alone: Callable[[RunJob], Any] | None = None) -> None:
    """Run ``jobs`` (one lockstep group) in this process, reporting each through ``done``
    as it ends. ``alone(job)`` runs one job by itself (default
    :func:`evobots.runs.jobs.execute`): groups too small to batch, and the fallback."""
    alone = alone or execute
    claimed = [j for j in jobs if start is None or start(j)]
    if len(claimed) < MIN_GROUP:
        for job in claimed:
            done(alone(job))
        return
    _stepped_together(claimed, done, alone)


def _stepped_together(jobs: Sequence[RunJob], done: Done,
                      alone: Callable[[RunJob], Any]) -> None:
    from ..evaluation import make_evaluator
    from .experiment import step_together
    from .run_loop import worker_count

    host = socket.gethostname()
    started = time.time()
    runners: dict[str, RunLoop] = {}
    environment = None
    for job in jobs:
        try:
            runner = open_runner(job, Path(job.run_dir), environment)
        except Exception as e:  # noqa: BLE001 - this run's failure, the others go on
            done(RunOutcome(job.name, "failed", error_line(e), host, started, time.time()))
            continue
        environment = environment or runner.environment
        runners[job.name] = runner
    if not runners:
        return
    by_name = {j.name: j for j in jobs}

    def finish(name: str) -> None:
        r = runners.pop(name)
        try:
            r.complete(quiet=True)
        except Exception as e:  # noqa: BLE001 - writing one run's outputs failed
            done(RunOutcome(name, "failed", error_line(e), host, started, time.time()))
        else:
            done(RunOutcome(name, "finished", None, host, started, time.time()))
        finally:
            r.release()

    for name in [n for n, r in runners.items() if r.optimizer.done]:
        finish(name)  # resumed after its evolution had ended: its outputs only
    if not runners:
        return
    first = next(iter(runners.values()))
    workers = worker_count(first.requested_workers,
                           sum(r.config.optimizer.population for r in runners.values()),
                           warn=False)
    evaluator = None
    try:
        while runners:
            live = list(runners.items())
            try:
                if evaluator is None:
                    evaluator = make_evaluator(first.environment, workers,
                                               first.config.evaluator.kind)
                rows = step_together([r.experiment for _, r in live], evaluator.evaluate)
                for (_, r), row in zip(live, rows, strict=True):
                    r.record(row)
            except Exception:  # noqa: BLE001 - whose fault is unknown: each run alone
                _one_at_a_time(runners, by_name, done, alone)
                return
            for name, r in live:
                if r.optimizer.done:
                    finish(name)
    finally:
        if evaluator is not None:
            evaluator.close()


def _one_at_a_time(runners: dict[str, RunLoop], jobs: dict[str, RunJob], done: Done,
                   alone: Callable[[RunJob], Any]) -> None:
    """Run the group's unfinished runs one by one, each from its own last checkpoint
    (written only after a generation was told; what it logged since is cut back to it), so
    nothing of the batch that failed remains and a failing run fails alone."""
    from .store import RunStore

    names = list(runners)
    for name in names:
        runners.pop(name).release()
    for name in names:
        job = jobs[name]
        done(alone(replace(job, resume=RunStore(Path(job.run_dir)).checkpoint.exists())))
