"""Seed 000's two quantitative claims about its x² example, measured and worked out.

Seed 000 (000_bb4c17d2725c2faa.txt, "Genetic Algorithms") makes two predictions:

* **The two-peak curve.** With "a curve like this" (two peaks) and a population that is "too
  smal", the GA gets "stuck in one of the two peaks. Offhand I'd say 50% chance that the wrong
  peak is found", and "a random mutation can help to get unstuck". ``two-peaks`` runs the
  ``x-squared-two-peaks`` preset over seeds 0..N-1 with its 1% mutation and without
  mutation, and counts the runs whose final population stands on the right peak (most of it
  past the valley), with exact (Clopper-Pearson) 95% intervals, a binomial test of the
  seed's 50% and Fisher's exact test of "with mutation more often".
* **Inbreeding.** From parents 200 and 86, crossover only and a population of 4, "it can be
  predicted that the most likely outcome will be 11011110 (222)". ``inbreeding`` works the
  seed's own process through exactly, as a Markov chain over the two survivors (every
  one-point cut equally likely), under each reading of it, and next to it measures what the
  ``x-squared-inbreeding`` preset (and the pairing it had before, truncation draws) ends on.

    python benchmarks/seed000.py                 # both tables, about 10 s
    python benchmarks/seed000.py two-peaks --seeds 100
    python benchmarks/seed000.py inbreeding --seeds 1000
    python benchmarks/seed000.py --json          # one JSON object on stdout

docs/seed000.md has the results.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from collections.abc import Sequence
from typing import Any

BITS = 8
FULL = (1 << BITS) - 1
#: One-point cuts after position k = 1..7 (the operators' cut points, 1..length-1): child 1
#: takes parent a's first k bits and parent b's rest.
PREFIXES = [(FULL << (BITS - k)) & FULL for k in range(1, BITS)]
PARENTS = (200, 86)
#: The seed's own first generation: "In decimal the children are 72 and 214".
SEED_TABLE = (200, 86, 72, 214)


# ---------------------------------------------------------------------------- inbreeding
def cross(a: int, b: int, prefix: int) -> tuple[int, int]:
    """One-point crossover of 8-bit a and b: (a's prefix + b's rest, b's prefix + a's rest)."""
    return (a & prefix) | (b & ~prefix & FULL), (b & prefix) | (a & ~prefix & FULL)


def best_two(pool: Sequence[int], distinct: bool) -> tuple[int, int]:
    """The two best of the pool (x² is increasing, so the two largest x). ``distinct``: two
    different strings where there are; otherwise clones count as two creatures."""
    s = sorted(set(pool) if distinct else pool, reverse=True)
    return s[0], s[1] if len(s) > 1 else s[0]


def step(state: tuple[int, int], pairing: str, distinct: bool) -> dict[tuple[int, int], float]:
    """One generation from the two survivors: the next two survivors and their chances.

    ``pairing="seed"``: the two survivors cross each other ("the best performers ... are
    selected to cross over again"). ``"draws"``: each parent drawn uniformly from the two
    (truncation selection with replacement), so half the pairs are a string and itself."""
    a, b = state
    pairs = [(a, b)] if pairing == "seed" else [(a, a), (a, b), (b, a), (b, b)]
    out: dict[tuple[int, int], float] = defaultdict(float)
    for p, q in pairs:
        for prefix in PREFIXES:
            out[best_two([a, b, *cross(p, q, prefix)], distinct)] += 1 / (len(pairs) * 7)
    return out


def first_survivors(start: str, distinct: bool) -> dict[tuple[int, int], float]:
    """Generation 0's two best: the seed's table (200, 86, 72, 214), or 200 and 86 with their
    children by a random cut (the preset's ``x_squared.initial = [200, 86]``)."""
    if start == "table":
        return {best_two(SEED_TABLE, distinct): 1.0}
    out: dict[tuple[int, int], float] = defaultdict(float)
    for prefix in PREFIXES:
        out[best_two([*PARENTS, *cross(*PARENTS, prefix)], distinct)] += 1 / 7
    return out


def inbreeding_chain(start: str, pairing: str, distinct: bool,
                     generations: int = 400) -> dict[int, float]:
    """The chance of each final best x, run until no cut can change the survivors (the
    seed's "untill the fitness no longer rises"; 400 generations leave < 1e-12 undecided)."""
    dist = first_survivors(start, distinct)
    for _ in range(generations):
        nxt: dict[tuple[int, int], float] = defaultdict(float)
        for s, p in dist.items():
            for t, q in step(s, pairing, distinct).items():
                nxt[t] += p * q
        dist = nxt
    best: dict[int, float] = defaultdict(float)
    for s, p in dist.items():
        best[s[0]] += p
    return dict(sorted(best.items()))


def measured_inbreeding(seeds: int, sets: Sequence[str] = ()) -> dict[int, int]:
    """Final best x of the ``x-squared-inbreeding`` preset over seeds 0..seeds-1."""
    from evobots.config import build_config
    from evobots.genomes import bits_to_int
    from evobots.runs.experiment import Experiment

    finals: Counter[int] = Counter()
    for s in range(seeds):
        cfg, _ = build_config("x-squared-inbreeding", list(sets), s)
        experiment = Experiment.assemble(cfg)
        experiment.evolve()
        assert experiment.optimizer.best_genome is not None
        finals[int(bits_to_int(experiment.optimizer.best_genome[None])[0])] += 1
    return dict(sorted(finals.items()))


# ---------------------------------------------------------------------------- two peaks
def two_peak_runs(seeds: Sequence[int], sets: Sequence[str] = ()) -> list[bool]:
    """For each seed: does the ``x-squared-two-peaks`` run end with most of its final
    population on the right peak? (With elitism 2 its best is there too.)"""
    from evobots.config import build_config
    from evobots.environments.x_squared import on_right_peak
    from evobots.genomes import bits_to_int
    from evobots.runs.experiment import Experiment

    out = []
    for s in seeds:
        cfg, _ = build_config("x-squared-two-peaks", list(sets), s)
        experiment = Experiment.assemble(cfg)
        experiment.evolve()
        pop = experiment.optimizer.population
        assert pop is not None
        out.append(bool(on_right_peak(bits_to_int(pop)).mean() > 0.5))
    return out


def two_peaks(seeds: int) -> dict[str, Any]:
    from scipy import stats

    rows: dict[str, Any] = {}
    for label, sets in (("mutation 1%", []), ("no mutation", ["ga.mutation_rate=0"])):
        right = sum(two_peak_runs(range(seeds), sets))
        ci = stats.binomtest(right, seeds).proportion_ci(0.95, method="exact")
        wrong = seeds - right
        rows[label] = {"right": right, "seeds": seeds, "rate": right / seeds,
                       "ci95": [ci.low, ci.high],
                       # The seed's guess: "50% chance that the wrong peak is found".
                       "p_wrong_is_50pc": stats.binomtest(wrong, seeds, 0.5).pvalue}
    m, n = rows["mutation 1%"]["right"], rows["no mutation"]["right"]
    fisher = stats.fisher_exact([[m, seeds - m], [n, seeds - n]], alternative="greater")
    return {"rows": rows, "fisher_p_mutation_greater": float(fisher.pvalue)}


def inbreeding(seeds: int) -> dict[str, Any]:
    chains = {f"{start} {pairing} {'distinct' if distinct else 'clones'}":
              inbreeding_chain(start, pairing, distinct)
              for start in ("table", "random") for pairing in ("seed", "draws")
              for distinct in (False, True)}
    measured = {"best (the preset)": measured_inbreeding(seeds),
                "truncation (before)": measured_inbreeding(seeds, ["ga.selection=truncation"])}
    return {"chains": chains, "measured": measured, "seeds": seeds}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", nargs="?", choices=["two-peaks", "inbreeding", "all"],
                    default="all")
    ap.add_argument("--seeds", type=int, default=None,
                    help="seeds per setting (default 100 for two-peaks, 1000 for inbreeding)")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    args = ap.parse_args(argv)
    out: dict[str, Any] = {}
    if args.what in ("two-peaks", "all"):
        out["two_peaks"] = two_peaks(args.seeds or 100)
    if args.what in ("inbreeding", "all"):
        out["inbreeding"] = inbreeding(args.seeds or 1000)
    if args.json:
        print(json.dumps(out))
        return 0
    if "two_peaks" in out:
        tp = out["two_peaks"]
        print("x-squared-two-peaks: runs ending on the right peak (x > 126)")
        print(f"{'setting':<12} {'right':>9} {'rate':>6}  95% CI (exact)   p(wrong = 50%)")
        for label, r in tp["rows"].items():
            print(f"{label:<12} {r['right']:>4}/{r['seeds']:<4} {r['rate']:>6.2f}  "
                  f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}]   {r['p_wrong_is_50pc']:.2g}")
        print(f"Fisher's exact test, mutation ends right more often: "
              f"p = {tp['fisher_p_mutation_greater']:.2g}\n")
    if "inbreeding" in out:
        ib = out["inbreeding"]
        print("Inbreeding from 200 and 86: chance of each final best x")
        print("exact chain (start, pairing, ties):")
        for label, d in ib["chains"].items():
            cells = "  ".join(f"{x}: {p:.4f}" for x, p in d.items() if p > 1e-9)
            print(f"  {label:<24} {cells}")
        print(f"measured, {ib['seeds']} seeds of x-squared-inbreeding:")
        for label, d in ib["measured"].items():
            cells = "  ".join(f"{x}: {c / ib['seeds']:.4f}" for x, c in d.items())
            print(f"  {label:<24} {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
