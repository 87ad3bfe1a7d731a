"""Scaling: evaluations per second on one machine, serial, process pool and Ray, and what
the driver and the results database cost, to say how far more nodes help.

The workload is fixed: one batch of ``--individuals`` random sine-gait genomes of the
``quadruped-sine-ga`` preset (7 s of simulated walking each, one physics thread per process),
scored side by side, the evaluators interleaved so that load drifts hit all alike, best of
``--repeats``:

1. serial: ``Serial`` in this process;
2. pool: ``ProcessPool`` with 2 worker processes;
3. ray: ``RayEvaluator`` with 2 actors on a local Ray of 2 CPUs started here.

In two rounds, each evaluator as a user runs it: serial against the pool with no Ray
running, then serial against Ray with Ray running (Ray's own processes, its GCS and raylet,
take a share of the 2 cores even when idle, and that share is Ray's cost; a pool measured
beside them ran up to a quarter slower). Serial, on one core, is the anchor between the
rounds: Ray's ratio to the pool is its speed-up over serial in round 2 over the pool's in
round 1.

Each evaluator first scores the batch once untimed (workers start, models compile, Ray
measures a row's cost and sizes its chunks). Printed: evaluations/s, the speed-up over
serial, ms per evaluation and Ray's overhead per evaluation over the pool. Targets: pool
>= 1.8x serial, Ray within 10% of the pool.

Then what stays on the driver however many nodes evaluate: a generation's ask/tell, history
row and run-directory writes (``RunLoop.step`` with the evaluation already done), and the
results database's write of one finished run (``read_run_summary`` + ``ResultsDB.record``,
SQLite), the cost a sweep driver pays per run, and what one Ray task costs the driver
(no-op actor calls sent at once). From those it predicts one run's speed-up on 2 to 64
CPUs and how many runs at once one database keeps up with (see :func:`scaling_model`).

    python benchmarks/scaling.py [--individuals 64] [--seconds 7] [--repeats 5]
        [--generations 30] [--db URL] [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import secrets
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from _timing import best_of, timed

TARGETS = {"pool_speedup": 1.8, "ray_vs_pool": 0.9}
WORKERS = 2


def _config(individuals: int, seconds: float, generations: int = 60) -> Any:
    from evobots.config import build_config

    config, _ = build_config("quadruped-sine-ga", [
        f"physics.seconds={seconds}", "physics.threads=1", f"ga.population={individuals}",
        f"ga.generations={generations}", f"run.workers={WORKERS}"])
    return config


def _start_ray() -> Any:
    """A local Ray of WORKERS CPUs, its own token (nothing written to ~/.ray)."""
    os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(16))
    import ray

    if not ray.is_initialized():
        ray.init(address="local", num_cpus=WORKERS, include_dashboard=False,
                 log_to_driver=False, configure_logging=False, logging_level="ERROR")
    return ray


def _sig(x: float) -> float:
    """``x`` to 4 significant digits (a ratio of a quick smoke run may be 0.008)."""
    return float(f"{x:.4g}")


def throughput(individuals: int, seconds: float, repeats: int) -> dict[str, Any]:
    from evobots.evaluation import Serial
    from evobots.evaluation.pool import ProcessPool
    from evobots.evaluation.ray import RayEvaluator
    from evobots.problem import eval_keys
    from evobots.runs.experiment import build_environment

    config = _config(individuals, seconds)
    task = build_environment(config)
    genomes = task.space.sample(np.random.default_rng(0), individuals)
    keys = eval_keys(0, 1, individuals)
    reference: list[np.ndarray] = []

    def warmed(evaluators: dict[str, Any]) -> dict[str, Callable[[], float]]:
        for ev in evaluators.values():  # untimed: start, compile, size the chunks
            fit = ev.evaluate(genomes, keys).fitness
            reference.append(fit)
            assert np.array_equal(fit, reference[0]), "evaluators disagree"
        return {name: timed(lambda ev=ev: ev.evaluate(genomes, keys))
                for name, ev in evaluators.items()}

    serial = Serial(task)
    try:
        # Round 1, no Ray: serial against the pool.
        pool = ProcessPool(task, WORKERS)
        try:
            first = best_of(warmed({"serial": serial, "pool": pool}), repeats)
        finally:
            pool.close()
        # Round 2, Ray running: serial against Ray.
        ray = _start_ray()
        evaluator = RayEvaluator(task, WORKERS)
        try:
            second = best_of(warmed({"serial": serial, "ray": evaluator}), repeats)
            chunks = len(ray_chunks(evaluator, individuals))
            task_ms = ray_task_ms(ray, 400 if repeats > 1 else 40)
        finally:
            evaluator.close()
            ray.shutdown()
    finally:
        task.close()
    # Ray's time in round 1's terms, by serial's time in both rounds.
    best = {"serial": first["serial"], "pool": first["pool"],
            "ray": second["ray"] * first["serial"] / second["serial"]}
    rate = {name: individuals / t for name, t in best.items()}
    ms = {name: 1e3 * t / individuals for name, t in best.items()}
    return {
        "individuals": individuals, "seconds": seconds, "workers": WORKERS,
        "evals_per_s": {k: round(v, 2) for k, v in rate.items()},
        "ms_per_eval": {k: round(v, 3) for k, v in ms.items()},
        "speedup": {k: _sig(rate[k] / rate["serial"]) for k in ("pool", "ray")},
        "ray_vs_pool": _sig(best["pool"] / best["ray"]),
        "ray_overhead_ms_per_eval": round(ms["ray"] - ms["pool"], 3),
        "round2_ms_per_eval": {k: round(1e3 * v / individuals, 3) for k, v in second.items()},
        "ray_chunks": chunks,
        "ray_task_ms": round(task_ms, 3),
    }


class _Noop:
    def call(self) -> int:
        return 0


def ray_task_ms(ray: Any, calls: int) -> float:
    """What one Ray task costs the driver: ``calls`` no-op actor calls sent at once, as a
    batch's chunks are, spread over WORKERS actors (the actors' own work is nil)."""
    actors = [ray.remote(num_cpus=0)(_Noop).remote() for _ in range(WORKERS)]
    try:
        ray.get([a.call.remote() for a in actors])  # started
        t0 = time.perf_counter()
        ray.get([actors[i % WORKERS].call.remote() for i in range(calls)])
        return 1e3 * (time.perf_counter() - t0) / calls
    finally:
        for a in actors:
            ray.kill(a)


def ray_chunks(evaluator: Any, n: int) -> list[slice]:
    """The chunks the Ray evaluator now cuts a batch of ``n`` into."""
    from evobots.evaluation.base import split
    from evobots.evaluation.ray import chunk_count

    return split(n, chunk_count(n, evaluator.workers, evaluator.row_s))


def driver(individuals: int, seconds: float, generations: int,
           db_url: str | None = None) -> dict[str, Any]:
    """ms per generation the driver spends outside evaluation, and ms per run recorded in
    the results database (a new SQLite file, or ``db_url``)."""
    from evobots.problem import EvalResult
    from evobots.runs.db import ResultsDB
    from evobots.runs.run_loop import RunLoop
    from evobots.runs.summary import read_run_summary

    config = _config(individuals, seconds, generations)
    rng = np.random.default_rng(1)

    def scored(genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        # The evaluation already done: fitness only, what the driver receives.
        return EvalResult(rng.uniform(0, 30, len(genomes)),
                          [{"labels": []} for _ in range(len(genomes))])

    with tempfile.TemporaryDirectory(prefix="evobots-scaling-") as tmp:
        run_dir = Path(tmp) / "run"
        runner = RunLoop.create(config, run_dir, preset="quadruped-sine-ga")
        times = []
        while not runner.optimizer.done:
            t0 = time.perf_counter()
            runner.step(scored)
            times.append(time.perf_counter() - t0)
        runner.save()
        url = db_url or f"sqlite:///{Path(tmp) / 'results.db'}"
        db = ResultsDB(url, writer=True)
        try:
            # A sweep of its own in a shared database: a new identity every time.
            sweep = db.ensure_sweep(f"scaling-{secrets.token_hex(8)}", name="scaling",
                                    description="benchmarks/scaling.py", source="", spec="",
                                    base="quadruped-sine-ga", metrics=[], out=Path(tmp))
            cells = [SimpleNamespace(name=f"r{i}", cell_label="c", overrides={}, labels={},
                                     seed=i) for i in range(5)]
            ids = db.ensure_runs(sweep, cells)
            writes = []
            for run_id in ids.values():
                t0 = time.perf_counter()
                data = read_run_summary(run_dir)
                db.record(run_id, status="finished", error=None, host="here",
                          started=None, finished=time.time(), data=data)
                writes.append(time.perf_counter() - t0)
        finally:
            db.close()
    return {
        "generations": len(times),
        "ms_per_generation": round(1e3 * float(np.median(times)), 3),
        "db_write_ms_per_run": round(1e3 * float(np.median(writes)), 3),
        "db": db.engine.dialect.name,
    }


#: CPU counts the scaling model predicts for.
MODEL_CPUS = (2, 8, 16, 32, 64)


def scaling_model(t: dict[str, Any], d: dict[str, Any]) -> dict[str, Any]:
    """Predicted speed-ups of one run on P CPUs, and how many runs one database keeps up
    with, from the measured costs.

    A generation of N individuals on P CPUs takes about max(e, N * e / P) of evaluation
    (e: the ms of one evaluation on one CPU; no individual is split, so a generation never
    takes less than one), plus the driver's g ms (ask/tell, history, logs), plus c ms for
    each Ray task it sends: min(2 P, N) of them. Against N * e + g on one CPU. A sweep's
    driver records a finished run in w ms, so runs of R s each keep it busy only when more
    than 1000 * R / w of them run at once.
    """
    n, e, c = t["individuals"], t["ms_per_eval"]["serial"], t["ray_task_ms"]
    g, w = d["ms_per_generation"], d["db_write_ms_per_run"]
    one = n * e + g
    speedup = {}
    for p in MODEL_CPUS:
        gen = max(e, n * e / p) + g + c * min(2 * p, n)
        speedup[str(p)] = round(one / gen, 1)
    run_s = one * 60 / 1e3  # 60 generations (the preset's) on one CPU
    return {
        "speedup_at_cpus": speedup,
        "driver_ms_per_generation_at_max": round(g + c * n, 3),
        "run_s_one_cpu": round(run_s, 1),
        "db_keeps_up_with_concurrent_runs": round(1e3 * run_s / w),
    }


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--individuals", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=7.0, help="simulated s per evaluation")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--generations", type=int, default=30,
                    help="generations of the driver-overhead run")
    ap.add_argument("--db", metavar="URL",
                    help="time the run's write in this results database (default: a new "
                         "SQLite file), e.g. postgresql+psycopg://user@host/evobots")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true",
                    help="a few short rollouts (a smoke test; the numbers mean little)")
    args = ap.parse_args(argv)
    if args.quick:
        args.individuals, args.seconds, args.repeats, args.generations = 4, 0.3, 1, 3

    load_before = _load()
    result: dict[str, Any] = {"throughput": throughput(args.individuals, args.seconds,
                                                      args.repeats)}
    result["driver"] = driver(args.individuals, args.seconds, args.generations, args.db)
    result["model"] = scaling_model(result["throughput"], result["driver"])
    import mujoco
    import ray

    result["versions"] = {"python": platform.python_version(), "mujoco": mujoco.__version__,
                          "ray": ray.__version__}
    result["machine"] = (f"{platform.machine()} {platform.processor() or platform.system()}, "
                         f"{os.cpu_count()} CPUs")
    result["load_average"] = {"before": load_before, "after": _load()}
    if args.json:
        print(json.dumps(result))
        return 0
    t, d, m = result["throughput"], result["driver"], result["model"]
    print(f"quadruped-sine, {t['individuals']} individuals x {t['seconds']:g} s, "
          f"{t['workers']} workers, 1 physics thread each, best of {args.repeats} "
          f"(load {load_before} -> {result['load_average']['after']})")
    print("  round 1, no Ray running:")
    for name in ("serial", "pool"):
        line = (f"    {name:<7}: {t['evals_per_s'][name]:>9.2f} evals/s  "
                f"{t['ms_per_eval'][name]:>9.3f} ms/eval")
        if name == "pool":
            line += f"  speed-up {t['speedup'][name]:.3f}x (target >= {TARGETS['pool_speedup']})"
        print(line)
    print("  round 2, Ray running:")
    for name in ("serial", "ray"):
        ms = t["round2_ms_per_eval"][name]
        print(f"    {name:<7}: {1e3 / ms:>9.2f} evals/s  {ms:>9.3f} ms/eval")
    print(f"  ray / pool: {t['ray_vs_pool']:.3f} (target >= {TARGETS['ray_vs_pool']}); "
          f"overhead {t['ray_overhead_ms_per_eval']:+.3f} ms/eval over the pool; "
          f"{t['ray_chunks']} chunks per batch")
    print(f"  ray: speed-up {t['speedup']['ray']:.3f}x over serial (round 2); "
          f"{t['ms_per_eval']['ray']:.3f} ms/eval in round 1's terms")
    print(f"\ndriver, {d['generations']} generations: {d['ms_per_generation']:.3f} ms per "
          f"generation outside evaluation (ask/tell, history, logs, checkpoint)")
    print(f"results database ({d['db']}): {d['db_write_ms_per_run']:.3f} ms to record one "
          "finished run")
    shown = ", ".join(f"{p} CPUs {x:g}x" for p, x in m["speedup_at_cpus"].items())
    print(f"\nRay task: {t['ray_task_ms']:.3f} ms of the driver's time each")
    print(f"one run of {t['individuals']}, predicted speed-up: {shown} (no further than one "
          f"individual per CPU; the driver's share then {m['driver_ms_per_generation_at_max']:.1f}"
          " ms a generation)")
    print(f"a sweep's database keeps up with ~{m['db_keeps_up_with_concurrent_runs']:,} "
          f"runs of {m['run_s_one_cpu']:g} s at once")
    return 0


if __name__ == "__main__":
    sys.exit(main())
