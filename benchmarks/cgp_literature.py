"""CGP presets against the literature: evaluations to success over many seeds.

Each of the presets cgp-parity3, cgp-parity4, cgp-parity5, cgp-koza1, cgp-koza2 and
cgp-koza3 runs with ``--seeds`` seeds (default 50) until success (fitness 1.0: every parity
row right, or every regression point a hit) or ``--cap`` evaluations (default 200,000).
Two more rows repeat even-3 parity in the setups of Goldman & Punch's published runs (see
docs/benchmarks.md): 10,000 nodes with per-gene mutation 0.02, and 500 nodes with
single-active mutation.

Every seed is the real experiment (``Experiment`` with its ``ES``, ``CGPSpace`` and
``Graphs``); the seeds of one row run in lockstep, all their children scored in one call
of the environment per generation (``run_lockstep`` in benchmarks/cgp_vs_halcgp.py), which
gives each seed exactly the run it has alone. Evaluations count real evaluations only (a
child whose expressed genes equal its parent's is not evaluated).

Printed per row: success rate, the median and interquartile range of evaluations to success
over all seeds (a seed that never succeeded counts as infinitely many, shown as ">cap"), the
same over the successful seeds only, and the wall time.

    python benchmarks/cgp_literature.py            # the table (tens of minutes)
    python benchmarks/cgp_literature.py --json     # one JSON object on stdout
    python benchmarks/cgp_literature.py --quick    # smoke run, seconds
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from typing import Any

from cgp_vs_halcgp import NO_GENERATION_CAP, evobots_config, machine, quartiles, run_lockstep

SEEDS, QUICK_SEEDS = 50, 3
CAP, QUICK_CAP = 200_000, 2_000


@dataclass(frozen=True)
class Row:
    name: str
    preset: str
    sets: tuple[str, ...] = ()


ROWS = (
    Row("parity3", "cgp-parity3"),
    Row("parity4", "cgp-parity4"),
    Row("parity5", "cgp-parity5"),
    Row("koza1", "cgp-koza1"),
    Row("koza2", "cgp-koza2"),
    Row("koza3", "cgp-koza3"),
    # Goldman & Punch's tuned even-3 parity setups (their rdata.csv, "normal" ordering).
    Row("parity3-10k@0.02", "cgp-parity3", ("controller.columns=10000", "es.mutation_rate=0.02")),
    Row("parity3-500-single", "cgp-parity3", ("controller.columns=500",
                                              "es.mutation='single-active'")),
)


def setup(config: Any) -> str:
    """The row's CGP setup in words, from its validated config."""
    c, s = config.controller, config.optimizer
    functions = c.functions if isinstance(c.functions, str) else "+".join(c.functions)
    mutation = f"per-gene {s.mutation_rate}" if s.mutation == "probabilistic" else s.mutation
    return f"{c.rows}x{c.columns}, {functions}, (1+{s.population})-ES, {mutation}"


def run_row(row: Row, seeds: int, cap: int) -> dict[str, Any]:
    configs = [evobots_config(s, [*row.sets, NO_GENERATION_CAP], row.preset)
               for s in range(seeds)]
    runs, (wall, cpu) = run_lockstep(configs, cap)
    to_success = [float(r.evaluations) if r.solved else math.inf for r in runs]
    solved = [float(r.evaluations) for r in runs if r.solved]
    q1, med, q3 = quartiles(to_success)
    s1, smed, s3 = quartiles(solved)
    return {"preset": row.preset, "sets": list(row.sets), "setup": setup(configs[0]),
            "seeds": seeds, "cap": cap, "solved": len(solved),
            "success_rate": len(solved) / seeds,
            "median": med, "q1": q1, "q3": q3,
            "solved_median": smed, "solved_q1": s1, "solved_q3": s3,
            "evaluations": [r.evaluations for r in runs],
            "solved_runs": [r.solved for r in runs],
            "total_evaluations": sum(r.evaluations for r in runs),
            "wall_s": wall, "cpu_s": cpu}


def _n(x: float | None, cap: int) -> str:
    return f">{cap:,}" if x is None else f"{x:,.0f}"


def print_table(results: dict[str, dict[str, Any]], info: dict[str, Any]) -> None:
    m = info["machine"]
    print(f"CGP presets, evaluations to success ({m['cpu']}, {m['nproc']} cores, load "
          f"{m['loadavg'][0]} at the end; python {m['python']}, numpy {m['numpy']})")
    print(f"seeds {info['seeds']}, cap {info['cap']:,} evaluations per run\n")
    print(f"{'row':<19} {'setup':<48} {'solved':>7} {'median':>9} {'IQR':>19} "
          f"{'solved: median':>15} {'IQR':>15} {'wall s':>7}")
    for name, r in results.items():
        cap = r["cap"]
        iqr = f"{_n(r['q1'], cap)}-{_n(r['q3'], cap)}"
        siqr = "-" if r["solved_q1"] is None else \
            f"{_n(r['solved_q1'], cap)}-{_n(r['solved_q3'], cap)}"
        smed = "-" if r["solved_median"] is None else _n(r["solved_median"], cap)
        print(f"{name:<19} {r['setup']:<48} {r['solved']:>3}/{r['seeds']:<3} "
              f"{_n(r['median'], cap):>9} {iqr:>19} {smed:>15} {siqr:>15} {r['wall_s']:>7.1f}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print only one JSON object on stdout")
    p.add_argument("--quick", action="store_true",
                   help=f"smoke run: {QUICK_SEEDS} seeds, cap {QUICK_CAP:,} evaluations")
    p.add_argument("--seeds", type=int, help=f"seeds per row (default {SEEDS})")
    p.add_argument("--cap", type=int, help=f"evaluations per run at most (default {CAP:,})")
    p.add_argument("--rows", help="comma-separated subset (default all: "
                   + ", ".join(r.name for r in ROWS) + ")")
    args = p.parse_args(argv)
    seeds = args.seeds or (QUICK_SEEDS if args.quick else SEEDS)
    cap = args.cap or (QUICK_CAP if args.quick else CAP)
    if seeds < 1 or cap < 1:
        p.error("--seeds and --cap must be >= 1")
    rows = list(ROWS)
    if args.rows:
        names = {r.name: r for r in ROWS}
        unknown = [n for n in args.rows.split(",") if n not in names]
        if unknown:
            p.error(f"unknown row {unknown[0]!r}; one of {', '.join(names)}")
        rows = [names[n] for n in args.rows.split(",")]
    t0 = time.perf_counter()
    results = {}
    for row in rows:
        results[row.name] = r = run_row(row, seeds, cap)
        print(f"  {row.name}: {r['solved']}/{seeds} solved, {r['wall_s']:.1f} s",
              file=sys.stderr, flush=True)
    info = {"machine": machine(), "seeds": seeds, "cap": cap,
            "command": " ".join(["python", "benchmarks/cgp_literature.py", *sys.argv[1:]]),
            "wall_s": round(time.perf_counter() - t0, 1)}
    if args.json:
        print(json.dumps({"rows": results, **info}))
    else:
        print_table(results, info)
        print(f"\n({info['wall_s']} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
