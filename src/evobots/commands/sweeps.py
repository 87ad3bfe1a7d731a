"""``evobots sweep NAME|FILE.toml``: a grid of configs × seeds, with the thesis's tables;
``evobots sweep --status DIR``: how far a sweep is, from its results database."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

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
    p.add_argument("--status", type=Path, metavar="DIR",
                   help="print a sweep's done, running, stale, failed and pending runs per "
                   "cell (from its database; works while the sweep runs) and exit")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweeps", help="list the named sweeps")
    p.set_defaults(func=cmd_sweeps)


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..errors import UserError
    from ..files import writable_folder
    from ..runs.sweep import default_out, execute_sweep, load_sweep

    if args.status is not None:
        if args.spec:
            raise UserError(f"--status {args.status}: give a sweep folder alone, not also "
                            f"the sweep {args.spec}")
        print(sweep_status_text(args.status, args.db), end="")
        return 0
    if not args.spec:
        raise UserError("sweep: give a sweep (a name or a .toml file), or --status DIR")
    sweep = load_sweep(args.spec)
    out = args.out or default_out(sweep.label, args.quick)
    writable_folder(out, f"--out {out}")
    args.active_run = out

    def say(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    try:
        result = execute_sweep(sweep, out, seeds=args.seeds, quick=args.quick,
                               workers=args.workers, report=say, executor=args.executor,
                               address=args.address, db=args.db)
    except KeyboardInterrupt:
        again = " ".join(["evobots sweep", args.spec, "--out", str(out),
                          *(["--db", args.db] if args.db else [])])
        say(f"evobots: interrupted; `{again}` goes on where the sweep stopped")
        return 130
    print(f"sweep: {out}")
    for path in result.outputs:
        print(f"  {path}")
    status = f"evobots sweep --status {out}" + (f" --db {args.db}" if args.db else "")
    if result.elsewhere:
        say(f"evobots: {len(result.elsewhere)} of {result.runs} runs are held by another "
            f"sweep process; `{status}` follows them")
    if result.failed:
        say(f"evobots: {len(result.failed)} of {result.runs} runs failed; `{status}` lists "
            f"their errors (also in {out / 'table.md'}); `evobots sweep` again retries them")
        return 1
    return 0


def sweep_status_text(folder: Path, db: str | None) -> str:
    """The --status report of the sweep in ``folder``: ``--db``, else the database its
    sweep-id.json names (without a password), else ``folder/results.db``."""
    import json

    from ..errors import UserError
    from ..runs.db import ResultsDB, database_url, format_status, shown_url
    from ..runs.sweep import SWEEP_ID_FILE

    where = folder / SWEEP_ID_FILE
    if not folder.is_dir():
        raise UserError(f"--status {folder}: no such sweep folder")
    try:
        record = json.loads(where.read_text())
        ident = str(record["id"])
    except FileNotFoundError:
        raise UserError(f"--status {folder}: not a sweep folder (no {SWEEP_ID_FILE}; has "
                        "the sweep started?)") from None
    except (OSError, ValueError, KeyError, TypeError):
        raise UserError(f"{where}: unreadable") from None
    recorded = record.get("db")
    if not db and recorded:
        if "***" in recorded:
            raise UserError(f"--status {folder}: the sweep writes to {recorded}; give "
                            "--db URL with its password")
        db = recorded
    url = database_url(db, folder)
    results = ResultsDB(url)
    try:
        sweep_id = results.sweep_id(ident)
        if sweep_id is None:
            raise UserError(f"--status {folder}: the database {shown_url(url)} holds no "
                            f"record of this sweep" + ("" if db else "; give its --db URL"))
        status = results.status(sweep_id)
    finally:
        results.close()
    return format_status(status, f"sweep {folder} ({shown_url(url)})")


def cmd_sweeps(args: argparse.Namespace) -> int:
    from ..runs.sweep import load_sweep, sweep_names

    names = sweep_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name:<{width}}  {load_sweep(name).spec.description}")
    return 0
