"""A Ray evaluator: fitness evaluation spread over the actors of a Ray cluster.

Each actor builds its own environment once, from plain data as a process-pool worker does
(the config data the environment was built from and the classes of the parts it names),
and keeps it, compiled
simulator models included, for every batch of the run. A batch is cut into contiguous
chunks, each one Ray task: big enough to cost at least :data:`MIN_TASK_S` (Ray spends about
a millisecond on every task), and no more than :data:`CHUNKS_PER_WORKER` per actor. The
time a row costs is measured by the actors on every batch; the first batch, unmeasured, is
cut into one chunk per actor. Results are assembled by chunk index, and every row's
randomness comes from its key, so chunking never changes them: the history is the serial
one and the process pool's.

An actor that dies mid-batch (its process killed, its node lost) costs only its chunks:
the actor is replaced and those chunks are submitted again, so no individual is lost or
counted twice.

Where the cluster is, in this order: ``evaluator.address`` (``evobots run --address``),
``EVOBOTS_RAY_ADDRESS``, then Ray's own choice for ``ray.init()`` (``RAY_ADDRESS``, a
cluster started on this machine with ``ray start``, else a new local Ray of this machine's
CPUs). An already connected process (a notebook that called ``ray.init``) is used as it is.
Ray is imported only when this evaluator (or the Ray sweep executor) is made.
"""

from __future__ import annotations

import os
import re
import socket
import sys
import time
from typing import Any

import numpy as np

from ..errors import UserError
from ..problem import Environment, EvalResult, build_environment
from ..registry import register_parts
from ..sim.backend import available_cores
from .base import split
from .pool import worker_data

#: The shortest task worth sending: Ray's own cost per task is about 1 ms.
MIN_TASK_S = 0.010
#: At most this many chunks per actor and batch, so that a slow chunk can be balanced.
CHUNKS_PER_WORKER = 2
#: Tasks each actor has queued at once (one running, one waiting), so it never idles
#: while the driver hears back.
DEPTH = 2
#: How often one chunk may lose its actor before the batch gives up.
MAX_RETRIES = 3
#: Seconds to wait for the actors to start before saying that they wait for CPUs.
READY_WAIT_S = 60.0
#: The address variable of evobots (Ray reads its own, RAY_ADDRESS, by itself).
ADDRESS_ENV = "EVOBOTS_RAY_ADDRESS"
INSTALL_HINT = "pip install evobots[ray]"


# ---------------------------------------------------------------------------- connecting
def import_ray(what: str = "--executor ray") -> Any:
    """The ``ray`` module; a one-line :class:`UserError` when it is not installed."""
    try:
        import ray
    except ImportError:
        raise UserError(f"{what}: Ray is not installed ({INSTALL_HINT})") from None
    return ray


def resolve_address(address: str | None) -> str | None:
    """The cluster to connect to: ``address``, else ``EVOBOTS_RAY_ADDRESS``, else None
    (Ray's own choice)."""
    return (address or os.environ.get(ADDRESS_ENV) or "").strip() or None


def _probe(address: str, option: str) -> None:
    """Fail in one line, at once, when nothing listens at ``host:port`` (``ray.init``
    would retry for minutes)."""
    target = address.split("://", 1)[-1]
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise UserError(f"{option} {address}: give the head node as HOST:PORT (the "
                        "address `ray start --head` printed, e.g. 10.0.0.5:6379)")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=5):
            pass
    except OSError as e:
        raise UserError(f"{option} {address}: cannot reach a Ray cluster there "
                        f"({e.strerror or e}); start one with `ray start --head`") from None


def connect(address: str | None = None, option: str = "--address",
            what: str = "--executor ray") -> Any:
    """Connect this process to Ray (once) and return the ``ray`` module.

    ``address`` (else ``EVOBOTS_RAY_ADDRESS``) is probed first so that a wrong one is one
    line, not minutes of retries; without one, ``ray.init()`` decides (see the module's
    docstring). Ray's logging stays quiet: no dashboard, no worker output on this terminal.
    """
    ray = import_ray(what)
    if ray.is_initialized():
        return ray
    address = resolve_address(address)
    if address and address not in ("auto", "local"):
        _probe(address, option)
    try:
        ray.init(address=address, log_to_driver=False, include_dashboard=False,
                 configure_logging=False, logging_level="ERROR")
    except ConnectionError as e:  # AuthenticationError too
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        where = f"{option} {address}" if address else "ray"
        raise UserError(f"{where}: cannot connect to Ray: {first}") from None
    return ray


def cluster_cpus(ray: Any) -> float:
    """CPUs the cluster has now (autoscaling clusters may grow later)."""
    return float(ray.cluster_resources().get("CPU", 0.0))


# ---------------------------------------------------------------------------- the actors
class _Worker:
    """One actor: its own environment, built once from plain data."""

    def __init__(self, config: dict[str, Any], parts: dict[str, dict[str, Any]]) -> None:
        register_parts(parts)
        # An actor holds one CPU, so an engine sizing its threads as the cores divided by
        # run.workers gets one; [run] never changes results.
        config = {**config, "run": {**config.get("run", {}), "workers": available_cores()}}
        self.environment = build_environment(config, "ray worker config")

    def pid(self) -> int:
        return os.getpid()

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> tuple[EvalResult, float]:
        t0 = time.perf_counter()
        result = self.environment.evaluate(genomes, keys)
        return result, time.perf_counter() - t0


def chunk_count(n: int, workers: int, row_s: float | None) -> int:
    """How many chunks a batch of ``n`` rows is cut into: one per actor while the cost of
    a row is unknown, else as many as keep each chunk >= MIN_TASK_S, at most
    CHUNKS_PER_WORKER per actor."""
    if n <= 0:
        return 0
    if row_s is None:
        return min(n, workers)
    by_time = int(n * row_s / MIN_TASK_S)
    return max(1, min(n, workers * CHUNKS_PER_WORKER, by_time))


class RayEvaluator:
    """Evaluate each batch on ``workers`` Ray actors (see the module's docstring)."""

    def __init__(self, environment: Environment, workers: int,
                 address: str | None = None) -> None:
        if workers < 1:
            raise ValueError("workers must be >= 1")
        self._config, self._parts = worker_data(environment)
        if address is None:
            address = (self._config.get("evaluator") or {}).get("address")
        self._ray = ray = connect(address, "--address" if address else "evaluator.address",
                                  "evaluator.kind = 'ray'")
        self.workers = workers
        cpus = cluster_cpus(ray)
        if cpus and workers > cpus:
            print(f"evobots: warning: {workers} Ray workers on {cpus:g} cluster CPUs; more "
                  "workers than CPUs slows the run down", file=sys.stderr)
        # Every actor gets a CPU; more actors than CPUs share them, rather than wait for
        # CPUs that never come.
        self._cpus = min(1.0, cpus / workers) if cpus else 1.0
        self._cls = ray.remote(num_cpus=self._cpus, max_restarts=0)(_Worker)
        self._actors = [self._spawn() for _ in range(workers)]
        #: Seconds one row costs an actor, from the last batch (None before the first).
        self.row_s: float | None = None
        #: Actors replaced after dying, over the evaluator's life.
        self.replaced = 0
        self._check_ready()

    def _spawn(self) -> Any:
        return self._cls.remote(self._config, self._parts)

    def _check_ready(self) -> None:
        """Wait for the actors to build their environments; one that cannot is one line."""
        refs = [a.pid.remote() for a in self._actors]
        _, waiting = self._ray.wait(refs, num_returns=len(refs), timeout=READY_WAIT_S)
        if waiting:
            # Actors wait for free CPUs while another job holds them: say so, then wait on.
            print(f"evobots: still waiting for {len(waiting)} of {len(refs)} Ray workers after "
                  f"{READY_WAIT_S:g} s (no free CPU on the cluster? see `ray status`)",
                  file=sys.stderr)
        try:
            self._ray.get(refs)
        except self._ray.exceptions.RayActorError as e:
            self.close()
            line = remote_error_line(getattr(e, "error_msg", "") or str(e))
            hint = (" (the code of every part must be importable on every node: install it "
                    "there)" if line.startswith(("ModuleNotFoundError", "ImportError")) else "")
            raise UserError(f"ray: the workers cannot build the environment: {line}{hint}"
                            ) from None

    def worker_pids(self) -> list[int]:
        """The process ids of the actors, in order."""
        pids: list[int] = self._ray.get([a.pid.remote() for a in self._actors])
        return pids

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        ray = self._ray
        n = len(genomes)
        if n == 0:
            return EvalResult(np.zeros(0))
        chunks = split(n, chunk_count(n, self.workers, self.row_s))
        results: list[EvalResult | None] = [None] * len(chunks)
        seconds = [0.0] * len(chunks)
        retries = [0] * len(chunks)
        pending = list(range(len(chunks)))
        # ref -> (chunk, actor slot, the actor that got it)
        flight: dict[Any, tuple[int, int, Any]] = {}
        load = [0] * self.workers

        def submit(slot: int) -> None:
            while pending and load[slot] < DEPTH:
                c = pending.pop(0)
                actor = self._actors[slot]
                s = chunks[c]
                flight[actor.evaluate.remote(genomes[s], keys[s])] = (c, slot, actor)
                load[slot] += 1

        for slot in range(self.workers):
            submit(slot)
        while flight:
            [ref], _ = ray.wait(list(flight), num_returns=1)
            c, slot, actor = flight.pop(ref)
            load[slot] -= 1
            try:
                results[c], seconds[c] = ray.get(ref)
            except (ray.exceptions.RayActorError, ray.exceptions.WorkerCrashedError) as e:
                retries[c] += 1
                if retries[c] > MAX_RETRIES:
                    s = chunks[c]
                    raise RuntimeError(f"ray: rows {s.start}-{s.stop - 1} lost their worker "
                                       f"{retries[c]} times ({_first_line(e)})") from None
                pending.insert(0, c)
                if self._actors[slot] is actor:  # the first of its chunks to come back
                    self._actors[slot] = self._spawn()
                    self.replaced += 1
            except ray.exceptions.RayTaskError as e:
                raise _original(ray, e) from None
            for other in [slot, *range(self.workers)]:
                submit(other)
        self.row_s = max(sum(seconds) / n, 1e-9)
        done = [r for r in results if r is not None]
        assert len(done) == len(chunks)
        return EvalResult.concat(done)

    def close(self) -> None:
        for actor in self._actors:
            try:
                self._ray.kill(actor)
            except Exception:  # noqa: BLE001 - an actor already gone is closed
                pass
        self._actors = []


def remote_error_line(text: str) -> str:
    """The ``Type: message`` line a remote traceback ends with (module path dropped)."""
    found = re.findall(r"^\s*([\w.]+(?:Error|Exception)): (.*)$", text, re.MULTILINE)
    if not found:
        return _first_line(Exception(text))
    kind, message = found[-1]
    return f"{kind.rsplit('.', 1)[-1]}: {message.strip()}"


def _first_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return lines[0] if lines else type(e).__name__


def _original(ray: Any, e: BaseException) -> BaseException:
    """The environment's own exception inside a Ray error (a UserError stays one line)."""
    cause = getattr(e, "cause", None)
    while isinstance(cause, ray.exceptions.RayTaskError) and getattr(cause, "cause", None):
        cause = cause.cause
    return cause if isinstance(cause, BaseException) else e
