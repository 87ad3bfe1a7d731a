"""Evaluators: serial, process pool (and Ray, issue 7); same results for the same seed."""

from __future__ import annotations

from ..problem import Task
from .base import Evaluator, Serial, split
from .pool import ProcessPool


def make_evaluator(task: Task, workers: int = 1) -> Evaluator:
    """Serial for one worker, a process pool for more."""
    if workers <= 1:
        return Serial(task)
    return ProcessPool(task, workers)


__all__ = ["Evaluator", "ProcessPool", "Serial", "make_evaluator", "split"]
