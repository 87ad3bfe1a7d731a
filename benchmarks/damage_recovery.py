"""Damage recovery: Intelligent Trial and Error against three other answers to a damage.

For each of ``--maps`` maps (``quadruped-map-elites`` runs, seeds 0, 1, ...) and each damage
kind, four answers on the damaged robot:

- (a) ``intact``: the undamaged map's champion, tried as it is;
- (b) ``ite``: Intelligent Trial and Error over the map (``evobots adapt``, at most
  ``--trials`` trials);
- (c) ``random``: the best of as many random elites of the map as (b) tried;
- (d) ``reevolve``: CMA-ES from scratch on the damaged robot (the ``quadruped-sine``
  preset's sine gait, ``[damage]`` set) with 100 times (b)'s evaluations.

Goals: (b) stops in a median of at most 10 trials, reaches at least 80% of (d)'s speed, and
beats (a) and (c) on every damage kind (two-sided Mann-Whitney over the maps, Holm-corrected
over all the tests, from evobots.report.stats). The table gives the medians over the maps
with bootstrap 95% intervals, the trials, and the wall time of each answer.

    python benchmarks/damage_recovery.py                       # 5 maps x 6 damages
    python benchmarks/damage_recovery.py --generations 100     # smaller maps (10,000 each)
    python benchmarks/damage_recovery.py --quick               # tiny maps, for a smoke test
    python benchmarks/damage_recovery.py --work runs/dr --json out.json
    python benchmarks/damage_recovery.py --work runs/dr --alpha 0.7   # a variant, same maps

Maps are kept in ``--work`` (default ``runs/damage-recovery``) and reused by a rerun.
docs/qd.md has the results.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

DAMAGES = ("locked:FL_knee", "weak:FL_hip=0.3", "short:FL", "missing:FL", "spine-locked",
           "friction=0.3")
ANSWERS = ("intact", "ite", "random", "reevolve")
#: Re-evolution gets this many times the evaluations trial and error used.
REEVOLVE_FACTOR = 100


def make_map(seed: int, work: Path, quick: bool, workers: int,
             generations: int | None = None) -> Path:
    """A finished map of ``seed`` in ``work`` (made, resumed or reused); ``generations``:
    the preset's 100 genomes a generation for that many (default the preset's 200)."""
    import evobots

    out = work / f"map-{seed:02d}"
    if (out / "best.json").exists():
        return out
    if (out / "checkpoint").exists():
        evobots.open_run(out).resume(workers=workers)
        return out
    overrides: dict[str, Any] = {"run.video": False, "run.gallery": 0}
    if generations:
        overrides["optimizer.generations"] = generations
    evobots.run("quadruped-map-elites", seed=seed, out=out, workers=workers, quick=quick,
                force=True, overrides=overrides)
    return out


def variant(alpha: float, length_scale: float) -> str:
    """The folder-name tag of trial and error's settings: none for the paper's."""
    return "" if (alpha, length_scale) == (0.9, 0.4) else f"-a{alpha:g}-l{length_scale:g}"


def answers(run_dir: Path, damage: str, seed: int, trials: int, work: Path,
            quick: bool, alpha: float = 0.9, length_scale: float = 0.4) -> dict[str, Any]:
    """The four answers to ``damage`` on the map in ``run_dir``: fitness, evaluations and
    wall time of each; trial and error stops at ``alpha`` with its kernel's
    ``length_scale``."""
    import evobots
    from evobots.algorithms.trial_and_error import TrialSettings
    from evobots.runs import RunLoop
    from evobots.runs.adapt import adapt, damaged_environment
    from evobots.runs.elites import elite_at

    out: dict[str, Any] = {"map": run_dir.name, "seed": seed, "damage": damage,
                           "alpha": alpha, "length_scale": length_scale}
    t0 = time.perf_counter()
    slug = damage.replace(":", "-").replace("=", "-").replace(",", "+")
    rec = adapt(run_dir, damage, trials=trials,
                out=work / f"adapt-{run_dir.name}-{slug}{variant(alpha, length_scale)}",
                settings=TrialSettings(alpha=alpha, length_scale=length_scale), video=False)
    k = len(rec.trials)
    out["ite"] = {"fitness": rec.best["measured"], "evaluations": k,
                  "stop": rec.stop_reason, "wall_s": round(time.perf_counter() - t0, 3)}
    out["intact"] = {"fitness": rec.baseline["fitness_damaged"], "evaluations": 1,
                     "fitness_whole": rec.baseline["fitness_intact"]}

    t0 = time.perf_counter()
    runner = RunLoop.open(run_dir)
    arrays = runner.store.read_archive()
    env = damaged_environment(runner, damage)
    rng = np.random.default_rng([seed, 0xDA, len(damage)])
    rows = rng.choice(len(arrays["fitness"]), size=min(k, len(arrays["fitness"])),
                      replace=False)
    picks = [elite_at(arrays, int(r), runner.config.seed, runner.optimizer.space) for r in rows]
    res = env.evaluate(np.stack([c.genome for c in picks]), np.stack([c.key for c in picks]))
    env.close()
    runner.environment.close()
    out["random"] = {"fitness": float(np.max(res.fitness)), "evaluations": len(picks),
                     "wall_s": round(time.perf_counter() - t0, 3)}

    t0 = time.perf_counter()
    budget = REEVOLVE_FACTOR * k
    population = 16
    overrides: dict[str, Any] = {"damage.spec": damage, "optimizer.population": population,
                                 "optimizer.generations": max(1, math.ceil(budget / population))}
    if quick:
        overrides["physics.seconds"] = 1.0
    exp = evobots.make("quadruped-sine", seed=seed, overrides=overrides)
    exp.evolve()
    out["reevolve"] = {"fitness": float(exp.best.fitness), "evaluations":
                       exp.optimizer.evaluations, "wall_s": round(time.perf_counter() - t0, 3)}
    exp.environment.close()
    return out


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    from evobots.report.stats import bootstrap_ci, mann_whitney_holm

    kinds = sorted({r["damage"] for r in rows}, key=DAMAGES.index)
    samples: dict[str, np.ndarray] = {}
    for kind in kinds:
        for a in ANSWERS:
            samples[f"{kind}|{a}"] = np.array([r[a]["fitness"] for r in rows
                                               if r["damage"] == kind])
    pairs = [(f"{kind}|ite", f"{kind}|{other}") for kind in kinds
             for other in ("intact", "random")]
    tests = {(c.a, c.b): c for c in mann_whitney_holm(samples, pairs)}
    table = []
    for kind in kinds:
        mine = [r for r in rows if r["damage"] == kind]
        entry: dict[str, Any] = {"damage": kind, "maps": len(mine)}
        for a in ANSWERS:
            x = samples[f"{kind}|{a}"]
            lo, hi = bootstrap_ci(x) if len(x) > 1 else (math.nan, math.nan)
            entry[a] = {"median": float(np.median(x)), "ci": [float(lo), float(hi)]}
        entry["trials"] = float(np.median([r["ite"]["evaluations"] for r in mine]))
        entry["ite_over_reevolve"] = float(np.median(
            [r["ite"]["fitness"] / r["reevolve"]["fitness"] if r["reevolve"]["fitness"] > 0
             else math.nan for r in mine]))
        for other in ("intact", "random"):
            c = tests[(f"{kind}|ite", f"{kind}|{other}")]
            entry[f"vs_{other}"] = {"a12": c.a12, "p_holm": c.p_holm}
        entry["wall_s"] = {a: float(np.median([r[a].get("wall_s", math.nan) for r in mine]))
                           for a in ("ite", "random", "reevolve")}
        table.append(entry)
    trials = [r["ite"]["evaluations"] for r in rows]
    ratio = [e["ite_over_reevolve"] for e in table]
    goals = {
        "median_trials_le_10": bool(np.median(trials) <= 10),
        "ite_ge_80pct_of_reevolve": bool(np.nanmin(ratio) >= 0.8) if ratio else False,
        "ite_beats_intact_and_random_everywhere": all(
            e[f"vs_{o}"]["a12"] > 0.5 and e[f"vs_{o}"]["p_holm"] < 0.05
            for e in table for o in ("intact", "random")),
    }
    return {"table": table, "median_trials": float(np.median(trials)), "goals": goals}


def markdown(summary: dict[str, Any]) -> str:
    def cell(e: dict[str, Any], a: str) -> str:
        lo, hi = e[a]["ci"]
        ci = f" ({lo:.3g}..{hi:.3g})" if np.isfinite(lo) else ""
        return f"{e[a]['median']:.3g}{ci}"

    lines = ["| damage | maps | (a) intact | (b) trial and error | trials | (c) random | "
             "(d) re-evolved | (b)/(d) | (b) vs (a): A12, p | (b) vs (c): A12, p | "
             "wall (b), (d) s |", "|" + "---|" * 11]
    for e in summary["table"]:
        va, vc = e["vs_intact"], e["vs_random"]
        lines.append(
            f"| {e['damage']} | {e['maps']} | {cell(e, 'intact')} | {cell(e, 'ite')} | "
            f"{e['trials']:g} | {cell(e, 'random')} | {cell(e, 'reevolve')} | "
            f"{e['ite_over_reevolve']:.2f} | {va['a12']:.2f}, {va['p_holm']:.2g} | "
            f"{vc['a12']:.2f}, {vc['p_holm']:.2g} | {e['wall_s']['ite']:.1f}, "
            f"{e['wall_s']['reevolve']:.1f} |")
    g = summary["goals"]
    lines += ["", f"median trials {summary['median_trials']:g} (goal <= 10: "
              f"{'met' if g['median_trials_le_10'] else 'NOT met'}); (b) >= 80% of (d) on "
              f"every kind: {'met' if g['ite_ge_80pct_of_reevolve'] else 'NOT met'}; (b) "
              f"beats (a) and (c) on every kind: "
              f"{'met' if g['ite_beats_intact_and_random_everywhere'] else 'NOT met'}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--maps", type=int, default=5, help="maps (seeds 0..N-1), default 5")
    ap.add_argument("--damages", nargs="+", default=list(DAMAGES))
    ap.add_argument("--trials", type=int, default=20, help="trial and error's limit")
    ap.add_argument("--alpha", type=float, default=0.9,
                    help="trial and error stops at this fraction of the best upper bound "
                    "(default 0.9, the paper's)")
    ap.add_argument("--length-scale", type=float, default=0.4,
                    help="the kernel's length scale (default 0.4, the paper's)")
    ap.add_argument("--workers", type=int, default=2, help="workers making each map")
    ap.add_argument("--generations", type=int, help="each map's generations of 100 genomes "
                    "(default the preset's 200)")
    ap.add_argument("--work", type=Path, default=Path("runs/damage-recovery"))
    ap.add_argument("--quick", action="store_true", help="tiny maps and short walks")
    ap.add_argument("--json", type=Path, help="write the rows and the summary here")
    args = ap.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    cache = args.work / "rows.jsonl"
    done = {}
    if cache.exists():
        for line in cache.read_text().splitlines():
            r = json.loads(line)
            done[(r["seed"], r["damage"], r.get("alpha", 0.9),
                  r.get("length_scale", 0.4))] = r
    for seed in range(args.maps):
        run_dir = make_map(seed, args.work, args.quick, args.workers, args.generations)
        for damage in args.damages:
            r = done.get((seed, damage, args.alpha, args.length_scale))
            if r is None:
                r = answers(run_dir, damage, seed, args.trials, args.work, args.quick,
                            args.alpha, args.length_scale)
                with cache.open("a") as f:
                    f.write(json.dumps(r) + "\n")
            rows.append(r)
            print(f"map {seed} {damage}: intact {r['intact']['fitness']:.3g}, trial and error "
                  f"{r['ite']['fitness']:.3g} in {r['ite']['evaluations']} trials, random "
                  f"{r['random']['fitness']:.3g}, re-evolved {r['reevolve']['fitness']:.3g}",
                  file=sys.stderr, flush=True)
    summary = summarise(rows)
    summary["settings"] = {"alpha": args.alpha, "length_scale": args.length_scale,
                           "trials": args.trials}
    summary["machine"] = {"cpus": __import__("os").cpu_count(), "python":
                          platform.python_version(), "wall_s": round(time.perf_counter() - t0, 1)}
    print(markdown(summary))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, **summary}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
