"""Sweep executors: where a sweep's runs execute (this process, or a Ray cluster).

The sweep driver (:func:`evobots.runs.sweep.run_sweep`) turns every run it has to do into a
:class:`RunJob`, plain picklable data, and hands a list of them to an :class:`Executor`,
which runs them (one after another, or several at once on other machines) and calls
``done`` with each :class:`RunOutcome` as it arrives. ``done`` is where the driver records
the outcome in the results database: executors and their workers never write to it.

A job runs through :func:`~evobots.runs.jobs.execute` (with :class:`RunJob` and
:class:`RunOutcome` in :mod:`evobots.runs.jobs`, named here too), the same function
wherever it runs. A worker that does not share the driver's
filesystem runs the job in a folder of its own and sends the folder back zipped
(:func:`pack_run`, ``RunOutcome.files``); the driver unpacks it (:func:`unpack_run`).

Executors are registered by name in :data:`evobots.registry.EXECUTORS` and made as
``cls(address=..., workers=...)``.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Sequence
from pathlib import Path, PurePosixPath
from typing import Protocol

from ..errors import UserError
from .jobs import Done, RunJob, RunOutcome, Start, error_line, execute, open_runner
from .lockstep import groups, run_group

__all__ = ["Done", "Executor", "LocalExecutor", "RunJob", "RunOutcome", "Start",
           "error_line", "execute", "open_runner", "pack_run", "unpack_run"]


class Executor(Protocol):
    """Runs jobs and reports each outcome through ``done`` (in any order). ``run`` returns
    when every job it started has been reported.

    ``start(job)`` is called just before a job begins, when a slot is free: the driver
    claims it there (``False``: another sweep process holds it, skip it). So a run reads
    "running" only while it runs, and an executor of N slots starts the next job as soon
    as any one ends, with no wave waiting for its slowest run."""

    def run(self, jobs: Sequence[RunJob], done: Done, start: Start | None = None) -> None: ...

    def close(self) -> None: ...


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
