"""Evaluators: score batches in this process, in a process pool or on a Ray cluster; the same
results for the same seed, whatever the evaluator or the worker count."""

from __future__ import annotations

from ..problem import Environment
from ..registry import EVALUATORS
from .base import Evaluator, Serial, split


def make_evaluator(environment: Environment, workers: int = 1, kind: str = "auto") -> Evaluator:
    """The evaluator ``kind`` names; ``"auto"``: serial for one worker, a pool for more."""
    if kind == "auto":
        kind = "serial" if workers <= 1 else "pool"
    evaluator: Evaluator = EVALUATORS.get(kind)(environment, workers)
    return evaluator


__all__ = ["Evaluator", "Serial", "make_evaluator", "split"]
