"""CGP vs hal-cgp: even-3 parity with the same CGP settings on both sides.

One row of 100 or 300 nodes, levels-back = all columns, the gates {AND, OR, NAND, NOR} on
0/1 values, a (1+4)-ES with neutral drift, per-gene mutation 0.02 or 0.05: four settings.
Both sides stop at the first perfect truth table or after ``--cap`` evaluations.

* hal-cgp 0.3.0 (the maintained pure-Python CGP library): its own ``Population``,
  ``ea.MuPlusLambda`` and ``evolve``, the gates as numpy-expression primitives, run by
  ``benchmarks/_halcgp_runner.py`` in a subprocess with the peer's own venv (hal-cgp pins
  numpy ~= 1.18), one subprocess per seed.
* evobots, one run at a time: the ``cgp-parity3`` preset with the setting's keys,
  ``Experiment.step`` in a loop (the real ``ES``, ``CGPSpace`` and ``Graphs`` kernel, the
  history row included, the run directory's I/O not), one seed after the other.
* evobots, lockstep: the same experiments, one per seed, each asked and told on its own,
  but all their children scored in ONE call of the environment (one ``Graphs`` batch) per
  generation (``step_together``, as ``evobots sweep`` steps a cell's seeds): the kernel is
  built to batch a population's graphs. Bare ask, evaluate, tell (no history row; hal-cgp
  keeps none either), and again with the history rows a sweep's runs log ("+ history
  rows"). Each seed's run is checked to equal its one-at-a-time run, evaluation for
  evaluation.

Both sides skip a child whose mutations were all silent (hal-cgp keeps its parent's fitness,
evobots compares expressed genes), so "evaluations" are real evaluations on both.
evaluations/s is all seeds' evaluations over all seeds' wall time, sampling included;
``ratio`` is evobots' over hal-cgp's. Evaluations to success are compared with a
Mann-Whitney U test, a run that never succeeded ranking behind every one that did; success
counts with Fisher's exact test. Seeds are interleaved (evobots, then hal-cgp, for seed 0,
then seed 1, ...), the lockstep batch runs first.

    python benchmarks/cgp_vs_halcgp.py             # the table (about 2 h: hal-cgp is slow)
    python benchmarks/cgp_vs_halcgp.py --json      # one JSON object on stdout
    python benchmarks/cgp_vs_halcgp.py --quick     # smoke run, under a minute
    python benchmarks/cgp_vs_halcgp.py --no-peer   # evobots' sides only, seconds

The peer venv:

    python3 -m venv .venv-peers/halcgp
    .venv-peers/halcgp/bin/pip install --no-deps hal-cgp==0.3.0 "numpy<1.24"
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from _timing import machine as shared_machine
from evobots.algorithms.selection import ranks
from evobots.config import BaseConfig, build_config
from evobots.runs import Experiment
from evobots.runs.experiment import build_environment, build_optimizer, step_together

ROOT = Path(__file__).resolve().parents[1]
RUNNER = Path(__file__).resolve().parent / "_halcgp_runner.py"
PEER_PYTHON = ROOT / ".venv-peers" / "halcgp" / "bin" / "python"
PEER_INSTALL = ('python3 -m venv .venv-peers/halcgp && .venv-peers/halcgp/bin/pip install '
                '--no-deps hal-cgp==0.3.0 "numpy<1.24"')
TARGET_RATIO = 100.0
BITS = 3
SEEDS, QUICK_SEEDS = 20, 2
CAP, QUICK_CAP = 50_000, 200
#: ES generations are capped by evaluations here, not by the preset's generation count.
NO_GENERATION_CAP = "es.generations=100000000"


@dataclass(frozen=True)
class Setting:
    columns: int
    mutation_rate: float

    @property
    def name(self) -> str:
        return f"1x{self.columns}@{self.mutation_rate}"

    def sets(self) -> list[str]:
        return [f"controller.columns={self.columns}", f"es.mutation_rate={self.mutation_rate}",
                NO_GENERATION_CAP]


SETTINGS = (Setting(100, 0.02), Setting(100, 0.05), Setting(300, 0.02), Setting(300, 0.05))


@dataclass
class Run:
    """One seed's run: whether it reached a perfect score, and what it took."""

    seed: int
    solved: bool
    evaluations: int
    generations: int
    wall_s: float
    cpu_s: float
    best: float
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class Side:
    runs: list[Run] = field(default_factory=list)
    #: Wall and CPU time of the lockstep batch (its runs share them); None: the runs' own.
    batch_s: tuple[float, float] | None = None

    def wall_s(self) -> float:
        return self.batch_s[0] if self.batch_s is not None else \
            sum(r.wall_s for r in self.runs)

    def cpu_s(self) -> float:
        return self.batch_s[1] if self.batch_s is not None else sum(r.cpu_s for r in self.runs)

    def evals_per_s(self) -> float:
        return sum(r.evaluations for r in self.runs) / self.wall_s()

    def evals_per_cpu_s(self) -> float:
        return sum(r.evaluations for r in self.runs) / self.cpu_s()

    def to_success(self) -> list[float]:
        """Evaluations to success per seed, a run that never succeeded as infinity."""
        return [float(r.evaluations) if r.solved else math.inf for r in self.runs]

    def summary(self) -> dict[str, Any]:
        e = self.to_success()
        q1, med, q3 = quartiles(e)
        return {"solved": sum(r.solved for r in self.runs), "seeds": len(self.runs),
                "median": med, "q1": q1, "q3": q3,
                "evals_per_s": self.evals_per_s(), "evals_per_cpu_s": self.evals_per_cpu_s(),
                "evaluations": sum(r.evaluations for r in self.runs), "wall_s": self.wall_s(),
                "cpu_s": self.cpu_s(), "to_success": [_finite(x) for x in e]}


def _finite(x: float) -> float | None:
    return None if math.isinf(x) or math.isnan(x) else x


def quartiles(values: Sequence[float]) -> tuple[float | None, float | None, float | None]:
    """First quartile, median and third quartile (numpy's linear interpolation) of values
    in which a run that never succeeded is infinity; a quantile that depends on one of
    those is None (more than the cap)."""
    if not values:
        return None, None, None
    v = np.asarray(values, dtype=np.float64)
    huge = np.finfo(np.float64).max / 4
    finite_max = float(v[np.isfinite(v)].max()) if np.isfinite(v).any() else 0.0
    qs = np.percentile(np.where(np.isinf(v), huge, v), [25, 50, 75])
    return tuple(float(q) if q <= finite_max else None for q in qs)  # type: ignore[return-value]


# ---------------------------------------------------------------------------- evobots
def evobots_config(seed: int, sets: Sequence[str], preset: str = "cgp-parity3") -> BaseConfig:
    config, _ = build_config(preset, list(sets), seed=seed)
    return config


def _result(exp: Experiment, wall: float, cpu: float) -> Run:
    opt = exp.optimizer
    target = exp.config.optimizer.target_fitness
    solved = target is not None and opt.best_fitness >= target
    return Run(exp.config.seed, bool(solved), opt.evaluations, opt.generation + 1, wall, cpu,
               float(opt.best_fitness))


def run_single(config: BaseConfig, cap: int) -> Run:
    """One seed: ``Experiment.step`` (ask, evaluate, tell, history row) until success or
    ``cap`` evaluations."""
    exp = Experiment.assemble(config)
    t0, c0 = time.perf_counter(), time.process_time()
    while not exp.done and exp.optimizer.evaluations < cap:
        exp.step()
    return _result(exp, time.perf_counter() - t0, time.process_time() - c0)


def run_lockstep(configs: Sequence[BaseConfig], cap: int, history: bool = False
                 ) -> tuple[list[Run], tuple[float, float]]:
    """One experiment per config (they differ in the seed only), each asked and told on its
    own, all their children scored in one call of the environment per generation
    (``step_together``, as a sweep's local executor steps a cell's seeds): ask, evaluate,
    tell, without the history row that ``Experiment.step`` adds unless ``history``.
    Returns the runs and the batch's wall and CPU time."""
    for c in configs[1:]:
        if c.model_dump(exclude={"seed"}) != configs[0].model_dump(exclude={"seed"}):
            raise ValueError("lockstep runs must differ in their seed only")
    # The environment is a pure function of the settings, so one serves every seed (and
    # its genome space remembers the active nodes of every seed's genomes).
    env = build_environment(configs[0])
    exps = [Experiment(c, env, build_optimizer(c, env)) for c in configs]
    t0, c0 = time.perf_counter(), time.process_time()
    live = exps
    while live := [e for e in live if not e.done and e.optimizer.evaluations < cap]:
        step_together(live, env.evaluate, history=history)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return [_result(e, wall, cpu) for e in exps], (wall, cpu)


def same_run(a: Run, b: Run) -> bool:
    return (a.seed, a.solved, a.evaluations, a.generations, a.best) == \
        (b.seed, b.solved, b.evaluations, b.generations, b.best)


# ---------------------------------------------------------------------------- hal-cgp
def run_peer(python: Path, setting: Setting, seed: int, cap: int) -> Run:
    args = {"bits": BITS, "columns": setting.columns, "mutation_rate": setting.mutation_rate,
            "seed": seed, "cap": cap}
    proc = subprocess.run([str(python), str(RUNNER), json.dumps(args)], capture_output=True,
                          text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"hal-cgp runner failed ({setting.name}, seed {seed}):\n"
                           f"{proc.stderr.strip()}")
    d = json.loads(proc.stdout.strip().splitlines()[-1])
    return Run(seed, bool(d["solved"]), int(d["evaluations"]), int(d["generations"]),
               float(d["wall_s"]), float(d["cpu_s"]), float(d["best"]),
               {k: d[k] for k in ("objective_s", "hal_cgp", "numpy")}
               | {"loadavg": os.getloadavg()[0]})


class PeerCache:
    """hal-cgp results kept in a JSON file (``--peer-json``), so a rerun of evobots' sides
    (or an interrupted run) need not repeat hours of hal-cgp."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.data: dict[str, dict[str, Any]] = {}
        if path is not None and path.exists():
            self.data = json.loads(path.read_text())

    @staticmethod
    def key(setting: Setting, seed: int, cap: int) -> str:
        return f"{setting.name} seed={seed} cap={cap}"

    def get(self, setting: Setting, seed: int, cap: int) -> Run | None:
        d = self.data.get(self.key(setting, seed, cap))
        return None if d is None else Run(**d)

    def put(self, setting: Setting, seed: int, cap: int, run: Run) -> None:
        self.data[self.key(setting, seed, cap)] = asdict(run)
        if self.path is not None:
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps(self.data, indent=1))
            os.replace(tmp, self.path)


# ---------------------------------------------------------------------------- statistics
def mann_whitney_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Two-sided p-value of the Mann-Whitney U test (normal approximation with continuity
    and tie corrections); infinities (runs that never succeeded) tie with each other."""
    n1, n2 = len(x), len(y)
    both = np.asarray([*x, *y], dtype=np.float64)
    both[np.isinf(both)] = np.finfo(np.float64).max  # ranks() averages equal values
    r = ranks(both)
    u = float(r[:n1].sum()) - n1 * (n1 + 1) / 2
    n = n1 + n2
    _, counts = np.unique(both, return_counts=True)
    ties = float((counts**3 - counts).sum())
    var = n1 * n2 / 12 * ((n + 1) - ties / (n * (n - 1)))
    if var <= 0:
        return 1.0
    z = (abs(u - n1 * n2 / 2) - 0.5) / math.sqrt(var)
    return min(1.0, math.erfc(max(z, 0.0) / math.sqrt(2)))


def fisher_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided p-value of Fisher's exact test on success counts k1/n1 vs k2/n2."""
    k, n = k1 + k2, n1 + n2

    def pmf(a: int) -> float:
        return math.comb(n1, a) * math.comb(n2, k - a) / math.comb(n, k)

    lo, hi = max(0, k - n2), min(k, n1)
    p0 = pmf(k1)
    return min(1.0, sum(p for a in range(lo, hi + 1) if (p := pmf(a)) <= p0 * (1 + 1e-9)))


def compare(evo: Side, peer: Side) -> dict[str, Any]:
    p = mann_whitney_p(evo.to_success(), peer.to_success())
    a, b = evo.summary(), peer.summary()
    if p >= 0.05:
        verdict = "no significant difference"
    else:
        mine = np.median(evo.to_success())
        theirs = np.median(peer.to_success())
        verdict = "evobots needs fewer" if mine < theirs else "hal-cgp needs fewer"
    return {"mann_whitney_p": p, "verdict": verdict,
            "fisher_p": fisher_p(a["solved"], a["seeds"], b["solved"], b["seeds"])}


# ---------------------------------------------------------------------------- driver
def machine(peer: dict[str, Any] | None = None) -> dict[str, Any]:
    out = shared_machine()
    if peer:
        out |= {"hal_cgp": peer.get("hal_cgp"), "peer_numpy": peer.get("numpy")}
    return out


def run_setting(setting: Setting, seeds: int, cap: int, peer_python: Path | None,
                cache: PeerCache, log: Any) -> dict[str, Any]:
    configs = [evobots_config(s, setting.sets()) for s in range(seeds)]
    lock_runs, lock_s = run_lockstep(configs, cap)
    rows_runs, rows_s = run_lockstep(configs, cap, history=True)
    sides = {"evobots_lockstep": Side(lock_runs, lock_s),
             "evobots_lockstep_rows": Side(rows_runs, rows_s), "evobots": Side()}
    if peer_python is not None:
        sides["hal_cgp"] = Side()
    log(f"  {setting.name}: lockstep, {seeds} seeds, {lock_s[0]:.2f} s")
    for seed, config in enumerate(configs):
        one = run_single(config, cap)
        if not same_run(one, lock_runs[seed]) or not same_run(one, rows_runs[seed]):
            raise RuntimeError(f"{setting.name} seed {seed}: lockstep and one-at-a-time "
                               f"runs disagree: {lock_runs[seed]} vs {one}")
        sides["evobots"].runs.append(one)
        msg = f"  {setting.name} seed {seed}: evobots {one.evaluations} evaluations " \
            f"({'solved' if one.solved else 'not solved'}, {one.wall_s:.2f} s)"
        if peer_python is not None:
            peer = cache.get(setting, seed, cap)
            if peer is None:
                peer = run_peer(peer_python, setting, seed, cap)
                cache.put(setting, seed, cap, peer)
            sides["hal_cgp"].runs.append(peer)
            msg += f", hal-cgp {peer.evaluations} ({'solved' if peer.solved else 'not solved'}" \
                f", {peer.wall_s:.1f} s)"
        log(msg)
    out: dict[str, Any] = {"columns": setting.columns, "mutation_rate": setting.mutation_rate,
                           "seeds": seeds, "cap": cap,
                           "sides": {k: s.summary() for k, s in sides.items()}}
    if "hal_cgp" in sides:
        peer = sides["hal_cgp"]
        out["ratio"] = {k: sides[k].evals_per_s() / peer.evals_per_s()
                        for k in EVOBOTS_SIDES}
        out["cpu_ratio"] = {k: sides[k].evals_per_cpu_s() / peer.evals_per_cpu_s()
                            for k in EVOBOTS_SIDES}
        out["quality"] = compare(sides["evobots"], sides["hal_cgp"])
        out["peer_objective_share"] = sum(r.extra.get("objective_s", 0.0)
                                          for r in sides["hal_cgp"].runs) / \
            sides["hal_cgp"].wall_s()
        out["peer"] = sides["hal_cgp"].runs[0].extra
    return out


LABELS = {"hal_cgp": "hal-cgp", "evobots_lockstep": "evobots lockstep",
          "evobots_lockstep_rows": "  + history rows", "evobots": "evobots one at a time"}
#: evobots' sides: lockstep (like for like: neither side keeps a history), lockstep with
#: the history rows a sweep's runs log, one run at a time (with its history rows).
EVOBOTS_SIDES = ("evobots_lockstep", "evobots_lockstep_rows", "evobots")


def _evals(x: float | None, cap: int) -> str:
    return f">{cap:,}" if x is None else f"{x:,.0f}"


def print_table(results: dict[str, dict[str, Any]], info: dict[str, Any]) -> None:
    m = info["machine"]
    peer = f"hal-cgp {m['hal_cgp']} on numpy {m['peer_numpy']}" if m.get("hal_cgp") else \
        "no peer"
    print(f"even-{BITS} parity, evobots vs hal-cgp ({m['cpu']}, {m['nproc']} cores, load "
          f"{info['loadavg_start'][0]} at the start, {m['loadavg'][0]} at the end; python "
          f"{m['python']}, numpy {m['numpy']}; {peer})")
    print("1 row, levels-back = all, {AND, OR, NAND, NOR}, (1+4)-ES with neutral drift, "
          f"per-gene mutation; seeds {info['seeds']}, cap {info['cap']:,} evaluations")
    print(f"\n{'setting':<11} {'side':<22} {'solved':>7} {'median evals':>13} "
          f"{'IQR':>13} {'evals/s':>8} {'ratio':>6} {'evals/CPU-s':>11} {'ratio':>6}")
    for name, r in results.items():
        for key in ("hal_cgp", "evobots", "evobots_lockstep", "evobots_lockstep_rows"):
            if key not in r["sides"]:
                continue
            s = r["sides"][key]
            ratio = r.get("ratio", {}).get(key)
            cpu_ratio = r.get("cpu_ratio", {}).get(key)
            iqr = f"{_evals(s['q1'], r['cap'])}-{_evals(s['q3'], r['cap'])}"
            print(f"{name:<11} {LABELS[key]:<22} {s['solved']:>3}/{s['seeds']:<3} "
                  f"{_evals(s['median'], r['cap']):>13} {iqr:>13} {s['evals_per_s']:>8,.0f} "
                  f"{'' if ratio is None else f'{ratio:.0f}x':>6} "
                  f"{s['evals_per_cpu_s']:>11,.0f} "
                  f"{'' if cpu_ratio is None else f'{cpu_ratio:.0f}x':>6}")
        if "quality" in r:
            q = r["quality"]
            print(f"{'':<11} evaluations to success: Mann-Whitney p = "
                  f"{q['mann_whitney_p']:.2f} ({q['verdict']}); success counts: Fisher p = "
                  f"{q['fisher_p']:.2f}; hal-cgp spends {100 * r['peer_objective_share']:.0f} "
                  "% of its time in the objective")
    if any("ratio" in r for r in results.values()):
        worst = min(r["ratio"]["evobots_lockstep"] for r in results.values())
        print(f"\ntarget: lockstep >= {TARGET_RATIO:.0f}x hal-cgp's evaluations/s: "
              f"{'met' if worst >= TARGET_RATIO else 'NOT met'} (lowest {worst:.0f}x)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print only one JSON object on stdout")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke run: {QUICK_SEEDS} seeds, cap {QUICK_CAP} evaluations")
    p.add_argument("--seeds", type=int, help=f"seeds per setting (default {SEEDS})")
    p.add_argument("--cap", type=int, help=f"evaluations per run at most (default {CAP:,})")
    p.add_argument("--settings", help="comma-separated subset, e.g. 1x100@0.05 (default all: "
                   + ", ".join(s.name for s in SETTINGS) + ")")
    p.add_argument("--no-peer", action="store_true", help="evobots' two sides only")
    p.add_argument("--peer-python", type=Path, default=PEER_PYTHON,
                   help="the peer venv's interpreter (default .venv-peers/halcgp/bin/python)")
    p.add_argument("--peer-json", type=Path,
                   help="keep hal-cgp's results in this file and reuse those it holds")
    args = p.parse_args(argv)
    seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    cap = args.cap or (QUICK_CAP if args.quick else CAP)
    if seeds < 1 or cap < 1:
        p.error("--seeds and --cap must be >= 1")
    chosen = list(SETTINGS)
    if args.settings:
        names = {s.name: s for s in SETTINGS}
        unknown = [n for n in args.settings.split(",") if n not in names]
        if unknown:
            p.error(f"unknown setting {unknown[0]!r}; one of {', '.join(names)}")
        chosen = [names[n] for n in args.settings.split(",")]
    peer_python = None if args.no_peer else args.peer_python
    if peer_python is not None and not peer_python.exists():
        print(f"cgp_vs_halcgp: no hal-cgp venv at {peer_python}; make it with\n  "
              f"{PEER_INSTALL}\n(or run with --no-peer)", file=sys.stderr)
        return 2

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    load = [round(x, 2) for x in os.getloadavg()]
    cache = PeerCache(args.peer_json)
    results = {s.name: run_setting(s, seeds, cap, peer_python, cache, log) for s in chosen}
    peer = next((r["peer"] for r in results.values() if "peer" in r), None)
    info = {"machine": machine(peer), "loadavg_start": load, "seeds": seeds, "cap": cap,
            "command": " ".join(["python", "benchmarks/cgp_vs_halcgp.py", *sys.argv[1:]]),
            "wall_s": round(time.perf_counter() - t0, 1), "target_ratio": TARGET_RATIO}
    if args.json:
        print(json.dumps({"settings": results, **info}))
    else:
        print_table(results, info)
        print(f"\n({info['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
