"""``evobots report SWEEP_DIR|RUN_DIR``: one self-contained HTML report (and, for a sweep,
summary.md and summary.csv beside it)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser("report", help="one offline HTML report of a sweep (statistics, "
                       "curves, champions) or a run; a sweep's also as summary.md/.csv")
    p.add_argument("folder", type=Path, metavar="SWEEP_DIR|RUN_DIR")
    p.add_argument("--out", type=Path, help="HTML file (default DIR/report.html); a "
                   "sweep's summaries are named after it (NAME.summary.md, .csv)")
    p.add_argument("--force", action="store_true", help="replace files of those names "
                   "that no report wrote (never a run's or a sweep's own files)")
    p.set_defaults(func=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    from ..report.html import write_report

    def progress(text: str) -> None:
        print(f"evobots report: {text}", file=sys.stderr, flush=True)

    for path in write_report(args.folder, args.out, force=args.force, progress=progress):
        print(path)
    return 0
