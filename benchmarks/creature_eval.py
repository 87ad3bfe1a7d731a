"""Creature evaluation: seed 001's framework approach against our two backends, side by side.

The same ``--individuals`` random 3-gene DNAs (seed 0; the framework starts with 3 genes)
are each simulated for ``--seconds`` (10 s: the framework's 2400 steps at 240 Hz) with the
framework's physics (``sim.mode = "compat"``: velocity motors of force 5 set every 24 steps,
gravity 10, unlimited revolute joints) on flat ground, three ways (the framework drops its
creatures from z = 1; (b) and (c) start theirs just above the floor, since a flat terrain
leaves ``start_z`` out: a fall of 0.45 s, of contact-free and so cheap steps):

- (a) the framework's approach (its ``Simulation.run_creature``): per creature, write the
  URDF to a file, ``resetSimulation``, a ground plane, ``loadURDF``, then 2400
  ``stepSimulation`` calls, the motors set every 24 steps and the base position read
  every step (the framework tracks it for its fitness);
- (b) our PyBullet backend: the ``creature`` environment's ``evaluate`` (decode, build each
  body with ``createMultiBody``, settle-and-save once, simulate, fitness and labels);
- (c) our MuJoCo backend: the same ``evaluate`` on MuJoCo.

(b) and (c) are timed cold (a fresh environment: every world compiled, as the framework
builds every creature anew) and warm (the worlds cached, as elites are in later
generations). Those cases run on one thread (``sim.threads = 1``); on a machine of several
cores two more use them all, as a run does by default for MuJoCo (``sim.threads = 0``: one
simulation thread per core, each world rolled out as soon as it is compiled while the next
compile) and with ``--workers N`` for PyBullet (a pool of worker processes; PyBullet steps
holding the GIL). The framework's loop has no way to use a second core. Each figure is the
best of ``--repeats`` rounds, the cases interleaved so load drifts hit all alike. Printed:
evaluations/s and the ratio to (a). Targets: (c) >= 10x (a), (b) >= 1.5x (a), cold; each
is judged on one thread and on all the machine's cores.

What is timed is the same on both sides: (a) from its client's ``resetSimulation`` to the
last step of the last creature (its one client is connected before, as the framework's
``Simulation`` is; the DNA's URDF text and motor outputs are made before too, which the
framework does per creature, so it is timed without that work), (b)/(c) the whole
``evaluate``, decoding included. A PyBullet backend keeps the DIRECT clients of closed
worlds for the next worlds, so from the second round on a cold round builds its bodies in
clients the first round opened, as the generations of a run do.

``--clock cpu`` times the one-thread cases by the process's CPU time instead of the wall
clock: on a machine shared with other work the wall clock also counts the time other
processes held the core, differently from round to round. (The cases with several threads
or worker processes are then left out: their work is not this process's CPU time.)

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
#: The clocks a run may time its cases by (``--clock``).
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def _task(engine: str, seconds: float, mode: str = "compat", threads: int = 1) -> Any:
    from evobots.config import build_config
    from evobots.runs.experiment import build_environment

    config, _ = build_config("creature-walk", [
        f"sim.engine={engine}", f"sim.mode={mode}", f"sim.seconds={seconds}",
        f"sim.threads={threads}", "terrain.kind='flat'", "terrain.start=[0.0, 0.0]"])
    return build_environment(config)


def population(n: int) -> np.ndarray:
    from evobots.genomes.creature import CreatureSpace

    rng = np.random.default_rng(0)
    space = CreatureSpace(max_genes=12)
    return np.stack([space.from_genes(rng.random((GENES, 17))) for _ in range(n)])


def framework(genomes: np.ndarray, seconds: float,
              clock: Callable[[], float] = time.perf_counter) -> Callable[[], float]:
    """(a): seed 001's framework loop on URDF files, our compat decoding of the same DNA."""
    import pybullet as p

    from evobots.controllers.creature_motors import WaveMotors
    from evobots.robots.creature import creature_plan
    from evobots.sim.urdf import plan_to_urdf

    task = _task("pybullet", seconds)
    physics = task.physics
    steps = round(seconds / physics.timestep)
    every = physics.substeps
    creatures = []
    for g in genomes:
        plan, motors, _ = creature_plan(task.space.genes(g), mode="compat")
        times = np.arange(steps // every) * physics.control_dt
        targets = WaveMotors.batch([motors], physics.control_dt).open_loop(times)[0]
        creatures.append((plan_to_urdf(plan), targets))
    task.close()
    folder = Path(tempfile.mkdtemp(prefix="evobots-urdf-"))

    def run() -> float:
        client = p.connect(p.DIRECT)
        t0 = clock()
        for i, (urdf, targets) in enumerate(creatures):
            p.resetSimulation(physicsClientId=client)
            p.setGravity(0, 0, -physics.gravity, physicsClientId=client)
            plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
            p.createMultiBody(0, plane, physicsClientId=client)
            path = folder / f"temp{i}.urdf"
            path.write_text(urdf)
            cid = p.loadURDF(str(path), physicsClientId=client)
            p.resetBasePositionAndOrientation(cid, [0, 0, 1], [0, 0, 0, 1],
                                              physicsClientId=client)
            joints = p.getNumJoints(cid, physicsClientId=client)
            for step in range(steps):
                if step % every == 0:
                    u = targets[step // every]
                    for j in range(min(joints, len(u))):
                        p.setJointMotorControl2(cid, j, p.VELOCITY_CONTROL,
                                                targetVelocity=float(u[j]), force=5,
                                                physicsClientId=client)
                p.stepSimulation(physicsClientId=client)
                p.getBasePositionAndOrientation(cid, physicsClientId=client)
        elapsed = clock() - t0
        p.disconnect(physicsClientId=client)
        return elapsed

    return run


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
    cases: dict[str, Callable[[], float]] = {"framework": framework(genomes, args.seconds,
                                                                    clock)}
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
        "clock": args.clock,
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
    print(f"{n} random {GENES}-gene creature DNAs x {args.seconds:g} s, compat physics on flat "
          f"ground, 1 thread, best of {args.repeats}, {args.clock} clock ({result['machine']})")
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
