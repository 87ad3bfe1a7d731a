"""A persistent process pool evaluator: the task is sent once to each worker.

Workers are started with ``spawn`` so no engine state, thread or GL context is inherited from
the parent. Batches are split into contiguous chunks, several per worker to balance load.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..problem import EvalResult, Task
from .base import split

_TASK: Task | None = None


def _init(blob: bytes) -> None:
    global _TASK
    _TASK = pickle.loads(blob)


def _work(genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
    assert _TASK is not None, "worker not initialised"
    return _TASK.evaluate(genomes, keys)


class ProcessPool:
    """Evaluate chunks of each batch on ``workers`` processes."""

    def __init__(self, task: Task, workers: int, chunks_per_worker: int = 2) -> None:
        if workers < 1:
            raise ValueError("workers must be >= 1")
        self.workers = workers
        self.chunks = workers * chunks_per_worker
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=mp.get_context("spawn"),
            initializer=_init,
            initargs=(pickle.dumps(task),),
        )

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        parts = split(len(genomes), self.chunks)
        futures = [self._pool.submit(_work, genomes[s], keys[s]) for s in parts]
        return EvalResult.concat([f.result() for f in futures])

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
