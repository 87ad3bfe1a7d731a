"""CMA-ES against our GA at an equal number of evaluations: best fitness, median of N seeds.

Three problems, each maximised:

* ``sphere``: the 10-D sphere ``-sum(x²)`` on [-5.12, 5.12]¹⁰;
* ``rastrigin``: the 10-D Rastrigin function (negated) on the same box, many local optima;
* ``quadruped-sine``: the thesis quadruped's sine gait (seed 002) as the ``quadruped-sine``
  presets score it (28 genes, cm/s), with the GA of ``quadruped-sine-ga`` (``quadruped-sine``
  itself now runs CMA-ES, on this benchmark's evidence).

The GA is the preset's (the function problems use the GA a user would set up for real
genes: 50 individuals, tournaments of 3, uniform crossover, per-gene Gaussian mutation,
2 elites). Its evaluations are counted, and CMA-ES gets as many: ``cma-es`` (λ = 16, one
search) and ``ipop`` (the same with up to 8 restarts, each with twice the population).
Each side's randomness comes from the seed as a run's does, so every number here repeats.
For each problem the table gives the median best fitness (and its interquartile range)
over the seeds, Vargha-Delaney's A12 of CMA-ES against the GA and the two-sided
Mann-Whitney p.

    python benchmarks/cmaes_vs_ga.py                    # all three, 10 seeds (~40 min, 2 cores)
    python benchmarks/cmaes_vs_ga.py --problems sphere rastrigin --seeds 10
    python benchmarks/cmaes_vs_ga.py --json out.json
    python benchmarks/cmaes_vs_ga.py --cache runs.jsonl  # finished runs kept: a rerun goes on

docs/benchmarks.md has the results.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import mannwhitneyu

from _timing import machine
from evobots.algorithms import GA, GASettings, Optimizer
from evobots.algorithms.cmaes import CMAES, CMAESSettings
from evobots.config import build_config
from evobots.genomes import RealSpace
from evobots.problem import eval_keys
from evobots.report.stats import vargha_delaney_a
from evobots.runs.experiment import build_environment, run_seed_sequences

DIM = 10
BOX = 5.12
#: The preset whose GA a robot problem is run with (the problem's world is the same).
GA_PRESETS = {"quadruped-sine": "quadruped-sine-ga"}
FUNCTION_GA = {"population": 50, "generations": 200, "selection": "tournament",
               "tournament_size": 3, "crossover": "uniform", "crossover_rate": 0.5,
               "mutation_rate": 0.1, "elitism": 2}
SIDES = ("ga", "cma-es", "ipop")


def sphere(x: np.ndarray) -> np.ndarray:
    return -np.sum(x**2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    return -(10 * x.shape[1] + np.sum(x**2 - 10 * np.cos(2 * np.pi * x), axis=1))


FUNCTIONS = {"sphere": sphere, "rastrigin": rastrigin}


def ga_budget(settings: GASettings) -> int:
    """Evaluations of a GA run to the end: the first population, then the children of each
    later generation (survivors keep their fitness)."""
    keep = min(settings.population, max(settings.population
                                        - round(settings.generation_gap * settings.population),
                                        settings.elitism))
    return settings.population + (settings.generations - 1) * (settings.population - keep)


def optimizer(side: str, space: RealSpace, ga: GASettings, seed: int) -> Optimizer:
    opt_seed, _ = run_seed_sequences(seed)
    rng = np.random.default_rng(opt_seed)
    if side == "ga":
        return GA(space, ga, rng)
    # The budget, not a generation count, ends a CMA-ES run here (run_one).
    settings = CMAESSettings(population=16, generations=10**8,
                             restarts=8 if side == "ipop" else 0)
    return CMAES(space, settings, rng)


def run_one(problem: str, side: str, seed: int) -> dict[str, Any]:
    """One run to the GA's budget; returns its best fitness and evaluations."""
    t0 = time.perf_counter()
    if problem in FUNCTIONS:
        space = RealSpace.box(-BOX, BOX, DIM, sigma=0.1)
        ga = GASettings(**FUNCTION_GA)
        f = FUNCTIONS[problem]

        def evaluate(genomes: np.ndarray, gen: int) -> np.ndarray:
            return f(genomes)
    else:
        config, _ = build_config(GA_PRESETS.get(problem, problem), seed=seed)
        env = build_environment(config)
        space = env.space  # type: ignore[assignment]
        ga = config.optimizer

        def evaluate(genomes: np.ndarray, gen: int) -> np.ndarray:
            return env.evaluate(genomes, eval_keys(seed, gen, len(genomes))).fitness
    opt = optimizer(side, space, ga, seed)
    budget = ga_budget(ga)
    while not opt.done and opt.evaluations < budget:
        genomes = opt.ask()
        if opt.evaluations + len(genomes) > budget:  # the last batch cut to the budget
            break
        opt.tell(evaluate(genomes, opt.generation + 1))
    return {"problem": problem, "side": side, "seed": seed, "best": float(opt.best_fitness),
            "evaluations": opt.evaluations, "budget": budget,
            "stop": opt.stop_reason() or "budget",
            "wall_s": round(time.perf_counter() - t0, 3)}


def summarise(runs: list[dict[str, Any]], problem: str) -> dict[str, Any]:
    out: dict[str, Any] = {"problem": problem}
    best = {side: np.array([r["best"] for r in runs if r["problem"] == problem
                            and r["side"] == side]) for side in SIDES}
    for side, b in best.items():
        q1, med, q3 = np.percentile(b, [25, 50, 75])
        out[side] = {"median": float(med), "iqr": [float(q1), float(q3)], "n": int(b.size),
                     "evaluations": int(np.median([r["evaluations"] for r in runs
                                                   if r["problem"] == problem
                                                   and r["side"] == side]))}
    for side in ("cma-es", "ipop"):
        out[side]["a12_vs_ga"] = round(vargha_delaney_a(best[side], best["ga"]), 3)
        out[side]["p_vs_ga"] = float(mannwhitneyu(best[side], best["ga"]).pvalue)
    out["winner"] = max(SIDES, key=lambda s: out[s]["median"])
    return out



def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problems", nargs="+", default=["sphere", "rastrigin", "quadruped-sine"])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--json", type=Path, help="also write the runs and the table here")
    ap.add_argument("--cache", type=Path, help="a JSON-lines file of finished runs: those in "
                                               "it are not run again, new ones are added")
    args = ap.parse_args(argv)
    jobs = [(p, side, seed) for p in args.problems for side in SIDES for seed in range(args.seeds)]
    done: dict[tuple[str, str, int], dict[str, Any]] = {}
    if args.cache and args.cache.exists():
        for line in args.cache.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[(r["problem"], r["side"], r["seed"])] = r
    todo = [j for j in jobs if j not in done]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        for r in pool.map(run_one, *zip(*todo, strict=True)) if todo else []:
            done[(r["problem"], r["side"], r["seed"])] = r
            if args.cache:
                with args.cache.open("a") as f:
                    f.write(json.dumps(r) + "\n")
    runs = [done[j] for j in jobs]
    table = [summarise(runs, p) for p in args.problems]
    print(f"CMA-ES vs GA at the GA's evaluation budget, median best fitness (IQR) of "
          f"{args.seeds} seeds; {time.perf_counter() - t0:.0f} s on {args.workers} workers")
    print("| problem | budget | GA | CMA-ES | A12, p | IPOP-CMA-ES | A12, p | best |")
    print("|---|---|---|---|---|---|---|---|")
    for row in table:
        budget = next(r["budget"] for r in runs if r["problem"] == row["problem"])

        def cell(side: str, row: dict[str, Any] = row) -> str:
            s = row[side]
            return f"{s['median']:.4g} ({s['iqr'][0]:.4g}..{s['iqr'][1]:.4g})"

        print(f"| {row['problem']} | {budget} | {cell('ga')} | {cell('cma-es')} | "
              f"{row['cma-es']['a12_vs_ga']}, {row['cma-es']['p_vs_ga']:.2g} | {cell('ipop')} | "
              f"{row['ipop']['a12_vs_ga']}, {row['ipop']['p_vs_ga']:.2g} | {row['winner']} |")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine(), "table": table, "runs": runs},
                                        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
