"""Physics throughput: how close evaluation comes to raw ``mj_step`` on the quadruped.

Side by side in one run, on one thread, on the same compiled quadruped model (the
``quadruped-sine`` preset's world):

1. raw: ``mujoco.mj_step(m, d, nstep=N)`` with zero control (every target 0, i.e. each
   servo holding mid-range: the settled standing pose) from the settled start, the physical
   limit of this model on this machine;
2. open loop: ``task.evaluate`` of a batch of sine-gait genomes (control sequence computed up
   front, rolled out by ``mujoco.rollout``; fitness and labels included);
3. closed loop: the same batch with a controller that reads the sensors every control step
   (:class:`~evobots.controllers.sine.FeedbackSine`, stepped by ``mujoco.batch``).

Throughput is physics steps per second of wall time; each figure is the best of
``--repeats`` runs. Targets: open loop >= 0.9 x raw, closed loop >= 0.7 x raw.

A walking robot makes different contacts than a standing one, so the cost per step differs
from the zero-control run in either direction. For the overhead alone the script also times
"raw, same gaits": bare ``mj_step(m, d, nstep=k)`` calls replaying the open-loop batch's own
controls, i.e. exactly the physics of (2) without anything of ours around it.

CGP rows (``--cgp-individuals``, default 100; 0 skips them): ``task.evaluate`` of a
population of different random graphs of the ``quadruped-cgp`` preset (5 x 5 cyclic, basic
functions, no sensors: its whole control sequence is computed for the batch up front and
rolled out by ``mujoco.rollout``) and of ``quadruped-cgp-sensors`` (the graph reads the
joint angles, foot touch and rays every control step: ``mujoco.batch``), next to raw
``mj_step`` with zero control on the same number of steps, and next to bare ``mj_step``
replaying each population's own recorded controls (the very same physics). The CGP kernel
is also timed alone: the open-loop graphs' whole sequence, and the closed-loop graphs fed
the sensor readings recorded from their own evaluation, one control step at a time.
Target: both >= 0.8 x raw.

    python benchmarks/sim_throughput.py [--individuals 32] [--cgp-individuals 100]
        [--seconds 7] [--repeats 3] [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from _timing import best_of, timed

TARGETS = {"open": 0.9, "closed": 0.7, "cgp_open": 0.8, "cgp_closed": 0.8}


def _quadruped(preset: str, seconds: float) -> Any:
    from evobots.config import build_config
    from evobots.environments.quadruped import Quadruped
    from evobots.runs.experiment import build_environment
    from evobots.sim.mujoco import MujocoWorld

    config, _ = build_config(preset, [f"physics.seconds={seconds}", "physics.threads=1"])
    task = build_environment(config)
    assert isinstance(task, Quadruped)
    assert isinstance(task.world(), MujocoWorld)
    return task


def _raw_zero(world: Any, total: int) -> Callable[[], float]:
    """Bare ``mj_step`` for ``total`` steps, every servo at mid-range, from the settled start."""
    import mujoco

    def run() -> float:
        d = mujoco.MjData(world.model)
        world.load_start(d)
        d.ctrl[:] = world.targets_to_ctrl(np.zeros(world.model.nu))
        t0 = time.perf_counter()
        mujoco.mj_step(world.model, d, nstep=total)
        return time.perf_counter() - t0

    return run


def _raw_replay(world: Any, ctrl_seq: np.ndarray, k: int) -> Callable[[], float]:
    """Bare ``mj_step(nstep=k)`` replaying ``ctrl_seq (n, control steps, nu)`` per individual."""
    import mujoco

    def run() -> float:
        d = mujoco.MjData(world.model)
        t0 = time.perf_counter()
        for seq in ctrl_seq:
            world.load_start(d)
            for u in seq:
                d.ctrl[:] = u
                mujoco.mj_step(world.model, d, nstep=k)
        return time.perf_counter() - t0

    return run


def sine_rows(n: int, seconds: float, repeats: int) -> dict[str, Any]:
    from evobots.controllers.sine import FeedbackSine, SineGait
    from evobots.problem import eval_keys

    task = _quadruped("quadruped-sine", seconds)
    world = task.world()
    steps_per_ind = round(seconds / task.settings.physics.timestep)
    total = n * steps_per_ind
    rng = np.random.default_rng(0)
    genomes = task.space.sample(rng, n)
    keys = eval_keys(0, 1, n)
    sine = task.controller(genomes)
    assert isinstance(sine, SineGait)
    gain = rng.normal(0.0, 0.2, (n, sine.n_outputs, world.layout.size))
    closed = FeedbackSine(sine, gain)
    k = task.physics.substeps
    ctrl_seq = world.targets_to_ctrl(
        sine.open_loop(np.arange(steps_per_ind // k) * task.physics.control_dt))

    task.evaluate(genomes, keys)  # warm up: thread pool, buffers
    best = best_of({
        "raw": _raw_zero(world, total),
        "same": _raw_replay(world, ctrl_seq, k),
        "open": timed(lambda: task.evaluate(genomes, keys)),
        "closed": timed(lambda: task.evaluate_controller(closed, keys)),
    }, repeats)
    task.close()
    rate = {name: total / t for name, t in best.items()}
    return {
        "raw_steps_per_s": round(rate["raw"]),
        "open_loop_steps_per_s": round(rate["open"]),
        "closed_loop_steps_per_s": round(rate["closed"]),
        "open_loop_ratio": round(rate["open"] / rate["raw"], 3),
        "closed_loop_ratio": round(rate["closed"] / rate["raw"], 3),
        "raw_same_gaits_steps_per_s": round(rate["same"]),
        "open_loop_vs_same_gaits": round(rate["open"] / rate["same"], 3),
        "individuals": n,
        "steps_per_individual": steps_per_ind,
        "timestep": task.settings.physics.timestep,
        "control_hz": task.settings.physics.control_hz,
    }


def cgp_rows(n: int, seconds: float, repeats: int) -> dict[str, Any]:
    """Random CGP populations, open loop and closed loop, next to raw ``mj_step``."""
    from evobots.controllers.cgp import CGPController
    from evobots.problem import eval_keys

    tasks = {"cgp_open": _quadruped("quadruped-cgp", seconds),
             "cgp_closed": _quadruped("quadruped-cgp-sensors", seconds)}
    w0 = tasks["cgp_open"].world()
    assert tasks["cgp_closed"].world().signature == w0.signature  # one robot, flat ground
    physics = tasks["cgp_open"].physics
    k, dt = physics.substeps, physics.control_dt
    steps_per_ind = round(seconds / physics.timestep)
    nctrl = steps_per_ind // k
    total = n * steps_per_ind
    keys = eval_keys(0, 1, n)
    cases: dict[str, Callable[[], float]] = {"raw": _raw_zero(w0, total)}
    info: dict[str, Any] = {}
    for name, task in tasks.items():
        world = task.world()
        # Each preset its own population of n different random graphs.
        genomes = task.space.sample(np.random.default_rng(1 if name == "cgp_open" else 2), n)
        ctrl = task.controller(genomes)
        assert isinstance(ctrl, CGPController)
        assert ctrl.reads_sensors == (name == "cgp_closed")
        trajs = task.simulate(genomes, keys)  # untimed: warms up, records controls and sensors
        result = task.evaluate(genomes, keys)
        info[name] = {
            "unstable": sum("unstable" in i["labels"] for i in result.info),
            "active_nodes_mean": round(float(ctrl.graphs.active.sum(axis=1).mean()), 2),
        }
        replay = np.stack([world.targets_to_ctrl(t.targets) for t in trajs])
        sensors = np.stack([t.sensors for t in trajs], axis=1)  # (nctrl + 1, n, S)

        def kernel(ctrl: CGPController = ctrl, sensors: np.ndarray = sensors) -> None:
            ctrl.reset()
            if not ctrl.reads_sensors:
                ctrl.open_loop(np.arange(nctrl) * dt)
                return
            for c in range(nctrl):
                ctrl(c * dt, sensors[c])

        cases[name] = timed(lambda task=task, genomes=genomes: task.evaluate(genomes, keys))
        cases[f"{name}_same"] = _raw_replay(world, replay, k)
        cases[f"{name}_kernel"] = timed(kernel)
    best = best_of(cases, repeats)
    for task in tasks.values():
        task.close()
    rate = {name: total / t for name, t in best.items()}
    out: dict[str, Any] = {"raw_steps_per_s": round(rate["raw"]), "individuals": n,
                           "steps_per_individual": steps_per_ind}
    for name in tasks:
        out[name] = {
            "steps_per_s": round(rate[name]),
            "ratio": round(rate[name] / rate["raw"], 3),
            "raw_same_controls_steps_per_s": round(rate[f"{name}_same"]),
            "vs_same_controls": round(rate[name] / rate[f"{name}_same"], 3),
            "kernel_s": round(best[f"{name}_kernel"], 4),
            "kernel_ms_per_control_step": round(1e3 * best[f"{name}_kernel"] / nctrl, 4),
            "kernel_fraction": round(best[f"{name}_kernel"] / best[name], 3),
            "evaluate_s": round(best[name], 3),
            **info[name],
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--individuals", type=int, default=32)
    ap.add_argument("--cgp-individuals", type=int, default=100,
                    help="random graphs per CGP population (0: no CGP rows)")
    ap.add_argument("--seconds", type=float, default=7.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--quick", action="store_true",
                    help="a few short rollouts (a smoke test; the numbers mean little)")
    args = ap.parse_args(argv)
    if args.quick:
        args.individuals, args.seconds, args.repeats = 4, 0.5, 1
        args.cgp_individuals = min(args.cgp_individuals, 4)

    import mujoco

    result = sine_rows(args.individuals, args.seconds, args.repeats)
    if args.cgp_individuals > 0:
        result["cgp"] = cgp_rows(args.cgp_individuals, args.seconds, args.repeats)
    result["mujoco"] = mujoco.__version__
    result["machine"] = f"{platform.machine()} {platform.processor() or platform.system()}"
    if args.json:
        print(json.dumps(result))
        return 0
    r = result
    print(f"quadruped, {r['individuals']} individuals x {r['steps_per_individual']} steps "
          f"({r['timestep'] * 1000:g} ms physics, {r['control_hz']:g} Hz "
          f"control), 1 thread, best of {args.repeats}")
    print(f"  raw mj_step, zero control : {r['raw_steps_per_s']:>10,} steps/s")
    print(f"  raw mj_step, same gaits   : {r['raw_same_gaits_steps_per_s']:>10,} steps/s   "
          f"(open loop / this: {r['open_loop_vs_same_gaits']:.3f})")
    print(f"  open loop (sine, rollout) : {r['open_loop_steps_per_s']:>10,} steps/s   "
          f"ratio {r['open_loop_ratio']:.3f}  (target >= {TARGETS['open']})")
    print(f"  closed loop (sensors)     : {r['closed_loop_steps_per_s']:>10,} steps/s   "
          f"ratio {r['closed_loop_ratio']:.3f}  (target >= {TARGETS['closed']})")
    if "cgp" in r:
        c = r["cgp"]
        print(f"\nCGP quadruped, {c['individuals']} different random graphs x "
              f"{c['steps_per_individual']} steps, 1 thread, best of {args.repeats}")
        print(f"  raw mj_step, zero control : {c['raw_steps_per_s']:>10,} steps/s")
        for name, label in (("cgp_open", "CGP open loop (rollout)  "),
                            ("cgp_closed", "CGP closed loop (sensors)")):
            row = c[name]
            print(f"  {label} : {row['steps_per_s']:>10,} steps/s   ratio {row['ratio']:.3f}"
                  f"  (target >= {TARGETS[name]})")
            print(f"    raw mj_step, same controls: {row['raw_same_controls_steps_per_s']:,} "
                  f"steps/s (CGP / this: {row['vs_same_controls']:.3f}); CGP kernel alone "
                  f"{row['kernel_s']:.3f} s = {row['kernel_ms_per_control_step']:.3f} ms per "
                  f"control step, {100 * row['kernel_fraction']:.1f}% of the evaluation; "
                  f"{row['unstable']} unstable")
    return 0


if __name__ == "__main__":
    sys.exit(main())
