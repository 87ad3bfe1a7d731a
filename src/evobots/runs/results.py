"""Result tables over many runs: one row per run, with the thesis's "Note" column.

Seed 002 reports every experiment as a table of runs, their max fitness and a note ("Cheat")
written by watching the videos. Here the note is the champion's automatic labels (``fell``,
``sliding``...), so a table of a whole sweep says at a glance which champions to distrust.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Literal

from ..errors import UserError
from .summary import RunSummary, read_run_summary

TableFormat = Literal["text", "markdown", "csv"]


@dataclass(frozen=True)
class RunRow:
    """One run's line in a result table."""

    run: str
    preset: str
    seed: int | None
    generations: int
    evaluations: int
    fitness: float
    #: The champion's cheat labels, comma-separated; "unfinished" before best.json exists.
    note: str


def find_runs(paths: Iterable[Path]) -> list[Path]:
    """Run directories among ``paths``; a folder of runs (a sweep, or ``runs/``) stands for
    every run below it, at any depth."""
    found: list[Path] = []
    for p in paths:
        p = Path(p)
        if (p / "history.csv").exists():
            found.append(p)
        elif p.is_dir():
            inner = sorted(h.parent for h in p.rglob("history.csv"))
            if not inner:
                raise UserError(f"{p}: not a run directory, and holds no runs")
            found += inner
        else:
            raise UserError(f"{p}: no such run directory")
    return found


def summarise(run_dir: Path, root: Path | None = None) -> RunRow:
    """The table row of one run, from its history and (when finished) its best.json.

    A run that cannot be summarised fully (no generation yet, a damaged best.json or
    history.csv) still gets its row, with the reason as its note: one bad run must not hide
    a sweep's table.
    """
    return run_row(read_run_summary(run_dir, root))


def run_row(summary: RunSummary) -> RunRow:
    """A run's summary as a table row."""
    return RunRow(run=summary.run, preset=summary.preset, seed=summary.seed,
                  generations=summary.generations, evaluations=summary.evaluations,
                  fitness=summary.fitness, note=summary.note)


def format_table(rows: list[RunRow], fmt: TableFormat = "text") -> str:
    """The rows as an aligned text table, a Markdown table or CSV."""
    names = [f.name for f in fields(RunRow)]
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(asdict(r))
        return buf.getvalue()
    heads = ["Run", "Preset", "Seed", "Gens", "Evals", "Max Fitness", "Note"]
    cells = [[r.run, r.preset, _cell(r.seed), str(r.generations), str(r.evaluations),
              _cell(r.fitness), r.note] for r in rows]
    if fmt == "markdown":
        lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
        lines += ["| " + " | ".join(c) + " |" for c in cells]
        return "\n".join(lines) + "\n"
    widths = [max(len(x) for x in col) for col in zip(heads, *cells, strict=True)]
    right = {2, 3, 4, 5}

    def line(c: list[str]) -> str:
        return "  ".join(x.rjust(n) if i in right else x.ljust(n)
                         for i, (x, n) in enumerate(zip(c, widths, strict=True))).rstrip()

    return "\n".join([line(heads), line(["-" * n for n in widths]), *map(line, cells)]) + "\n"


def _cell(x: object) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.6g}" if math.isfinite(x) else str(x)
    return str(x)

