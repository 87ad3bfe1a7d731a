"""Creature evaluation: seed 001's framework, its own code, against our two backends.

The same ``--individuals`` random 3-gene DNAs (seed 0; the framework starts with 3 genes)
are each simulated for ``--seconds`` (10 s: the framework's 2400 steps at 240 Hz) on flat
ground, decoded under gene spec 2/3 (that of the framework copy used) on both sides, so
every side builds the same bodies:

- (a) the framework's own ``Simulation.run_creature`` on its own ``Creature`` objects, as
  its GA runs a generation: per DNA a ``Creature``, ``update_dna``, ``run_creature``
  (``resetSimulation``, a plane, ``to_xml`` written to ``temp0.urdf`` and loaded,
  the drop to (0, 0, 2.5), 2400 steps, the motors every 24) and
  ``get_distance_travelled``; its modules come from ``.venv-peers/creature-framework``
  (``benchmarks/creature_fidelity.py`` says which public copy), run in a scratch folder
  that is removed afterwards. Without them, evobots' copy of the procedure stands in and
  the output says so (the ratios then compare us with ourselves);
- (b) our PyBullet backend in compat mode: the ``creature`` environment's ``evaluate``,
  which runs the framework's procedure call for call (:mod:`evobots.sim.pybullet.framework`)
  and scores and labels each creature;
- (c) our MuJoCo backend: the same ``evaluate``, in compat mode and in default mode.

(b) and (c) are timed cold (a fresh environment: every world compiled, as the framework
builds every creature anew) and warm (MuJoCo's worlds cached, as elites are in later
generations; PyBullet's compat runs rebuild every creature, as the framework does). Those
cases run on one thread; on a machine of several cores more cases use them all, as a run
does by default for MuJoCo (``physics.threads = 0``: a simulation thread per core, each world
rolled out as soon as it is compiled) and with ``--workers N`` for PyBullet (a pool of
worker processes; PyBullet steps holding the GIL). The framework's loop has no way to use
a second core. Each figure is the best of ``--repeats`` rounds, the cases interleaved so
load drifts hit all alike. Printed: evaluations/s and the ratio to (a). Targets: (c) >=
10x (a), (b) >= 1.5x (a), cold; each judged on one thread and on all the machine's cores.

``--clock cpu`` times the one-thread cases by the process's CPU time instead of the wall
clock (for a machine shared with other work; the cases with several threads or worker
processes are then left out).

    python benchmarks/creature_eval.py [--individuals 20] [--seconds 10] [--repeats 3]
                                       [--clock wall|cpu] [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

TARGETS = {"mujoco": 10.0, "pybullet": 1.5}
GENES = 3
#: The framework copy (``benchmarks/creature_fidelity.py`` names it) and its gene spec,
#: which our side decodes with too, so both sides build the same bodies.
FRAMEWORK_DIR = Path(__file__).resolve().parents[1] / ".venv-peers" / "creature-framework"
SPEC = "2/3"


def _spec_scales() -> np.ndarray:
    from evobots.genomes.creature import gene_scales

    return gene_scales(SPEC)
#: The clocks a run may time its cases by (``--clock``).
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def _task(engine: str, seconds: float, mode: str = "compat", threads: int = 1) -> Any:
    from evobots.config import build_config
    from evobots.runs.experiment import build_environment

    config, _ = build_config("creature-walk", [
        f"physics.engine={engine}", f"physics.mode={mode}", f"physics.seconds={seconds}",
        f"physics.threads={threads}", "terrain.kind='flat'", f"dna.gene_spec='{SPEC}'"])
    return build_environment(config)


def population(n: int) -> np.ndarray:
    from evobots.genomes.creature import CreatureSpace

    rng = np.random.default_rng(0)
    space = CreatureSpace(max_genes=12)
    return np.stack([space.from_genes(rng.random((GENES, 17))) for _ in range(n)])


def framework(genomes: np.ndarray, seconds: float,
              clock: Callable[[], float] = time.perf_counter,
              folder: Path = FRAMEWORK_DIR) -> tuple[Callable[[], float], str]:
    """(a): the framework's own ``Simulation.run_creature`` on its own ``Creature``
    objects, as its GA evaluates a generation (a ``Creature`` per DNA, ``update_dna``, then
    ``run_creature``, which writes its URDF file and loads it, and
    ``get_distance_travelled``), run in a scratch folder removed afterwards. Without the
    framework's modules in ``folder``, evobots' copy of its procedure
    (:mod:`evobots.sim.pybullet.framework`, the same calls) stands in, and says so."""
    from evobots.genomes.creature import CreatureSpace

    space = CreatureSpace(max_genes=12)
    dnas = [space.genes(g).tolist() for g in genomes]
    steps = round(seconds * 240)
    if (folder / "simulation.py").exists():
        if str(folder) not in sys.path:
            sys.path.insert(0, str(folder))
        import creature
        import simulation

        sim = simulation.Simulation()

        def run() -> float:
            with tempfile.TemporaryDirectory(prefix="evobots-framework-") as tmp:
                old = os.getcwd()
                os.chdir(tmp)
                try:
                    t0 = clock()
                    for dna in dnas:
                        cr = creature.Creature(1)
                        cr.update_dna(dna)
                        sim.run_creature(cr, steps)
                        cr.get_distance_travelled()
                    return clock() - t0
                finally:
                    os.chdir(old)

        return run, f"the framework's own code ({folder})"

    from evobots.robots.framework import framework_body
    from evobots.sim.pybullet.framework import FrameworkRunner

    def stand_in() -> float:
        runner = FrameworkRunner()
        try:
            t0 = clock()
            for dna in dnas:
                body = framework_body(np.asarray(dna), _spec_scales())
                m = body.motors
                runner.run(body.urdf, m.pulse, m.freq, steps=steps)
            return clock() - t0
        finally:
            runner.close()

    return stand_in, ("NOT the framework: its modules are not in "
                      f"{folder}, evobots' copy of its procedure stands in")


def ours(engine: str, genomes: np.ndarray, seconds: float, mode: str = "compat",
         threads: int = 1, clock: Callable[[], float] = time.perf_counter
         ) -> tuple[Callable[[], float], Callable[[], float]]:
    """(b)/(c) cold and warm: the environment's ``evaluate`` of the whole batch."""
    from evobots.problem import eval_keys

    keys = eval_keys(0, 1, len(genomes))
    warm_task = _task(engine, seconds, mode, threads)
    warm_task.evaluate(genomes, keys)  # compile and cache every world

    def cold() -> float:
        task = _task(engine, seconds, mode, threads)
        t0 = clock()
        task.evaluate(genomes, keys)
        elapsed = clock() - t0
        task.close()
        return elapsed

    def warm() -> float:
        t0 = clock()
        warm_task.evaluate(genomes, keys)
        return clock() - t0

    return cold, warm


def pooled(engine: str, genomes: np.ndarray, seconds: float, workers: int
           ) -> Callable[[], float]:
    """Cold evaluation through the process-pool evaluator (``run.workers``): the pool's
    start-up is left out (a pool lives as long as its run), the worlds are built anew."""
    from evobots.evaluation.pool import ProcessPool
    from evobots.problem import eval_keys

    keys = eval_keys(0, 1, len(genomes))

    def run() -> float:
        task = _task(engine, seconds)
        pool = ProcessPool(task, workers)
        try:
            pool.evaluate(genomes[: 2 * workers] * 0.5, keys[: 2 * workers])
            t0 = time.perf_counter()
            pool.evaluate(genomes, keys)
            return time.perf_counter() - t0
        finally:
            pool.close()
            task.close()

    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--individuals", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                    help="time by the wall clock or by this process's CPU time (one-thread "
                         "cases only)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true",
                    help="a few short evaluations (a smoke test; the numbers mean little)")
    args = ap.parse_args(argv)
    if args.quick:
        args.individuals, args.seconds, args.repeats = 3, 0.5, 1
    clock = CLOCKS[args.clock]
    n = args.individuals
    genomes = population(n)
    baseline, baseline_is = framework(genomes, args.seconds, clock)
    cases: dict[str, Callable[[], float]] = {"framework": baseline}
    for engine in ("pybullet", "mujoco"):
        cases[f"{engine} cold"], cases[f"{engine} warm"] = ours(engine, genomes, args.seconds,
                                                                clock=clock)
    cases["mujoco default cold"], _ = ours("mujoco", genomes, args.seconds, "default",
                                           clock=clock)
    cores = os.cpu_count() or 1
    parallel: dict[str, str] = {}
    if cores > 1 and args.clock == "wall":
        parallel = {"mujoco": f"mujoco cold, {cores} threads",
                    "pybullet": f"pybullet cold, {cores} workers"}
        cases[parallel["mujoco"]], _ = ours("mujoco", genomes, args.seconds, threads=cores)
        cases[f"mujoco default cold, {cores} threads"], _ = ours(
            "mujoco", genomes, args.seconds, "default", threads=cores)
        cases[parallel["pybullet"]] = pooled("pybullet", genomes, args.seconds, cores)
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeats):
        for name, run in cases.items():
            times[name].append(run())
    best = {k: min(v) for k, v in times.items()}
    rate = {k: n / t for k, t in best.items()}
    ratio = {k: r / rate["framework"] for k, r in rate.items()}
    import mujoco
    import pybullet

    result: dict[str, Any] = {
        "individuals": n, "genes": GENES, "seconds": args.seconds, "repeats": args.repeats,
        "clock": args.clock, "baseline": baseline_is, "gene_spec": SPEC,
        "evaluations_per_s": {k: round(v, 3) for k, v in rate.items()},
        "ratio_to_framework": {k: round(v, 3) for k, v in ratio.items()},
        "targets": {f"{e} cold": t for e, t in TARGETS.items()},
        # Per engine: met on one thread, and on the machine's cores (MuJoCo's threads, a
        # pool of PyBullet worker processes), where this run timed those.
        "met": {f"{e} cold": ratio[f"{e} cold"] >= t for e, t in TARGETS.items()},
        "met_all_cores": {f"{e} cold": ratio[parallel[e]] >= t
                          for e, t in TARGETS.items() if parallel.get(e) in ratio},
        "versions": {"mujoco": mujoco.__version__, "pybullet_api": pybullet.getAPIVersion()},
        "machine": f"{platform.machine()} {platform.processor() or platform.system()}, "
                   f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}",
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{n} random {GENES}-gene creature DNAs (gene spec {SPEC}) x {args.seconds:g} s on "
          f"flat ground, best of {args.repeats}, {args.clock} clock ({result['machine']})")
    print(f"baseline: {baseline_is}")
    print(f"{'case':<26} {'evals/s':>9} {'x framework':>12}")
    for k in cases:
        print(f"{k:<26} {rate[k]:>9.2f} {ratio[k]:>11.2f}x")
    for engine, t in TARGETS.items():
        k = f"{engine} cold"
        line = (f"target {k} >= {t:g}x the framework: on 1 thread "
                f"{'met' if result['met'][k] else 'NOT met'} ({ratio[k]:.2f}x)")
        if k in result["met_all_cores"]:
            line += (f"; on {cores} cores {'met' if result['met_all_cores'][k] else 'NOT met'}"
                     f" ({ratio[parallel[engine]]:.2f}x)")
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
