"""Core commands: run, resume, presets, show, table, plot, export."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import UserError
from ..files import picture_file
from .argtypes import whole

if TYPE_CHECKING:  # each command imports the runs layer when it runs, as the others do
    from ..runs import RunStore


def register(sub: Any) -> None:
    p = sub.add_parser("run", help="evolve: a preset name or a config .toml")
    p.add_argument("spec", metavar="PRESET|CONFIG.toml")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set optimizer.population=50 (repeatable)")
    p.add_argument("--seed", type=int, help="run seed (overrides the config's)")
    p.add_argument("--quick", action="store_true",
                   help="apply the config's [quick] table: a small run for tests and first "
                        "tries (--set still wins)")
    p.add_argument("--workers", type=whole(1), help="evaluation processes (default 1)")
    p.add_argument("--executor", metavar="NAME",
                   help="where evaluation runs: auto, serial, pool, ray (sets evaluator.kind; "
                        "ray: on a Ray cluster, see docs/cluster.md)")
    p.add_argument("--address", metavar="HOST:PORT",
                   help="the Ray cluster's head for --executor ray (sets evaluator.address; "
                        "default: EVOBOTS_RAY_ADDRESS, else a local Ray)")
    p.add_argument("--out", help="run directory (default runs/<preset>-<time>)")
    p.add_argument("--force", action="store_true",
                   help="start an existing run in --out over (removes its outputs, "
                        "keeps other files)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--trust", action="store_true",
                   help="run a config holding code by value (function.pickle); loading it "
                        "runs that code, so only for a config whose author you trust")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("resume", help="continue a killed or stopped run exactly")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--workers", type=whole(1))
    p.add_argument("--executor", metavar="NAME",
                   help="where evaluation runs this time: auto, serial, pool, ray (default: "
                        "the run's evaluator.kind; the results are the same)")
    p.add_argument("--address", metavar="HOST:PORT",
                   help="the Ray cluster's head for --executor ray")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--trust", action="store_true",
                   help="also a run holding code by value (function.pickle) or a pickled "
                        "checkpoint from an earlier evobots; reading either runs code, so "
                        "only for a run whose author you trust")
    p.set_defaults(func=cmd_resume)

    p = sub.add_parser("presets", help="list the presets")
    p.set_defaults(func=cmd_presets)

    p = sub.add_parser("show", help="summary of a run: best, generations, evaluations, time")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("table", help="one row per run: max fitness and the champion's labels "
                       "(the thesis's Note column)")
    p.add_argument("run_dirs", type=Path, nargs="+", metavar="RUN_DIR",
                   help="run directories, or folders of runs")
    p.add_argument("--format", dest="fmt", choices=("text", "markdown", "csv"), default="text")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("plot", help="(re)draw fitness.png of a run")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--out", type=Path, help="image file (default RUN_DIR/fitness.png)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("export", help="write a run's champion in an external format")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--format", required=True, dest="fmt")
    p.add_argument("--out", type=Path)
    p.set_defaults(func=cmd_export)


# ------------------------------------------------------------------------- run / resume
def cmd_run(args: argparse.Namespace) -> int:
    from ..config import build_config
    from ..runs import RunLoop, default_run_dir

    if args.out is not None and not args.out.strip():
        raise UserError(f"--out {args.out!r}: give a folder name")
    config, name = build_config(args.spec, args.sets, args.seed, args.workers,
                                overrides=_executor_overrides(args), overrides_from="--executor",
                                quick=args.quick)
    if args.address and config.evaluator.kind != "ray":
        raise UserError(f"--address {args.address}: only for --executor ray")
    if config.evaluator.kind == "ray":
        from ..evaluation.ray import connect

        connect(config.evaluator.address)  # an unreachable cluster is one line before any file
    out = (Path(args.out) if args.out is not None
           else default_run_dir(f"{name}-quick" if args.quick else name))
    runner = RunLoop.create(config, out, preset=name, force=args.force, trust=args.trust,
                           hint=f"`evobots run {args.spec} --trust`")
    args.active_run = out
    return _execute(runner, args.quiet)


def _executor_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """``--executor`` and ``--address`` as the [evaluator] keys they set."""
    from ..registry import EVALUATORS

    out: dict[str, Any] = {}
    if args.executor is not None:
        allowed = ["auto", *EVALUATORS.names()]
        if args.executor not in allowed:
            raise UserError(f"--executor {args.executor}: must be one of {', '.join(allowed)}")
        out["evaluator.kind"] = args.executor
    if args.address:
        out["evaluator.address"] = args.address
    return out


def cmd_resume(args: argparse.Namespace) -> int:
    from ..runs import RunLoop

    evaluator = {k.removeprefix("evaluator."): v for k, v in _executor_overrides(args).items()}
    if args.address and evaluator.get("kind", "ray") != "ray":
        raise UserError(f"--address {args.address}: only for --executor ray")
    runner = RunLoop.open(args.run_dir, workers=args.workers, resume=True, evaluator=evaluator,
                         trust=args.trust)
    if args.address and runner.config.evaluator.kind != "ray":
        raise UserError(f"--address {args.address}: only for --executor ray (the run's "
                        f"evaluator.kind is {runner.config.evaluator.kind!r})")
    if runner.config.evaluator.kind == "ray" and not runner.optimizer.done:
        from ..evaluation.ray import connect

        connect(runner.config.evaluator.address)  # an unreachable cluster is one line, first
    args.active_run = args.run_dir
    if runner.optimizer.done:
        if runner.store.best.exists():
            print(f"{args.run_dir}: the run had already finished; rewriting its outputs")
        else:
            print(f"{args.run_dir}: the evolution had already finished; writing its outputs")
    return _execute(runner, args.quiet)


def _execute(runner: Any, quiet: bool) -> int:
    total = runner.config.optimizer.generations
    if quiet:
        result = runner.run()
    elif sys.stderr.isatty() or _force_progress():
        result = _run_with_bar(runner, total)
    else:
        result = runner.run(_plain_progress(runner, total), quiet=False)
    print(f"run: {result.run_dir}")
    print(f"best fitness {_num(result.best_fitness)} after {result.generations} generations, "
          f"{result.evaluations} evaluations ({result.stop_reason})")
    print("outputs:")
    for path in result.outputs:
        print(f"  {path}")
    print(f"  {runner.store.history}")
    print(f"  {runner.store.config}")
    return 0


def _force_progress() -> bool:
    import os

    return os.environ.get("EVOBOTS_PROGRESS") == "1"


class _Speed:
    """Evaluations per second and the time left, counted from this process's start (a
    resumed run's earlier generations are not part of its speed)."""

    def __init__(self, runner: Any, total: int) -> None:
        self.t0 = time.perf_counter()
        self.gen0 = runner.optimizer.generation + 1
        self.evals0 = runner.optimizer.evaluations
        self.total = total

    def __call__(self, row: dict[str, Any]) -> tuple[float, float]:
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        done = int(row["generation"]) + 1 - self.gen0
        eta = elapsed / max(done, 1) * (self.total - int(row["generation"]) - 1)
        return (row["evaluations"] - self.evals0) / elapsed, eta


def _plain_progress(runner: Any, total: int) -> Any:
    """Without a terminal, one short line every ~10% of the run."""
    step = max(1, total // 10)
    speed = _Speed(runner, total)

    def report(row: dict[str, Any]) -> None:
        g = int(row["generation"])
        if g % step == 0 or g + 1 == total:
            rate, eta = speed(row)
            print(f"gen {g + 1}/{total}  best {_num(row['best'])}  mean {_num(row['mean'])}  "
                  f"{rate:,.0f} evals/s  ETA {eta:.0f} s", file=sys.stderr, flush=True)

    return report


def _run_with_bar(runner: Any, total: int) -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    speed = _Speed(runner, total)
    with Progress(
        TextColumn("[bold]gen"),
        MofNCompleteColumn(),
        BarColumn(),
        TextColumn("best {task.fields[best]}  mean {task.fields[mean]}  {task.fields[rate]}"),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        transient=False,
    ) as bar:
        tid = bar.add_task("run", total=total, completed=speed.gen0, best="-", mean="-",
                           rate="")

        def report(row: dict[str, Any]) -> None:
            rate, _ = speed(row)
            bar.update(tid, completed=int(row["generation"]) + 1, best=_num(row["best"]),
                       mean=_num(row["mean"]), rate=f"{rate:,.0f} evals/s")

        return runner.run(report, quiet=False)


def _num(x: float) -> str:
    return f"{x:.6g}"


# ------------------------------------------------------------------------- inspect
def cmd_presets(args: argparse.Namespace) -> int:
    from ..config import load_source, preset_names

    names = preset_names()
    width = max(len(n) for n in names)
    for name in names:
        data, _ = load_source(name)
        print(f"{name:<{width}}  {data.get('description', '')}")
    return 0


def _history(run_dir: Path, empty: str) -> tuple[RunStore, list[dict[str, float]]]:
    """A run's store and its history.csv rows; a run without a row yet is the error
    ``RUN_DIR: empty``."""
    from ..runs import RunStore

    store = RunStore(run_dir)
    rows = store.read_history()
    if not rows:
        raise UserError(f"{run_dir}: {empty}")
    return store, rows


def cmd_show(args: argparse.Namespace) -> int:
    store, rows = _history(args.run_dir, "the run has not finished a generation yet")
    finished = store.best.exists()
    best = store.read_best() if finished else None
    last = rows[-1]
    print(f"run:          {args.run_dir}")
    if best:
        print(f"preset:       {best.get('preset')} (environment {best.get('environment')}, "
              f"seed {best.get('seed')})")
        status = f"finished ({best.get('stop_reason')})"
    else:
        status = _unfinished_status(store, args.run_dir)
    print(f"status:       {status}")
    print(f"generations:  {len(rows)}")
    print(f"evaluations:  {int(last['evaluations'])}")
    print(f"best ever:    {_num(max(r['best'] for r in rows))}")
    print(f"final mean:   {_num(last['mean'])}")
    print(f"wall time:    {sum(r['wall_s'] for r in rows):.2f} s")
    if best:
        from ..runs.store import fitness_value

        print(f"champion:     fitness {_num(fitness_value(best.get('fitness')))}, "
              f"generation {best.get('generation')}")
        print(f"phenotype:    {_brief(best.get('phenotype'))}")
        info = best.get("info") or {}
        details = [f"{k} {_num(v)}" for k, v in info.items()
                   if isinstance(v, int | float) and not isinstance(v, bool)]
        if details:
            print(f"details:      {_brief(', '.join(details))}")
        if "labels" in info:
            print(f"labels:       {', '.join(info['labels']) or 'none'}")
    if finished and store.archive.exists():
        _show_map(store)
    return 0


def _show_map(store: Any, top: int = 10) -> None:
    """A map's size and its best elites (number, cell, fitness, measures): what
    ``evobots replay RUN --elite N`` or ``--cell C`` picks from."""
    arrays = store.read_archive()
    n, cells = len(arrays["fitness"]), int(arrays["cells"])
    names = [str(x) for x in arrays["measure_names"]]
    print(f"map:          {n} elites in {cells} cells ({100 * n / max(cells, 1):.1f}%, "
          f"{arrays['kind']}), measures {', '.join(names)}")
    for i in range(min(top, n)):
        m = ", ".join(f"{v:.3g}" for v in arrays["measures"][i])
        print(f"  elite {i:<4} cell {int(arrays['cell'][i]):<6} fitness "
              f"{_num(float(arrays['fitness'][i]))}  measures ({m})")
    if n > top:
        print(f"  ... {n - top} more (evobots replay {store.root} --elite N)")


def _unfinished_status(store: Any, run_dir: Path) -> str:
    """What `resume` will do with a run without best.json, as the checkpoint says it."""
    if store.is_legacy_checkpoint():  # never unpickled here
        return (f"unfinished, pickled checkpoint from an earlier evobots: evobots resume "
                f"{run_dir} --trust")
    try:
        state = store.load_checkpoint()
    except UserError as e:
        return f"damaged ({e})"
    if state is not None and state.get("stop_reason"):
        return (f"evolved ({state['stop_reason']}), outputs not written yet: "
                f"evobots resume {run_dir}")
    return f"unfinished: evobots resume {run_dir}"


def _brief(value: object, limit: int = 110) -> str:
    """One line of at most ``limit`` characters: a long phenotype is in best.json anyway."""
    text = value if isinstance(value, str) else json.dumps(value, separators=(", ", ": "))
    return text if len(text) <= limit else text[: limit - 1] + "…"


def cmd_table(args: argparse.Namespace) -> int:
    from ..runs.results import find_runs, format_table, summarise

    rows = []
    for target in args.run_dirs:
        # Inside a folder of runs, name each run by its path below that folder.
        rows += [summarise(d, None if d == target else target) for d in find_runs([target])]
    sys.stdout.write(format_table(rows, args.fmt))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from ..report.plots import plot_fitness

    store, rows = _history(args.run_dir, "nothing to plot yet")
    individuals = store.individuals()
    target = picture_file(args.out, "--out") if args.out else store.fitness_png
    try:
        out = plot_fitness(rows, individuals, target, title=str(args.run_dir))
    except OSError as e:
        flag = "--out " if args.out else ""
        raise UserError(f"{flag}{target}: cannot write ({e.strerror or e})") from None
    print(out)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from ..api import export_champion
    from ..runs import RunLoop

    runner = RunLoop.open(args.run_dir)
    env = runner.environment
    if args.fmt not in env.formats():
        allowed = ", ".join(env.formats()) or "none"
        raise UserError(f"--format {args.fmt}: environment {runner.config.environment.kind} "
                        f"exports {allowed}")
    print(export_champion(runner, args.fmt, args.out, f"best.{args.fmt}"))
    return 0
