"""Timing helpers shared by the benchmarks: a case as a function returning its seconds, the
best time of each case over interleaved repeats, and the machine the numbers came from."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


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


def machine(load: bool = True) -> dict[str, Any]:
    """The machine a benchmark ran on: cores, CPU model, Python and numpy, and (``load``)
    the load average when asked, which says how quiet it was."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    out: dict[str, Any] = {"nproc": os.cpu_count(), "cpu": cpu,
                           "python": platform.python_version(), "numpy": np.__version__}
    if load:
        out["loadavg"] = [round(x, 2) for x in os.getloadavg()]
    return out
