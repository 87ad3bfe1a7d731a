"""A sweep's status as ``evobots sweep --status`` shows it: the runs' rows of the results
database counted per cell (done, running, stale, failed, pending), with each failed run's
error and each stale run's host.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True)
class RunState:
    """One row of ``runs`` as --status needs it."""

    id: int
    name: str
    cell: str
    seed: int
    status: str
    error: str | None
    heartbeat: float | None
    host: str | None
    best_fitness: float | None
    #: The process of ``host`` holding it while running (None: not recorded).
    pid: int | None = None


@dataclass
class CellStatus:
    cell: str
    counts: dict[str, int] = field(default_factory=dict)


#: The columns of --status: the statuses, with running split into live and stale.
SHOWN = ("finished", "running", "stale", "failed", "pending")


@dataclass
class SweepStatus:
    cells: list[CellStatus]
    failed: list[RunState]
    stale: list[RunState]
    #: Runs of the database that the sweep as last run no longer has.
    left_out: list[str] = field(default_factory=list)

    def total(self, what: str) -> int:
        return sum(c.counts.get(what, 0) for c in self.cells)


def shown_status(state: RunState, stale_before: float) -> str:
    if state.status == "running" and (state.heartbeat is None
                                      or state.heartbeat < stale_before):
        return "stale"
    return state.status


def sweep_status(states: Sequence[RunState], stale_before: float) -> SweepStatus:
    cells: dict[str, CellStatus] = {}
    failed, stale = [], []
    for s in states:
        what = shown_status(s, stale_before)
        counts = cells.setdefault(s.cell, CellStatus(s.cell)).counts
        counts[what] = counts.get(what, 0) + 1
        if what == "failed":
            failed.append(s)
        elif what == "stale":
            stale.append(s)
    return SweepStatus(list(cells.values()), failed, stale)


def format_status(status: SweepStatus, title: str) -> str:
    """The --status table: one row per cell (done, running, stale, failed, pending), a
    total, then each failed run's error and each stale run's host."""
    heads = ["cell", "done", "running", "stale", "failed", "pending"]
    rows = [[c.cell, *(str(c.counts.get(k, 0)) for k in SHOWN)] for c in status.cells]
    rows.append(["total", *(str(status.total(k)) for k in SHOWN)])
    widths = [max(len(r[i]) for r in [heads, *rows]) for i in range(len(heads))]

    def line(r: list[str]) -> str:
        return "  ".join(x.ljust(widths[0]) if i == 0 else x.rjust(widths[i])
                         for i, x in enumerate(r)).rstrip()

    out = [title, line(heads), *map(line, rows)]
    if status.failed:
        out.append("failed runs:")
        out += [f"  {s.name}: {s.error or 'no error recorded'}" for s in status.failed]
    if status.stale:
        out.append("stale runs (their driver stopped; `evobots sweep` again resumes them):")
        out += [f"  {s.name} (on {s.host or '?'})" for s in status.stale]
    if status.left_out:
        names = ", ".join(status.left_out[:5]) + (", ..." if len(status.left_out) > 5 else "")
        out.append(f"not counted: {len(status.left_out)} runs of the database that the sweep "
                   f"as last run does not have (an edited grid, fewer --seeds), as in "
                   f"table.md and reports: {names}")
    return "\n".join(out) + "\n"
