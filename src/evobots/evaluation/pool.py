"""A persistent process-pool evaluator: each worker rebuilds the environment once.

Workers receive plain data, never a pickled environment or a config class made at run
time: the config data the environment was built from (:attr:`Environment.data`) and the
classes of the parts it names (pickled by reference when they live in a module, by value
when they were defined in a script or a notebook). Each worker registers those parts and
builds its own environment from the data (:func:`evobots.problem.build_environment`),
engine models included. The pool is loky's (joblib's) ProcessPoolExecutor: fresh
interpreters like ``spawn`` (no engine state, thread or GL context is inherited), but it
never re-runs the user's ``__main__``, so a script without an ``if __name__ ==
"__main__"`` guard and a function defined in a notebook both work with several workers.
Batches are split into contiguous chunks, several per worker to balance the load.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..problem import Environment, EvalResult, build_environment
from ..registry import parts_of, register_parts
from .base import split

_ENVIRONMENT: Environment | None = None


def _init(data: dict[str, Any], parts: dict[str, dict[str, Any]]) -> None:
    global _ENVIRONMENT
    register_parts(parts)
    _ENVIRONMENT = build_environment(data, "worker config")


def worker_data(environment: Environment) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """What a worker builds its own ``environment`` from: the config data it was built
    from and the classes of the parts that names."""
    if not environment.data:
        raise ValueError(f"{type(environment).__name__}: not made by build_environment, so "
                         "no worker can build it from plain data")
    return environment.data, parts_of(environment.parts)


def _work(genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
    assert _ENVIRONMENT is not None, "worker not initialised"
    return _ENVIRONMENT.evaluate(genomes, keys)


class ProcessPool:
    """Evaluate chunks of each batch on ``workers`` processes."""

    def __init__(self, environment: Environment, workers: int, chunks_per_worker: int = 2) -> None:
        from loky import ProcessPoolExecutor

        if workers < 1:
            raise ValueError("workers must be >= 1")
        self.workers = workers
        self.chunks = workers * chunks_per_worker
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            initializer=_init,
            initargs=worker_data(environment),
        )
        self._abandoned = False

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        parts = split(len(genomes), self.chunks)
        futures = [self._pool.submit(_work, genomes[s], keys[s]) for s in parts]
        try:
            return EvalResult.concat([f.result() for f in futures])
        except BaseException:
            # Stopped while the workers evaluate (Ctrl-C, SIGTERM, a chunk that failed):
            # the run ends at its last checkpoint, so what they still compute is not wanted.
            self._abandoned = True
            raise

    def close(self) -> None:
        """Shut the workers down: at once where a batch was abandoned, else after their
        work (there is none left between batches)."""
        self._pool.shutdown(wait=True, kill_workers=self._abandoned)
