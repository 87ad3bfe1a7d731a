"""Timing helpers shared by the benchmarks: a case as a function returning its seconds, and
the best time of each case over interleaved repeats."""

from __future__ import annotations

import time
from collections.abc import Callable


def timed(fn: Callable[[], object]) -> Callable[[], float]:
    """``fn`` as a case: calling it runs ``fn`` and returns the wall seconds it took."""

    def run() -> float:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0

    return run


def best_of(cases: dict[str, Callable[[], float]], repeats: int) -> dict[str, float]:
    """Best time of each case, the cases interleaved so that load drifts hit all alike."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, run in cases.items():
            times[name].append(run())
    return {name: min(v) for name, v in times.items()}
