"""The Ray sweep executor: a sweep's whole runs spread over the machines of a Ray cluster.

Every :class:`~evobots.runs.executors.RunJob` becomes one Ray task calling
:func:`~evobots.runs.executors.execute`, holding as many CPUs as the run has evaluation
workers (its ``workers``, else its config's ``run.workers``, at most the biggest node's
CPUs). Each outcome comes back to the driver as a
:class:`~evobots.runs.executors.RunOutcome`, in the order the runs end, and the driver
records it: the driver stays the only writer of the results database.

A task whose machine sees the driver's filesystem (the run directory's parent folder is
there, a shared or the same disk) writes the run directory in place. Elsewhere it runs in a
temporary folder of its own and sends the folder back zipped in ``RunOutcome.files``,
which the driver unpacks; a run to resume travels to it the same way. Ray is connected as
for the Ray evaluator (:func:`evobots.evaluation.ray.connect`).
"""

from __future__ import annotations

import socket
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..evaluation.ray import remote_error_line
from .executors import Done, RunJob, RunOutcome, Start, execute, pack_run, unpack_run


def run_job(job: RunJob, files: bytes | None = None) -> RunOutcome:
    """One job on this machine: in place when its run directory's parent is here, else in a
    temporary folder (``files``, a run to resume, unpacked into it first) whose files go
    back in the outcome."""
    if Path(job.run_dir).parent.is_dir():
        return execute(job)
    with tempfile.TemporaryDirectory(prefix="evobots-run-") as tmp:
        where = Path(tmp) / job.name
        if files is not None:
            unpack_run(files, where)
        outcome = execute(job, where)
        if where.is_dir():
            outcome.files = pack_run(where)
        return outcome


def job_cpus(job: RunJob) -> int:
    """The CPUs a job's run uses: one per evaluation worker."""
    run = job.config.get("run") or {}
    return max(1, int(job.workers or run.get("workers") or 1))


class RayExecutor:
    """Runs a sweep's jobs as Ray tasks, as many at once as the cluster's CPUs allow."""

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        from ..evaluation.ray import cluster_cpus, connect

        self._ray = ray = connect(address, "--address")
        self.workers = workers
        nodes = [n for n in ray.nodes() if n.get("Alive")]
        #: The most CPUs one task can get: the biggest node's.
        self.node_cpus = max((int(n.get("Resources", {}).get("CPU", 0)) for n in nodes),
                             default=1) or 1
        #: Runs executing at once: the next job is sent as soon as one of them ends.
        self.slots = max(1, int(cluster_cpus(ray)) // max(1, min(workers or 1,
                                                                  self.node_cpus)))
        self._task = ray.remote(max_retries=1)(run_job)

    def run(self, jobs: Sequence[RunJob], done: Done, start: Start | None = None) -> None:
        ray = self._ray
        waiting = list(jobs)
        flight: dict[Any, tuple[RunJob, float]] = {}
        try:
            while waiting or flight:
                # Keep every slot busy: the next job starts as soon as any run ends.
                while waiting and len(flight) < self.slots:
                    job = waiting.pop(0)
                    if start is not None and not start(job):
                        continue
                    # A run to resume travels with its job: its machine may not see this disk.
                    files = (pack_run(Path(job.run_dir))
                             if job.resume and Path(job.run_dir).is_dir() else None)
                    cpus = min(job_cpus(job), self.node_cpus)
                    ref = self._task.options(num_cpus=cpus).remote(job, files)
                    flight[ref] = (job, time.time())
                if not flight:
                    break
                [ref], _ = ray.wait(list(flight), num_returns=1)
                job, sent = flight.pop(ref)
                try:
                    outcome = ray.get(ref)
                except ray.exceptions.RayError as e:  # its machine lost, its code missing
                    outcome = RunOutcome(job.name, "failed", f"ray: {remote_error_line(str(e))}",
                                         socket.gethostname(), sent, time.time())
                done(outcome)
        finally:
            for ref in flight:  # stopped early (Ctrl-C): nothing runs on unrecorded
                ray.cancel(ref, force=True)

    def close(self) -> None:
        # The connection stays: this process may hold other Ray work (a notebook's).
        pass
