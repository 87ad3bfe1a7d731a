"""GA engine vs DEAP: OneMax with identical settings, side by side in one process run.

Both sides run DEAP's canonical OneMax example: two-point crossover with cxpb 0.5, bit-flip
mutation with indpb 0.05 applied to an individual with mutpb 0.2, tournaments of 3, full
generational replacement, no elitism. Two settings: 100 bits x population 300 and 1000 bits
x population 1000.

* evobots: the real engine (``GA`` + ``GASettings`` from a validated ``onemax`` config, the
  ``OneMax`` task, the ``Serial`` evaluator), looping ask/evaluate/tell and computing the
  history row exactly as ``RunLoop.step`` does, without the run-directory I/O.
* DEAP: one ``algorithms.eaSimple`` call per seed, no hall of fame. A probe in place of
  ``Statistics`` records each generation's best fitness and subtracts its own time; the
  clock is read as each generation's selection starts. So DEAP is timed bare, while the
  evobots side pays for its full history row (best, mean, min, std, diversity).
* evobots + I/O (optional third column): the full ``RunLoop`` appending history.csv and the
  per-individual fitness log, and writing the checkpoint atomically after every generation.

Seeds are interleaved (evobots, DEAP, RunLoop for seed 0, then seed 1, ...) so machine noise
hits all sides alike. ms/generation is the median over all bred generations of all seeds;
``speedup`` = DEAP ms/gen / evobots ms/gen. Solution quality is measured on the same runs:
generations until the optimum (all ones) and the best fitness at the generation cap.

    python benchmarks/ga_vs_deap.py            # ratio table (~2 min on 2 cores)
    python benchmarks/ga_vs_deap.py --json     # one JSON object on stdout, nothing else
    python benchmarks/ga_vs_deap.py --quick    # smoke run, a few seconds

DEAP comes from the ``bench`` extra (``pip install -e '.[bench]'``); it is imported here only.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from _timing import machine as shared_machine
from evobots.algorithms.selection import ranks
from evobots.config import BaseConfig, build_config
from evobots.evaluation import Serial
from evobots.runs import Experiment, RunLoop

TARGET_SPEEDUP = 20.0


@dataclass(frozen=True)
class Setting:
    bits: int
    population: int
    generations: int  # default generation cap (generations bred after generation 0)
    seeds: int  # default number of seeds
    quick_generations: int


# 1000x1000 needs hundreds of generations to reach all ones (about a minute per seed in
# DEAP), so its default cap compares the best fitness reached instead; 100x300 is cheap
# enough for more seeds and a cap that the optimum is reached well within.
SETTINGS: dict[str, Setting] = {
    "100x300": Setting(100, 300, generations=150, seeds=20, quick_generations=10),
    "1000x1000": Setting(1000, 1000, generations=30, seeds=10, quick_generations=3),
}
QUICK_SEEDS = 2

CXPB, INDPB, MUTPB, TOURNAMENT = 0.5, 0.05, 0.2, 3

#: The evobots side of DEAP's OneMax example, key for key.
GA_SETS = [
    "ga.crossover=two_point",
    f"ga.crossover_rate={CXPB}",
    f"ga.mutation_rate={INDPB}",
    f"ga.mutation_probability={MUTPB}",
    "ga.mutations_per_generation=0",
    "ga.selection=tournament",
    f"ga.tournament_size={TOURNAMENT}",
    "ga.scaling=none",
    "ga.generation_gap=1.0",
    "ga.elitism=0",
]


@dataclass
class Trace:
    """One seed's run: seconds per bred generation and best fitness of generations 0..cap."""

    seconds: list[float]
    best: list[float]


@dataclass
class Side:
    traces: list[Trace] = field(default_factory=list)

    def ms_per_gen(self) -> float:
        return 1e3 * float(np.median([s for t in self.traces for s in t.seconds]))

    def quartiles_ms(self) -> list[float]:
        secs = [s for t in self.traces for s in t.seconds]
        return [1e3 * float(q) for q in np.percentile(secs, [25, 75])]

    def gens_to_optimum(self, optimum: float) -> list[int | None]:
        out: list[int | None] = []
        for t in self.traces:
            hit = [g for g, b in enumerate(t.best) if b >= optimum]
            out.append(hit[0] if hit else None)
        return out

    def best_at_cap(self) -> list[float]:
        return [t.best[-1] for t in self.traces]


# ---------------------------------------------------------------------------- evobots
def evobots_config(bits: int, population: int, generations: int, seed: int) -> BaseConfig:
    # ga.generations counts generation 0, so cap + 1 gives generations 0..cap like eaSimple.
    sets = [*GA_SETS, f"ga.population={population}", f"ga.generations={generations + 1}",
            f"onemax.bits={bits}"]
    config, _ = build_config("onemax", sets, seed=seed)
    return config


def run_evobots(config: BaseConfig) -> Trace:
    """``Experiment.step``: the run loop, history row included, minus the I/O."""
    experiment = Experiment.assemble(config)
    evaluator = Serial(experiment.environment)
    stamps, best = [], []
    while not experiment.done:
        row = experiment.step(evaluator.evaluate)
        stamps.append(time.perf_counter())
        best.append(row["best"])
    evaluator.close()
    return Trace(list(np.diff(stamps)), best)


def run_evobots_runner(config: BaseConfig) -> Trace:
    """The full ``RunLoop``: the same generations plus history, fitness log and checkpoint."""
    with tempfile.TemporaryDirectory(prefix="evobots-bench-") as tmp:
        runner = RunLoop.create(config, Path(tmp) / "run", preset="onemax")
        evaluator = Serial(runner.environment)
        seconds = []
        while not runner.optimizer.done:
            t0 = time.perf_counter()
            runner.step(evaluator.evaluate)
            seconds.append(time.perf_counter() - t0)
        evaluator.close()
        best = [row["best"] for row in runner.rows]
    return Trace(seconds[1:], best)


# ---------------------------------------------------------------------------- DEAP
def deap_classes() -> tuple[Any, Any]:
    """DEAP's creator classes are process-global: create them once, under our own names."""
    from deap import base, creator

    if not hasattr(creator, "EvobotsBenchIndividual"):
        creator.create("EvobotsBenchFitness", base.Fitness, weights=(1.0,))
        creator.create("EvobotsBenchIndividual", list, fitness=creator.EvobotsBenchFitness)
    return creator.EvobotsBenchFitness, creator.EvobotsBenchIndividual


def eval_onemax(individual: list[int]) -> tuple[int]:
    return (sum(individual),)


class DeapProbe:
    """Stands in for ``tools.Statistics`` in eaSimple (which only calls ``compile``).

    It records each generation's best fitness and the time it took to find it, so that
    DEAP's generation times can exclude this measuring: DEAP is timed as if run bare.
    """

    fields: list[str] = []

    def __init__(self) -> None:
        self.best: list[float] = []
        self.spent: list[float] = []

    def compile(self, population: list[Any]) -> dict[str, Any]:
        t0 = time.perf_counter()
        self.best.append(max(ind.fitness.values[0] for ind in population))
        self.spent.append(time.perf_counter() - t0)
        return {}


def run_deap(bits: int, population: int, generations: int, seed: int) -> Trace:
    """DEAP's OneMax example (examples/ga/onemax_short.py) under one eaSimple call."""
    from deap import algorithms, base, tools

    _, individual = deap_classes()
    # eaSimple starts every bred generation by selecting: that call is our clock.
    starts: list[float] = []

    def select(individuals: list[Any], k: int) -> list[Any]:
        starts.append(time.perf_counter())
        return tools.selTournament(individuals, k, tournsize=TOURNAMENT)

    toolbox = base.Toolbox()
    toolbox.register("attr_bool", random.randint, 0, 1)
    toolbox.register("individual", tools.initRepeat, individual, toolbox.attr_bool, bits)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("evaluate", eval_onemax)
    toolbox.register("mate", tools.cxTwoPoint)
    toolbox.register("mutate", tools.mutFlipBit, indpb=INDPB)
    toolbox.register("select", select)
    probe = DeapProbe()

    saved = random.getstate()  # DEAP draws from the global `random`; leave it as we found it
    try:
        random.seed(seed)
        pop = toolbox.population(n=population)
        algorithms.eaSimple(pop, toolbox, cxpb=CXPB, mutpb=MUTPB, ngen=generations,
                            stats=probe, verbose=False)
        starts.append(time.perf_counter())
    finally:
        random.setstate(saved)
    # Generation g runs from its select to the next one, less the probe's pass over it.
    seconds = np.diff(starts) - np.asarray(probe.spent[1:])
    return Trace(seconds.tolist(), [float(b) for b in probe.best])


# ---------------------------------------------------------------------------- statistics
def mean_sd(xs: list[float]) -> tuple[float | None, float | None]:
    if not xs:
        return None, None
    a = np.asarray(xs, dtype=np.float64)
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def mann_whitney_p(x: list[float], y: list[float]) -> float:
    """Two-sided p-value of the Mann-Whitney U test (normal approximation, ties corrected)."""
    n1, n2 = len(x), len(y)
    both = np.asarray([*x, *y], dtype=np.float64)
    r = ranks(both)  # average ranks over ties
    u = float(r[:n1].sum()) - n1 * (n1 + 1) / 2
    n = n1 + n2
    _, counts = np.unique(both, return_counts=True)
    ties = float((counts**3 - counts).sum())
    var = n1 * n2 / 12 * ((n + 1) - ties / (n * (n - 1)))
    if var <= 0:
        return 1.0  # every value equal
    z = (abs(u - n1 * n2 / 2) - 0.5) / math.sqrt(var)
    return min(1.0, math.erfc(max(z, 0.0) / math.sqrt(2)))


def compare(evo: list[float], deap: list[float], higher_is_better: bool) -> dict[str, Any]:
    """evobots vs DEAP on one quality measure: difference of means (2 s.e.) and a rank test."""
    a, b = np.asarray(evo, dtype=np.float64), np.asarray(deap, dtype=np.float64)
    diff = float(a.mean() - b.mean())
    two_se = 2.0 * math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size) \
        if a.size > 1 and b.size > 1 else None
    p = mann_whitney_p(evo, deap)
    if p >= 0.05:
        verdict = "no significant difference"
    else:
        verdict = "evobots better" if (diff > 0) == higher_is_better else "DEAP better"
    return {"diff": diff, "two_se": two_se, "p": p, "verdict": verdict}


def quality(side: Side, bits: int, cap: int) -> dict[str, Any]:
    gens = side.gens_to_optimum(float(bits))
    reached = [float(g) for g in gens if g is not None]
    m, sd = mean_sd(reached)
    bm, bsd = mean_sd(side.best_at_cap())
    censored = [cap + 1.0 if g is None else float(g) for g in gens]
    median = float(np.median(censored))
    return {
        "generations_to_optimum": gens,
        "reached": len(reached),
        "generations_mean": m,  # over the seeds that reached the optimum
        "generations_sd": sd,
        "generations_median": None if median > cap else median,
        "best_at_cap_mean": bm,
        "best_at_cap_sd": bsd,
        "mean_best_per_generation": np.mean([t.best for t in side.traces], axis=0)
        .round(3).tolist(),
    }


def summarise(name: str, sides: dict[str, Side], cap: int, seeds: int) -> dict[str, Any]:
    bits, population = SETTINGS[name].bits, SETTINGS[name].population
    evo, deap = sides["evobots"], sides["deap"]
    out: dict[str, Any] = {
        "bits": bits,
        "population": population,
        "generation_cap": cap,
        "seeds": seeds,
        "ms_per_gen": {k: s.ms_per_gen() for k, s in sides.items()},
        "ms_per_gen_iqr": {k: s.quartiles_ms() for k, s in sides.items()},
        "speedup": deap.ms_per_gen() / evo.ms_per_gen(),
    }
    if "evobots_runner" in sides:
        out["speedup_with_io"] = deap.ms_per_gen() / sides["evobots_runner"].ms_per_gen()
    q: dict[str, Any] = {"evobots": quality(evo, bits, cap), "deap": quality(deap, bits, cap)}
    if q["evobots"]["reached"] or q["deap"]["reached"]:
        # A seed that never reached the optimum ranks behind every seed that did.
        def censored(side: Side) -> list[float]:
            return [cap + 1.0 if g is None else float(g) for g in side.gens_to_optimum(bits)]

        q["generations_to_optimum"] = compare(censored(evo), censored(deap), False)
    q["best_at_cap"] = compare(evo.best_at_cap(), deap.best_at_cap(), True)
    out["quality"] = q
    return out


# ---------------------------------------------------------------------------- driver
def machine() -> dict[str, Any]:
    import deap

    return {**shared_machine(load=False), "deap": deap.__version__}


def run_setting(name: str, generations: int, seeds: int, with_runner: bool,
                log: Any) -> dict[str, Any]:
    bits, population = SETTINGS[name].bits, SETTINGS[name].population
    sides = {"evobots": Side(), "deap": Side()}
    if with_runner:
        sides["evobots_runner"] = Side()
    for seed in range(seeds):
        config = evobots_config(bits, population, generations, seed)
        evo = run_evobots(config)
        sides["evobots"].traces.append(evo)
        sides["deap"].traces.append(run_deap(bits, population, generations, seed))
        if with_runner:
            full = run_evobots_runner(config)
            # Same config and seed: the RunLoop must breed exactly what the bare loop bred.
            if full.best != evo.best:
                raise RuntimeError(f"{name} seed {seed}: RunLoop and ask/tell loop disagree")
            sides["evobots_runner"].traces.append(full)
        log(f"  {name} seed {seed}: evobots best {evo.best[-1]:.0f}, "
            f"DEAP best {sides['deap'].traces[-1].best[-1]:.0f}")
    return summarise(name, sides, generations, seeds)


def _pm(m: float | None, sd: float | None, digits: int = 1) -> str:
    return "-" if m is None or sd is None else f"{m:.{digits}f} ± {sd:.{digits}f}"


def _comparison(c: dict[str, Any]) -> str:
    se = "" if c["two_se"] is None else f" ± {c['two_se']:.1f}"
    return f"evobots - DEAP = {c['diff']:+.1f}{se} (2 s.e.), " \
        f"Mann-Whitney p = {c['p']:.2f}: {c['verdict']}"


def print_table(results: dict[str, dict[str, Any]], info: dict[str, Any]) -> None:
    m = info["machine"]
    print(f"OneMax, evobots vs DEAP eaSimple ({m['cpu']}, {m['nproc']} cores; python "
          f"{m['python']}, numpy {m['numpy']}, deap {m['deap']})")
    print(f"cxpb {CXPB}, two-point; mutpb {MUTPB}, bit-flip indpb {INDPB}; tournament "
          f"{TOURNAMENT}; no elitism. Median ms per generation over all seeds.\n")
    with_io = all("evobots_runner" in r["ms_per_gen"] for r in results.values())
    head = f"{'setting':<10} {'seeds':>5} {'gens':>5} {'DEAP ms':>9} {'evobots ms':>11}"
    head += f" {'speedup':>8}" + (f" {'+I/O ms':>9} {'speedup':>8}" if with_io else "")
    print(head)
    print("-" * len(head))
    for name, r in results.items():
        ms = r["ms_per_gen"]
        line = (f"{name:<10} {r['seeds']:>5} {r['generation_cap']:>5} {ms['deap']:>9.2f} "
                f"{ms['evobots']:>11.3f} {r['speedup']:>7.1f}x")
        if with_io:
            line += f" {ms['evobots_runner']:>9.3f} {r['speedup_with_io']:>7.1f}x"
        print(line)
    print(f"\ntarget: evobots >= {TARGET_SPEEDUP:.0f}x faster per generation: "
          + ", ".join(f"{n} {'met' if r['speedup'] >= TARGET_SPEEDUP else 'NOT met'}"
                      for n, r in results.items()))
    print("\nSolution quality on the same runs (optimum = all ones; generations to optimum "
          "over the seeds that reached it):")
    head = (f"{'setting':<10} {'side':<8} {'reached':>8} {'gens to optimum':>16} "
            f"{'median':>7} {'best at cap':>16}")
    print(head)
    print("-" * len(head))
    for name, r in results.items():
        q = r["quality"]
        for side in ("evobots", "deap"):
            s = q[side]
            med = s["generations_median"]
            print(f"{name:<10} {side:<8} {s['reached']:>4}/{r['seeds']:<3} "
                  f"{_pm(s['generations_mean'], s['generations_sd']):>16} "
                  f"{'>' + str(r['generation_cap']) if med is None else f'{med:.0f}':>7} "
                  f"{_pm(s['best_at_cap_mean'], s['best_at_cap_sd']):>16}")
        if "generations_to_optimum" in q:
            print(f"  generations to optimum (unreached ranked last): "
                  f"{_comparison(q['generations_to_optimum'])}")
        else:
            print(f"  neither side reached the optimum within {r['generation_cap']} generations")
        print(f"  best fitness at generation {r['generation_cap']}: "
              f"{_comparison(q['best_at_cap'])}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print only one JSON object on stdout")
    p.add_argument("--quick", action="store_true",
                   help=f"very short smoke run ({QUICK_SEEDS} seeds, a few generations)")
    p.add_argument("--seeds", type=int, help="seeds per setting (default: "
                   + ", ".join(f"{n} {st.seeds}" for n, st in SETTINGS.items()) + ")")
    p.add_argument("--generations", type=int, help="generation cap for every setting "
                   "(default: " + ", ".join(f"{n} {st.generations}"
                                            for n, st in SETTINGS.items()) + ")")
    p.add_argument("--no-io", action="store_true",
                   help="skip the third column (full RunLoop with run-directory I/O)")
    args = p.parse_args(argv)
    if (args.seeds is not None and args.seeds < 1) or \
            (args.generations is not None and args.generations < 1):
        p.error("--seeds and --generations must be >= 1")
    try:
        deap_classes()
    except ImportError:
        print("ga_vs_deap: DEAP is not installed; pip install -e '.[bench]'", file=sys.stderr)
        return 2

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    results = {}
    for name, st in SETTINGS.items():
        gens = args.generations or (st.quick_generations if args.quick else st.generations)
        seeds = args.seeds or (QUICK_SEEDS if args.quick else st.seeds)
        results[name] = run_setting(name, gens, seeds, not args.no_io, log)
    info = {
        "machine": machine(),
        "command": " ".join(["python", "benchmarks/ga_vs_deap.py", *sys.argv[1:]]),
        "wall_s": round(time.perf_counter() - t0, 1),
        "target_speedup": TARGET_SPEEDUP,
    }
    if args.json:
        doc = {
            "speedup": {n: r["speedup"] for n, r in results.items()},
            "ms_per_gen": {n: r["ms_per_gen"] for n, r in results.items()},
            "generations_to_optimum": {
                n: {s: r["quality"][s]["generations_to_optimum"] for s in ("evobots", "deap")}
                for n, r in results.items()
            },
            "settings": results,
            **info,
        }
        print(json.dumps(doc))
    else:
        print_table(results, info)
        print(f"\n({info['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
