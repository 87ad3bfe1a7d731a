"""The thesis's full CGP setup through the real RunLoop, against raw physics on the same cores.

Seed 002, table 3.1: the ``quadruped-cgp`` preset (5 x 5 cyclic graph, basic functions, no
sensors), population 100 x 100 generations, 7 s evaluations at 500 Hz physics and 50 Hz
control, run by :class:`evobots.runs.RunLoop` in a temporary run directory (or ``--out``)
with one worker per CPU core (the process-pool evaluator), as ``evobots run quadruped-cgp
--workers N`` runs it. Its wall time is split into start (config, run directory),
generations (generation 0 includes the workers starting) and outputs (fitness.png, the
replay and its video, the CGP diagrams and code).

Raw physics: bare ``mj_step(m, d, nstep=N)`` with zero control (every servo at mid-range)
from the settled start, one thread per core side by side (``mj_step`` releases the GIL).
The machine may be shared, so it is sampled after every generation, while the workers wait
for the next (the sample's time is left out of the run's), and each generation is set
against the sample taken right after it: raw time = its physics steps (evaluations x 3500)
/ that rate. Target: the run <= 1.3 x the raw-physics time.

The full run takes a while on few cores, so ``--generations N`` and ``--population N`` run
a scaled version, and the full run is then EXTRAPOLATED: start, generation 0's extra
(worker start-up) and the outputs as measured, plus the later generations' seconds per
evaluation (run and raw alike) times the full run's evaluations.

    python benchmarks/thesis_full.py                      # the full run (100 x 100)
    python benchmarks/thesis_full.py --generations 10     # 100 x 10, extrapolated to 100
    python benchmarks/thesis_full.py --generations 10 --json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

PRESET = "quadruped-cgp"
FULL_POPULATION, FULL_GENERATIONS = 100, 100
TARGET = 1.3


class RawPhysics:
    """Bare ``mj_step`` with zero control from the settled start, ``threads`` threads side by
    side (``mj_step`` releases the GIL): :meth:`sample` gives their steps/s."""

    def __init__(self, threads: int, steps: int) -> None:
        from evobots.config import build_config
        from evobots.runs.experiment import build_environment

        config, _ = build_config(PRESET, ["physics.threads=1"])
        self.task = build_environment(config)
        self.world = self.task.world()
        self.threads, self.steps = threads, steps

    def sample(self) -> float:
        import mujoco

        world, model = self.world, self.world.model
        barrier = threading.Barrier(self.threads + 1)

        def one() -> None:
            d = mujoco.MjData(model)
            world.load_start(d)
            d.ctrl[:] = world.targets_to_ctrl(np.zeros(model.nu))
            barrier.wait()
            mujoco.mj_step(model, d, nstep=self.steps)

        pool = [threading.Thread(target=one) for _ in range(self.threads)]
        for t in pool:
            t.start()
        barrier.wait()
        t0 = time.perf_counter()
        for t in pool:
            t.join()
        return self.threads * self.steps / (time.perf_counter() - t0)

    def close(self) -> None:
        self.task.close()


def run(population: int, generations: int, workers: int, out: Path | None,
        seed: int, raw: RawPhysics) -> dict[str, Any]:
    """One RunLoop run; wall times of its parts and what it simulated. After each generation
    (the workers idle, waiting for the next) raw physics is sampled on the same cores; the
    sample's time is taken out of the next generation's."""
    from evobots.config import build_config
    from evobots.runs import RunLoop

    sets = [f"ga.population={population}", f"ga.generations={generations}"]
    t0 = time.perf_counter()
    config, _ = build_config(PRESET, sets, seed=seed, workers=workers)
    with tempfile.TemporaryDirectory(prefix="evobots-thesis-") as tmp:
        run_dir = out if out is not None else Path(tmp) / "run"
        runner = RunLoop.create(config, run_dir, preset=PRESET, force=out is not None)
        stamps: list[float] = []
        paused: list[float] = []
        rates: list[float] = []

        def progress(row: dict[str, Any]) -> None:
            stamps.append(time.perf_counter())
            if len(stamps) < generations:
                rates.append(raw.sample())
                paused.append(time.perf_counter() - stamps[-1])

        t_start = time.perf_counter()
        result = runner.run(progress=progress, quiet=True)
        t_end = time.perf_counter()
        rows = runner.rows
        rates.append(raw.sample())  # after the last generation, as after every other
    physics = config.physics
    steps_per_eval = round(physics.seconds / physics.timestep)
    gen_s = np.diff([t_start, *stamps]) - np.array([0.0, *paused])
    evals = np.array([r["evaluations"] for r in rows])
    evals_per_gen = np.diff([0, *evals])
    return {
        "population": population,
        "generations": result.generations,
        "workers": workers,
        "evaluations": result.evaluations,
        "steps_per_evaluation": steps_per_eval,
        "physics_steps": result.evaluations * steps_per_eval,
        "wall_s": t_end - t0 - sum(paused),
        "start_s": t_start - t0,
        "generations_s": float(gen_s.sum()),
        "outputs_s": t_end - stamps[-1],
        "raw_samples_s": float(sum(paused)),
        "generation_s": gen_s.tolist(),
        "raw_steps_per_s_after_generation": rates,
        "evaluations_per_generation": evals_per_gen.tolist(),
        "best_fitness": result.best_fitness,
    }


def main(argv: list[str] | None = None) -> int:
    from evobots.sim.backend import available_cores

    cores = available_cores()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=FULL_POPULATION)
    ap.add_argument("--generations", type=int, default=FULL_GENERATIONS,
                    help="generations evaluated (generation 0 included)")
    ap.add_argument("--workers", type=int, default=cores, help="default: the CPU cores")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--raw-steps", type=int, default=20_000,
                    help="raw mj_step steps per thread in each sample (after each generation)")
    ap.add_argument("--out", type=Path, help="keep the run here (default: a temporary folder)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if args.generations < 2:
        ap.error("--generations: at least 2 (generation 0 carries the worker start-up)")

    import mujoco

    raw = RawPhysics(args.workers, args.raw_steps)
    raw.sample()  # warm up
    r = run(args.population, args.generations, args.workers, args.out, args.seed, raw)
    raw.close()
    gen_s = np.array(r["generation_s"])
    evals = np.array(r["evaluations_per_generation"])
    rates = np.array(r["raw_steps_per_s_after_generation"])
    steps = r["steps_per_evaluation"]
    # Each generation against raw physics sampled right after it, under the same load.
    raw_gen_s = evals * steps / rates
    raw_s = float(raw_gen_s.sum())

    # Extrapolation to the full run: the later generations' seconds per evaluation, raw
    # physics at their paired rates; start, generation 0's worker start-up and the outputs
    # as measured.
    per_eval = float(gen_s[1:].sum() / evals[1:].sum())
    raw_per_eval = float(raw_gen_s[1:].sum() / evals[1:].sum())
    gen0_extra = float(gen_s[0] - evals[0] * per_eval)
    # Generation 0 evaluates everyone; later ones all but the individuals kept unchanged
    # (the elites), as many at any population.
    kept = r["population"] - float(evals[1:].mean())
    full_evals = FULL_POPULATION + (FULL_POPULATION - kept) * (FULL_GENERATIONS - 1)
    full_generations = gen0_extra + per_eval * full_evals
    full_raw = raw_per_eval * full_evals
    full_wall = r["start_s"] + full_generations + r["outputs_s"]
    scaled = (r["population"], r["generations"]) != (FULL_POPULATION, FULL_GENERATIONS)
    doc = {
        "run": r,
        "raw_physics_s": round(raw_s, 2),
        "raw_steps_per_s_median": round(float(np.median(rates))),
        "ratio_generations": round(r["generations_s"] / raw_s, 3),
        "ratio_wall": round(r["wall_s"] / raw_s, 3),
        "ratio_later_generations": round(per_eval / raw_per_eval, 3),
        "run_steps_per_s": round(r["physics_steps"] / r["generations_s"]),
        "full": {"extrapolated": scaled, "evaluations": round(float(full_evals)),
                 "generations_s": round(full_generations, 1),
                 "wall_s": round(full_wall, 1), "raw_physics_s": round(full_raw, 1),
                 "ratio_generations": round(full_generations / full_raw, 3),
                 "ratio_wall": round(full_wall / full_raw, 3)},
        "target": TARGET,
        "cores": cores,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "cpu": _cpu(),
    }
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{PRESET}: population {r['population']} x {r['generations']} generations x "
          f"{steps} steps, RunLoop with {r['workers']} workers on {cores} cores "
          f"({doc['cpu']}, MuJoCo {doc['mujoco']})")
    print(f"  evaluations {r['evaluations']:,} = {r['physics_steps']:,} physics steps; "
          f"best fitness {r['best_fitness']:.3f}")
    print(f"  wall {r['wall_s']:.1f} s = start {r['start_s']:.1f} + generations "
          f"{r['generations_s']:.1f} (generation 0 {gen_s[0]:.1f}, the workers starting) + "
          f"outputs {r['outputs_s']:.1f} (video, plots, CGP diagrams and code)")
    print(f"  raw mj_step on {args.workers} threads after each generation: "
          f"{rates.min():,.0f} to {rates.max():,.0f} steps/s (median "
          f"{doc['raw_steps_per_s_median']:,}); the same steps: {raw_s:.1f} s")
    print(f"  run / raw: generations {doc['ratio_generations']:.3f} (generations 1+ "
          f"{doc['ratio_later_generations']:.3f}), whole wall {doc['ratio_wall']:.3f} "
          f"(target <= {TARGET})")
    full = doc["full"]
    what = "EXTRAPOLATED from this run" if scaled else "measured"
    print(f"  full run ({FULL_POPULATION} x {FULL_GENERATIONS}, {what}): "
          f"{full['evaluations']:,} evaluations, generations {full['generations_s']:.0f} s, "
          f"wall {full['wall_s']:.0f} s, raw physics {full['raw_physics_s']:.0f} s; ratio "
          f"generations {full['ratio_generations']:.3f}, wall {full['ratio_wall']:.3f} "
          f"(target <= {TARGET})")
    return 0


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or str(os.cpu_count())


if __name__ == "__main__":
    sys.exit(main())
