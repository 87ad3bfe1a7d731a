"""A sweep's job and how it ends: :class:`RunJob` (plain data), :class:`RunOutcome`, and
:func:`execute`, which runs one job in this process wherever it is sent.

Every executor (:mod:`evobots.runs.executors`) and the lockstep groups
(:mod:`evobots.runs.lockstep`) run jobs through these, so they live apart from both.
A job runs through :func:`execute`: register the parts the config names, validate the
config, create (or resume) the run directory and evolve to the end. Any exception inside
the run becomes a ``"failed"`` outcome with a one-line error, so one crashing run never
stops a sweep.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import validate
from ..registry import register_parts
from .run_loop import RunLoop


@dataclass(frozen=True)
class RunJob:
    """Everything a worker needs to do one run of a sweep, as plain picklable data."""

    #: The run name: the folder name under the sweep directory.
    name: str
    #: The absolute path of the run directory (on the driver's filesystem).
    run_dir: str
    #: The validated config, ``config.model_dump(mode="json")``.
    config: dict[str, Any]
    #: The classes of the parts it names, ``registry.parts_of(config.parts())``.
    parts: dict[str, dict[str, Any]]
    #: The preset (or file stem) the config came from, for the run's config.toml header.
    preset: str
    #: Evaluation processes for this run (None: the config's ``run.workers``).
    workers: int | None
    #: A checkpoint exists: resume it (``RunLoop.open(..., resume=True)``), else start over.
    resume: bool
    #: The user trusts the run directories (a pickled checkpoint of an earlier evobots, a
    #: config holding code by value): ``--trust``.
    trust: bool = False
    #: How the refusal of such a run says to trust it (the sweep's own command).
    hint: str | None = None


@dataclass
class RunOutcome:
    """How one job ended."""

    name: str
    #: "finished" or "failed".
    status: str
    #: For a failed run, one line: the exception's type and message.
    error: str | None
    #: The machine the run executed on.
    host: str
    #: Unix times (seconds) on that machine.
    started: float
    finished: float
    #: The run directory zipped (:func:`pack_run`), when the run executed where the driver's
    #: filesystem is not; the driver unpacks it into the job's run_dir.
    files: bytes | None = None


Done = Callable[[RunOutcome], None]
Start = Callable[[RunJob], bool]


def error_line(e: BaseException) -> str:
    """``"Type: message"`` on one line (the message's first line)."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


def open_runner(job: RunJob, where: Path, environment: Any = None) -> Any:
    """The job's :class:`~evobots.runs.run_loop.RunLoop` in ``where``: its checkpoint resumed,
    or the run started over (``environment``: one to share, see evobots.runs.lockstep)."""
    if job.resume:
        return RunLoop.open(where, workers=job.workers, resume=True, environment=environment,
                           trust=job.trust, hint=job.hint)
    config = validate(job.config, f"run {job.name}")
    return RunLoop.create(config, where, preset=job.preset, workers=job.workers, force=True,
                         environment=environment, trust=job.trust, hint=job.hint)


def execute(job: RunJob, run_dir: Path | None = None) -> RunOutcome:
    """Run one job in this process, in ``run_dir`` (default: the job's own run_dir).

    Never raises for a failure of the run: any exception (a config the worker refuses, an
    environment raising, a full disk) is a ``"failed"`` outcome with its one-line error.
    KeyboardInterrupt (and SystemExit) do propagate: stopping the sweep is not a run failing.
    """
    where = Path(run_dir) if run_dir is not None else Path(job.run_dir)
    host = socket.gethostname()
    started = time.time()
    try:
        register_parts(job.parts)
        runner = open_runner(job, where)
        try:
            runner.run(quiet=True)
        finally:
            # The runner holds the run directory's lock: let go of it now, not whenever
            # the garbage collector gets to it, so a retry in this process can take it.
            runner.release()
    except Exception as e:  # noqa: BLE001 - any failure of the run is the run's outcome
        return RunOutcome(job.name, "failed", error_line(e), host, started, time.time())
    return RunOutcome(job.name, "finished", None, host, started, time.time())
