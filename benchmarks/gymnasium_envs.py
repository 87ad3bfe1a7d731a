"""evobots' CMA-ES and a linear policy against EvoTorch's GymNE with PGPE, on Gymnasium's
HalfCheetah-v5 and Ant-v5, at an equal number of environment steps.

* evobots: ``[environment] kind = "gymnasium"`` with the id, a linear policy (zero start,
  weights in [-1, 1]) on observations normalised by a frozen random-action probe (its
  steps counted), one episode per genome started from its own key, CMA-ES with population
  16 and sigma 0.1 (HalfCheetah) or 0.01 (Ant) of the weights' range (:data:`SIGMA`), the
  separable search for policies above :data:`DIAGONAL_ABOVE` genes, ``Experiment.step``
  until the steps (the probe's and every episode's) reach the budget. Its result is its
  champion, the best genome seen.
* EvoTorch 0.6.1 (``benchmarks/_evotorch_runner.py`` in the peer's venv): ``GymNE`` with
  ``Linear(obs_length, act_length)``, its online observation normalisation, one episode
  per solution, ``PGPE`` (ClipUp, symmetric, a center step size tuned for this budget in
  the peer's favour: see the runner) with population 16, stepped until its interaction
  count reaches the budget. Its result is its center.

Both results are scored on the same 10 held-out episodes (reset seeds 10_000..10_009).
Per id and side: the median over seeds of that held-out return and of the wall time, one
process each, the sides interleaved seed by seed. The goal: ahead on both.

    python benchmarks/gymnasium_envs.py                 # 5 seeds, 320,000 steps a run
    python benchmarks/gymnasium_envs.py --quick         # smoke run, about a minute
    python benchmarks/gymnasium_envs.py --no-peer       # evobots only
    python benchmarks/gymnasium_envs.py --first-seed 5  # seeds 5..9: a confirmation
    python benchmarks/gymnasium_envs.py --json out.json

The peer venv:

    python3 -m venv .venv-peers/evotorch
    .venv-peers/evotorch/bin/pip install torch==2.13.0  # a CPU build: 2.13.0+cpu
    .venv-peers/evotorch/bin/pip install evotorch==0.6.1 "gymnasium[mujoco]" "mujoco>=4.1,<4.2"
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from _timing import machine
from evobots.config import validate
from evobots.runs import Experiment

ROOT = Path(__file__).resolve().parents[1]
PEER_PYTHON = ROOT / ".venv-peers" / "evotorch" / "bin" / "python"
RUNNER = Path(__file__).resolve().parent / "_evotorch_runner.py"
TEST_SEEDS = [10_000 + i for i in range(10)]


#: ``--covariance auto``: the separable search above this many genes (Ant's linear policy
#: has 848: full CMA-ES's own sampling then outweighs the episodes), the full one below.
DIAGONAL_ABOVE = 300

#: The default ``--sigma`` per id (a fraction of the weights' range), each the better of
#: two in a 5-seed trial on this budget, as the peer's step size was tuned (see its
#: runner). No one step served both: at 0.1 every Ant sample drives its eight joints hard
#: enough to fall within a few hundred steps (held-out median -64, against 808 at 0.01),
#: and on HalfCheetah 0.1 settles every seed near 1,000 (979 to 1,303) where 0.03 and
#: 0.029 scattered from 27 to 1,768 (medians 1,077 of 5 seeds and 242 of 4); a rule of
#: one sample radius for every width (0.3 / sqrt(genes)) was the second of those. Other
#: ids: 0.1.
SIGMA = {"HalfCheetah-v5": 0.1, "Ant-v5": 0.01}


def _config(env_id: str, seed: int, popsize: int, covariance: str, sigma: float) -> Any:
    return validate({
        "seed": seed, "environment": {"kind": "gymnasium"},
        "gym": {"id": env_id, "episodes": 1, "starts": "individual", "normalise": "probe",
                "probe_episodes": 5, "test_episodes": 0},
        "controller": {"kind": "linear", "bound": 1.0},
        "optimizer": {"kind": "cma-es", "population": popsize, "generations": 10**8,
                      "sigma": sigma, "covariance": covariance},
    }, "benchmark")


def evobots_run(env_id: str, seed: int, steps: int, popsize: int, test: int,
                covariance: str = "auto", sigma: float | None = None) -> dict[str, Any]:
    """One evobots run; ``sigma`` None is the id's in :data:`SIGMA`."""
    if covariance == "auto":  # the policy's width decides: assemble once to count it
        probe = Experiment.assemble(_config(env_id, seed, popsize, "full", 0.1))
        genes = probe.environment.encoding.space.real_bounds()[0].size
        probe.environment.close()
        covariance = "diagonal" if genes > DIAGONAL_ABOVE else "full"
    if sigma is None:
        sigma = SIGMA.get(env_id, 0.1)
    t0, c0 = time.perf_counter(), time.process_time()
    exp = Experiment.assemble(_config(env_id, seed, popsize, covariance, sigma))
    env = exp.environment
    used = 0

    def evaluate(genomes: np.ndarray, keys: np.ndarray) -> Any:
        nonlocal used
        res = env.evaluate(genomes, keys)
        used += sum(int(i["steps"]) for i in res.info or [])
        return res

    generations = 0
    while used + getattr(env, "probe_steps", 0) < steps:
        exp.step(evaluate)
        generations += 1
    used += getattr(env, "probe_steps", 0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    champ = exp.best
    assert champ is not None
    seeds = TEST_SEEDS[:test]
    policy = env.encoding.controller(np.repeat(champ.genome[None], len(seeds), 0))
    returns, _ = env.rollout(policy, seeds)  # type: ignore[attr-defined]
    env.close()
    side = "evobots CMA-ES" if covariance == "full" else "evobots sep-CMA-ES"
    return {"side": side, "env": env_id, "seed": seed, "sigma": sigma, "steps": used,
            "popsize": popsize, "generations": generations, "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3),
            "test_returns": [float(r) for r in returns], "test_mean": float(np.mean(returns))}


def peer_run(python: Path, env_id: str, seed: int, steps: int, popsize: int,
             test: int) -> dict[str, Any]:
    spec = {"env": env_id, "seed": seed, "steps": steps, "popsize": popsize, "test": test}
    out = subprocess.run([str(python), str(RUNNER), json.dumps(spec)], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    return {"runs": len(runs),
            "median_test_return": statistics.median(r["test_mean"] for r in runs),
            "median_wall_s": statistics.median(r["wall_s"] for r in runs),
            "median_steps": statistics.median(r["steps"] for r in runs)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", nargs="+", default=["HalfCheetah-v5", "Ant-v5"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0,
                    help="run seeds FIRST..FIRST+SEEDS-1 (a confirmation on seeds no "
                         "setting was chosen on)")
    # 20 of PGPE's generations of 16 episodes of 1,000 steps.
    ap.add_argument("--steps", type=int, default=320_000, help="environment steps a run")
    ap.add_argument("--popsize", type=int, default=16, help="evobots' population")
    ap.add_argument("--peer-popsize", type=int, default=16, help="PGPE's population")
    ap.add_argument("--test", type=int, default=10, help="held-out episodes (at most 10)")
    ap.add_argument("--quick", action="store_true", help="1 seed, 20,000 steps, 2 episodes")
    ap.add_argument("--no-peer", action="store_true", help="evobots only")
    ap.add_argument("--covariance", choices=["full", "diagonal", "auto"], default="auto",
                    help="evobots' CMA-ES: full, diagonal (separable), or auto: diagonal "
                         "above 300 genes (Ant's 848), full below (HalfCheetah's 108)")
    ap.add_argument("--sigma", type=float, default=None,
                    help="evobots' initial step, a fraction of the weights' range "
                         "(default: 0.1 for HalfCheetah-v5, 0.01 for Ant-v5)")
    ap.add_argument("--peer-python", type=Path, default=PEER_PYTHON)
    ap.add_argument("--json", type=Path, help="write every run and the summary here")
    args = ap.parse_args()
    if args.quick:
        args.seeds, args.steps, args.test = 1, 20_000, 2
    peer = not args.no_peer
    if peer and not args.peer_python.exists():
        print(f"no peer venv at {args.peer_python}: see this script's docstring, or "
              "--no-peer", file=sys.stderr)
        return 2
    runs: list[dict[str, Any]] = []
    for env_id in args.envs:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            runs.append(evobots_run(env_id, seed, args.steps, args.popsize, args.test,
                                    args.covariance, args.sigma))
            if peer:
                runs.append(peer_run(args.peer_python, env_id, seed, args.steps,
                                     args.peer_popsize, args.test))
            for r in runs[-2 if peer else -1:]:
                print(f"{r['env']:<15} {r['side']:<15} seed {r['seed']}: held-out "
                      f"{r['test_mean']:9.1f}  {r['steps']:>8} steps  {r['wall_s']:7.1f} s",
                      flush=True)
    table: dict[str, Any] = {}
    print(f"\n| id | side | held-out return (median of {args.seeds}) | wall s (median) "
          "| steps |")
    print("|---|---|---:|---:|---:|")
    for env_id in args.envs:
        # Each id's own sides: --covariance auto searches HalfCheetah in full and Ant in
        # the diagonal.
        for side in sorted({r["side"] for r in runs if r["env"] == env_id}):
            s = summary([r for r in runs if r["env"] == env_id and r["side"] == side])
            table[f"{env_id} / {side}"] = s
            print(f"| {env_id} | {side} | {s['median_test_return']:.1f} | "
                  f"{s['median_wall_s']:.1f} | {s['median_steps']:.0f} |")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "args": {
            k: str(v) for k, v in vars(args).items()}, "summary": table, "runs": runs},
            indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
