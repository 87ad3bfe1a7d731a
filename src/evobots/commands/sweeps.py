"""``evobots sweep NAME|FILE.toml``: a grid of configs × seeds, with the thesis's tables;
``evobots sweep --status DIR``: how far a sweep is, from its results database."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from ..errors import Terminated
from .argtypes import whole


def register(sub: Any) -> None:
    p = sub.add_parser("sweep", help="run a grid of configs x seeds (a named sweep or a "
                       ".toml); writes table.md, table.csv and fitness.png")
    p.add_argument("spec", metavar="NAME|SWEEP.toml", nargs="?")
    p.add_argument("--quick", action="store_true",
                   help="small populations and short runs: minutes instead of hours")
    p.add_argument("--seeds", type=whole(1, 10_000), metavar="N",
                   help="seeds 1..N (default: the sweep's, 3 as in the thesis)")
    p.add_argument("--workers", type=whole(1), help="evaluation processes per run")
    p.add_argument("--out", type=Path, help="folder of the runs (default runs/sweeps/NAME)")
    p.add_argument("--executor", default="local", metavar="NAME",
                   help="where the runs execute: local (this process, the default) or ray")
    p.add_argument("--address", metavar="ADDR",
                   help="the Ray cluster to use with --executor ray (default: a local one)")
    p.add_argument("--db", metavar="URL",
                   help="results database, any SQLAlchemy URL (sqlite:///PATH, "
                   "postgresql://USER@HOST/DB); default OUT/results.db")
    p.add_argument("--force", action="store_true",
                   help="write the sweep into a folder that holds other files (its table.md, "
                   "table.csv, fitness.png and plots replace files of those names)")
    p.add_argument("--max-runs", type=whole(1), metavar="N", default=None,
                   help="refuse a sweep of more than N runs (cells x seeds; default "
                   "10000)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress lines (errors and the outputs are still printed)")
    p.add_argument("--trust", action="store_true",
                   help="read pickled checkpoints of an earlier evobots and configs holding "
                   "code by value, which run code: only for runs whose author you trust")
    p.add_argument("--status", type=Path, metavar="DIR",
                   help="print a sweep's done, running, stale, failed and pending runs per "
                   "cell (from its database; works while the sweep runs) and exit")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweeps", help="list the named sweeps")
    p.set_defaults(func=cmd_sweeps)


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..errors import UserError
    from ..runs.db import shown_url
    from ..runs.sweep import MAX_RUNS, default_out, execute_sweep, load_sweep

    if args.status is not None:
        if args.spec:
            raise UserError(f"--status {args.status}: give a sweep folder alone, not also "
                            f"the sweep {args.spec}")
        print(sweep_status_text(args.status, args.db), end="")
        return 0
    if not args.spec:
        raise UserError("sweep: give a sweep (a name or a .toml file), or --status DIR")
    sweep = load_sweep(args.spec)
    out = args.out if args.out is not None else default_out(sweep.label, args.quick)
    args.active_run = out

    def say(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    try:
        result = execute_sweep(sweep, out, seeds=args.seeds, quick=args.quick,
                               workers=args.workers,
                               report=None if args.quiet else say,
                               executor=args.executor, address=args.address, db=args.db,
                               force=args.force,
                               max_runs=args.max_runs if args.max_runs else MAX_RUNS,
                               trust=args.trust,
                               hint=f"`{carry_on(args, out, trust=True)}`")
    except KeyboardInterrupt as e:
        term = isinstance(e, Terminated)
        say(f"evobots: {'terminated' if term else 'interrupted'}; `{carry_on(args, out)}` "
            "goes on where the sweep stopped")
        return 143 if term else 130
    print(f"sweep: {out}")
    for path in result.outputs:
        print(f"  {path}")
    status = f"evobots sweep --status {shlex.quote(str(out))}" + (
        f" --db {shlex.quote(shown_url(args.db))}" if args.db else "")
    code = 0
    if result.elsewhere:
        say(f"evobots: {len(result.elsewhere)} of {result.runs} runs are held by another "
            f"sweep process and did not run here; `{status}` follows them, and "
            f"`{carry_on(args, out)}` again takes over those whose process has stopped")
        code = 1
    if result.failed:
        say(f"evobots: {len(result.failed)} of {result.runs} runs failed; `{status}` lists "
            f"their errors (also in {out / 'table.md'}); `evobots sweep` again retries them")
        code = 1
    return code


def carry_on(args: argparse.Namespace, out: Path, trust: bool | None = None) -> str:
    """The command that goes on with this sweep: every flag that decides its runs or
    where they go, --db with its password hidden."""
    from ..runs.db import shown_url

    words = ["evobots", "sweep", args.spec, "--out", str(out)]
    if args.quick:
        words.append("--quick")
    if args.seeds is not None:
        words += ["--seeds", str(args.seeds)]
    if args.workers is not None:
        words += ["--workers", str(args.workers)]
    if args.executor != "local":
        words += ["--executor", args.executor]
    if args.address:
        words += ["--address", args.address]
    if args.db:
        words += ["--db", shown_url(args.db)]
    if args.max_runs:
        words += ["--max-runs", str(args.max_runs)]
    if args.quiet:
        words.append("--quiet")
    if getattr(args, "trust", False) if trust is None else trust:
        words.append("--trust")
    return " ".join(shlex.quote(w) for w in words)


def sweep_status_text(folder: Path, db: str | None) -> str:
    """The --status report of the sweep in ``folder``: ``--db``, else the database its
    sweep-id.json names (without a password), else ``folder/results.db``."""
    from ..errors import UserError
    from ..runs.db import ResultsDB, format_status, shown_url
    from ..runs.sweep import sweep_database

    where = sweep_database(folder, db)
    url = where.url
    results = ResultsDB(url, origin=where.origin)
    try:
        sweep_id = results.sweep_id(where.ident)
        if sweep_id is None:
            raise UserError(f"--status {folder}: the database {shown_url(url)} holds no "
                            f"record of this sweep" + ("" if where.named else
                                                       "; give its --db URL"))
        status = results.status(sweep_id, only=current_runs(folder))
    finally:
        results.close()
    return format_status(status, f"sweep {folder} ({shown_url(url)})")


def current_runs(folder: Path) -> list[str] | None:
    """The runs of the sweep as last run (sweep.json), which table.md and `evobots report`
    show; None without a readable sweep.json (every run of the database counts then)."""
    from ..errors import UserError
    from ..runs.sweep import read_record

    try:
        record = read_record(folder / "sweep.json", "the sweep's runs")
    except UserError:
        return None  # --status still reads the database alone
    cells = record.get("cells")
    if not isinstance(cells, list):
        return None
    return [str(c["run"]) for c in cells if isinstance(c, dict) and "run" in c]


def cmd_sweeps(args: argparse.Namespace) -> int:
    from ..runs.sweep import load_sweep, sweep_names

    names = sweep_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {load_sweep(name).spec.description}")
    return 0
