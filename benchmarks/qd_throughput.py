"""MAP-Elites on the quadruped: what the archive and emitters cost beside the physics, and
what map-elites and cma-me map with the same budget.

1. Overhead, one process, one physics thread: the ``quadruped-map-elites`` preset stepped
   in memory (``evobots.make``) for ``--generations`` generations after a first one (the
   archive's k-means and the first generation, with numba compiling ribs' kernels, are
   timed apart: they are paid once a run), its optimizer's time
   (emitters asking, the archive adding, the emitters told, the QD statistics) against its
   environment's (``evaluate``: simulation, fitness, labels, measures); and the same
   genomes' controls replayed by bare ``mj_step`` (the plain rollouts of as many
   evaluations). Goal: the optimizer costs at most 5% of the physics time.
2. Coverage and QD-score after a fixed budget (``--budget-generations`` of the preset's
   100 genomes), map-elites (iso-line emitters) against cma-me (5 CMA-ES emitters of 20),
   median over ``--seeds`` seeds, on ``--workers`` processes.

    python benchmarks/qd_throughput.py                  # both parts (~25 min on 2 cores)
    python benchmarks/qd_throughput.py --part overhead  # the first (~2 min)
    python benchmarks/qd_throughput.py --quick          # a smoke test; numbers mean little

docs/qd.md has the results.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


def overhead(generations: int, seconds: float, quick: bool = False) -> dict[str, Any]:
    import mujoco

    import evobots

    overrides: dict[str, Any] = {"physics.seconds": seconds, "physics.threads": 1}
    if quick:
        overrides |= {"optimizer.population": 20, "optimizer.cells": 50,
                      "optimizer.cvt_samples": 2000}
    exp = evobots.make("quadruped-map-elites", seed=0, overrides=overrides)
    env = exp.environment
    # Once per run, outside the steady state: the CVT's k-means, and a first generation
    # (ribs' numba kernels compile at their first call, MuJoCo's model at its first use).
    t0 = time.perf_counter()
    exp.optimizer.archive  # noqa: B018 - builds the archive
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    exp.step()
    t_first = time.perf_counter() - t0
    t_opt = t_env = 0.0
    asked: list[np.ndarray] = []
    for _ in range(generations):
        t0 = time.perf_counter()
        genomes, keys = exp.ask()
        t1 = time.perf_counter()
        res = env.evaluate(genomes, keys)
        t2 = time.perf_counter()
        exp.tell(res.fitness, t2 - t0, res.measures, exp.labels_of(res))
        t3 = time.perf_counter()
        t_opt += (t1 - t0) + (t3 - t2)
        t_env += t2 - t1
        asked.append(genomes)
    # The same genomes' controls, replayed by bare mj_step (no sensors read, no scoring).
    world = env.world()
    k = env.physics.substeps
    steps = round(seconds / env.settings.physics.timestep) // k
    times = np.arange(steps) * env.physics.control_dt
    d = mujoco.MjData(world.model)
    t0 = time.perf_counter()
    for genomes in asked:
        ctrl = world.targets_to_ctrl(env.controller(genomes).open_loop(times))
        for seq in ctrl:
            world.load_start(d)
            for u in seq:
                d.ctrl[:] = u
                mujoco.mj_step(world.model, d, nstep=k)
    t_raw = time.perf_counter() - t0
    env.close()
    n = sum(len(g) for g in asked)
    return {"generations": generations, "evaluations": n, "seconds": seconds,
            "archive_build_s": round(t_build, 3), "first_generation_s": round(t_first, 3),
            "optimizer_s": round(t_opt, 3), "environment_s": round(t_env, 3),
            "raw_mj_step_s": round(t_raw, 3),
            "optimizer_share_of_physics": round(t_opt / t_raw, 4),
            "optimizer_share_of_environment": round(t_opt / t_env, 4),
            "run_over_raw": round((t_opt + t_env) / t_raw, 3),
            "coverage": exp.history[-1]["coverage"] if exp.history else None}


def mapped(kind: str, seed: int, generations: int, workers: int, quick: bool) -> dict[str, Any]:
    import evobots

    overrides: dict[str, Any] = {"optimizer.generations": generations, "run.video": False,
                                 "run.gallery": 0}
    if kind == "cma-me":
        overrides |= {"optimizer.kind": "cma-me", "optimizer.emitters": 5,
                      "optimizer.sigma": 0.1}
    with __import__("tempfile").TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = evobots.run("quadruped-map-elites", seed=seed, out=Path(tmp) / "r",
                          workers=workers, overrides=overrides, quick=quick)
        last = {k: float(v[-1]) for k, v in run.history.items()}
        return {"kind": kind, "seed": seed, "coverage": last["coverage"],
                "qd_score": last["qd_score"], "best": last["best_ever"],
                "evaluations": int(last["evaluations"]),
                "wall_s": round(time.perf_counter() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=("overhead", "maps", "both"), default="both")
    ap.add_argument("--generations", type=int, default=10, help="overhead: generations")
    ap.add_argument("--budget-generations", type=int, default=60,
                    help="maps: generations of 100 genomes each")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    out: dict[str, Any] = {"machine": {"cpus": __import__("os").cpu_count(),
                                       "python": platform.python_version()}}
    if args.part in ("overhead", "both"):
        o = overhead(2 if args.quick else args.generations, 0.5 if args.quick else 7.0,
                     args.quick)
        out["overhead"] = o
        print(f"overhead: {o['evaluations']} evaluations of {o['seconds']:g} s, 1 thread: "
              f"optimizer {o['optimizer_s']:.3f} s, environment {o['environment_s']:.2f} s, "
              f"bare mj_step on the same controls {o['raw_mj_step_s']:.2f} s; once a run: "
              f"the CVT {o['archive_build_s']:.2f} s, the first generation "
              f"{o['first_generation_s']:.2f} s")
        print(f"  optimizer / physics: {100 * o['optimizer_share_of_physics']:.2f}% "
              f"(goal <= 5%: {'met' if o['optimizer_share_of_physics'] <= 0.05 else 'NOT met'})"
              f"; whole run / bare physics {o['run_over_raw']:.3f}")
    if args.part in ("maps", "both"):
        rows = [mapped(kind, seed, 2 if args.quick else args.budget_generations, args.workers,
                       args.quick)
                for seed in range(args.seeds) for kind in ("map-elites", "cma-me")]
        out["maps"] = rows
        print(f"maps after {rows[0]['evaluations']} evaluations, median of {args.seeds} seeds:")
        for kind in ("map-elites", "cma-me"):
            mine = [r for r in rows if r["kind"] == kind]
            print(f"  {kind:<10}  coverage {np.median([r['coverage'] for r in mine]):.3f}  "
                  f"QD-score {np.median([r['qd_score'] for r in mine]):,.0f}  best "
                  f"{np.median([r['best'] for r in mine]):.2f}  wall "
                  f"{np.median([r['wall_s'] for r in mine]):.0f} s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
