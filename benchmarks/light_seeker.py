"""Light-seeker throughput: evaluations per second, and the full default preset's wall time.

Two measurements, in one process:

* ``evals_per_s``: the task's vectorised ``evaluate`` on random populations of the default
  preset's size (80 strings of 6 blocks, light cycling), median of several repeats.
* ``default_run_s``: ``evobots run light-seeker`` as a user runs it (the real ``RunLoop``:
  40 generations, history, checkpoints, fitness.png, path.png, best.lasm), wall time from
  start to the outputs written, median of a few runs with different seeds.

The target is a default run in at most 5 s on 2 cores. The seed's QuickBasic program needed
hours ("The largest run took 7 hrs on a 486DX4").

    python benchmarks/light_seeker.py           # a short table
    python benchmarks/light_seeker.py --json    # one JSON object on stdout, nothing else
    python benchmarks/light_seeker.py --quick   # smoke run, a second or two
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from evobots.config import build_config
from evobots.problem import eval_keys
from evobots.runs import RunLoop
from evobots.runs.experiment import build_environment

TARGET_RUN_S = 5.0


def evals_per_s(repeats: int, population: int, sets: list[str]) -> float:
    cfg, _ = build_config("light-seeker", sets, 0)
    task = build_environment(cfg)
    rng = np.random.default_rng(0)
    genomes = task.space.sample(rng, population)
    task.evaluate(genomes, eval_keys(0, 0, population))  # warm the raster cache
    times = []
    for r in range(repeats):
        genomes = task.space.sample(rng, population)
        t0 = time.perf_counter()
        task.evaluate(genomes, eval_keys(0, r, population))
        times.append(time.perf_counter() - t0)
    return population / statistics.median(times)


def default_run_s(runs: int, sets: list[str]) -> tuple[float, float]:
    """Median wall time of whole runs, and the best fitness of the last one."""
    times, best = [], 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(runs):
            cfg, _ = build_config("light-seeker", sets, seed)
            t0 = time.perf_counter()
            runner = RunLoop.create(cfg, Path(tmp) / f"run{seed}", preset="light-seeker")
            result = runner.run()
            times.append(time.perf_counter() - t0)
            best = result.best_fitness
    return statistics.median(times), best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: a short preset and few repeats (numbers not comparable)")
    args = ap.parse_args()
    if args.quick:
        sets, runs, repeats, pop = ["ga.generations=3", "ga.population=20"], 1, 3, 20
    else:
        sets, runs, repeats, pop = [], 3, 20, 80
    eps = evals_per_s(repeats, pop, sets)
    run_s, best = default_run_s(runs, sets)
    doc = {
        "default_run_s": round(run_s, 3),
        "evals_per_s": round(eps, 1),
        "target_run_s": TARGET_RUN_S,
        "quick": args.quick,
        "runs": runs,
        "best_fitness_last_run": best,
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or
                    platform.machine(), "python": platform.python_version(),
                    "numpy": np.__version__},
    }
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"light-seeker default preset ({'quick' if args.quick else 'full'})")
    print(f"  evaluations/s (population {pop}):  {eps:,.0f}")
    print(f"  whole run, median of {runs}:        {run_s:.2f} s  (target <= {TARGET_RUN_S} s)")
    print(f"  machine: {doc['machine']}")
    print('  seed 000: "The largest run took 7 hrs on a 486DX4"')
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
