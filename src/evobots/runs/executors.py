"""Sweep executors: where a sweep's runs execute (this process, or a Ray cluster).

The sweep driver (:func:`evobots.runs.sweep.run_sweep`) turns every run it has to do into a
:class:`RunJob`, plain picklable data, and hands a list of them to an :class:`Executor`,
which runs them (one after another, or several at once on other machines) and calls
``done`` with each :class:`RunOutcome` as it arrives. ``done`` is where the driver records
the outcome in the results database: executors and their workers never write to it.

A job runs through :func:`execute`, the same function wherever it runs: register the parts
the config names, validate the config, create (or resume) the run directory and evolve to
the end. Any exception inside the run becomes a ``"failed"`` outcome with a one-line error,
so one crashing run never stops a sweep. A worker that does not share the driver's
filesystem runs the job in a folder of its own and sends the folder back zipped
(:func:`pack_run`, ``RunOutcome.files``); the driver unpacks it (:func:`unpack_run`).

Executors are registered by name in :data:`evobots.registry.EXECUTORS` and made as
``cls(address=..., workers=...)``.
"""

from __future__ import annotations

import io
import socket
import time
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any, Protocol

from ..errors import UserError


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
    #: A checkpoint exists: resume it (``Runner.open(..., resume=True)``), else start over.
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


class Executor(Protocol):
    """Runs jobs and reports each outcome through ``done`` (in any order). ``run`` returns
    when every job it started has been reported.

    ``start(job)`` is called just before a job begins, when a slot is free: the driver
    claims it there (``False``: another sweep process holds it, skip it). So a run reads
    "running" only while it runs, and an executor of N slots starts the next job as soon
    as any one ends, with no wave waiting for its slowest run."""

    def run(self, jobs: Sequence[RunJob], done: Done, start: Start | None = None) -> None: ...

    def close(self) -> None: ...


def error_line(e: BaseException) -> str:
    """``"Type: message"`` on one line (the message's first line)."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


def open_runner(job: RunJob, where: Path, environment: Any = None) -> Any:
    """The job's :class:`~evobots.runs.runner.Runner` in ``where``: its checkpoint resumed,
    or the run started over (``environment``: one to share, see evobots.runs.lockstep)."""
    from ..config import validate
    from .runner import Runner

    if job.resume:
        return Runner.open(where, workers=job.workers, resume=True, environment=environment,
                           trust=job.trust, hint=job.hint)
    config = validate(job.config, f"run {job.name}")
    return Runner.create(config, where, preset=job.preset, workers=job.workers, force=True,
                         environment=environment, trust=job.trust, hint=job.hint)


def execute(job: RunJob, run_dir: Path | None = None) -> RunOutcome:
    """Run one job in this process, in ``run_dir`` (default: the job's own run_dir).

    Never raises for a failure of the run: any exception (a config the worker refuses, an
    environment raising, a full disk) is a ``"failed"`` outcome with its one-line error.
    KeyboardInterrupt (and SystemExit) do propagate: stopping the sweep is not a run failing.
    """
    from ..registry import register_parts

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


class LocalExecutor:
    """Runs the jobs in this process (the default executor): one after another, except
    that the seeds of a cell whose environment ignores the run's seed are stepped together,
    their genomes scored in one batch (:mod:`evobots.runs.lockstep`), each run still the
    one it is alone."""

    #: How many jobs it runs at once.
    slots = 1

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        if address:
            raise UserError(f"--address {address}: only for --executor ray (the local "
                            "executor runs in this process)")
        self.workers = workers

    def run(self, jobs: Sequence[RunJob], done: Done, start: Start | None = None) -> None:
        from .lockstep import groups, run_group

        for group in groups(jobs):
            run_group(group, done, start)

    def close(self) -> None:
        pass


# ---------------------------------------------------------------------------- files
def pack_run(run_dir: Path) -> bytes:
    """The files of a run directory as a zip (for a worker on another machine); the lock
    file and temp files stay behind."""
    buf = io.BytesIO()
    root = Path(run_dir)
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(root.rglob("*")):
            rel = path.relative_to(root)
            if path.is_file() and rel.name != ".lock" and not rel.name.endswith(".tmp"):
                z.write(path, rel.as_posix())
    return buf.getvalue()


def unpack_run(data: bytes, run_dir: Path) -> None:
    """Write the files of :func:`pack_run` into ``run_dir``, replacing those there. A
    member naming a path outside the folder is refused."""
    root = Path(run_dir)
    root.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        for info in z.infolist():
            rel = PurePosixPath(info.filename)
            if rel.is_absolute() or ".." in rel.parts or info.is_dir():
                if info.is_dir():
                    continue
                raise UserError(f"{run_dir}: the run's files name {info.filename!r}, "
                                "outside its folder")
            target = root.joinpath(*rel.parts)
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(f".{target.name}.tmp")
            tmp.write_bytes(z.read(info))
            tmp.replace(target)
