"""One read of a run directory for everything that summarises runs: result tables, the
results database and reports.

:func:`read_run_summary` reads config.toml, history.csv and best.json once and never
raises for a damaged or unfinished run: what it cannot read becomes the summary's ``note``
(the Note column of a table), so one bad run never hides a sweep's table or report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import UserError
from .store import HistoryError, RunStore


@dataclass(frozen=True)
class RunSummary:
    """A run directory as tables, the results database and reports see it."""

    #: The run's name: its path below the folder it was listed from, else its folder name.
    run: str
    path: Path
    #: config.toml's raw keys ({} when missing or unreadable).
    config: Mapping[str, Any]
    #: history.csv's rows ((): none yet, or unreadable; see ``history_readable``).
    history: tuple[dict[str, float], ...]
    #: Whether history.csv could be read (a run with no generation yet has an empty one).
    history_readable: bool
    #: best.json, when it is there and readable: the run finished.
    best: Mapping[str, Any] | None
    #: The champion's cheat labels, comma-separated; or why the run has none
    #: ("unfinished", "no generation yet", "damaged history.csv (line 3)"...).
    note: str
    preset: str
    seed: int | None
    #: The config's target fitness (None: none set).
    target: float | None
    generations: int
    evaluations: int
    #: The champion's fitness; before best.json, the best of the history (NaN without one).
    fitness: float

    @property
    def finished(self) -> bool:
        """Whether the run finished: its best.json is there and readable."""
        return self.best is not None


def read_run_summary(run_dir: Path, root: Path | None = None) -> RunSummary:
    """The summary of one run directory (named relative to ``root`` when given)."""
    run_dir = Path(run_dir)
    store = RunStore(run_dir)
    config = store.config_data()
    name = str(run_dir.relative_to(root)) if root else run_dir.name
    note = ""
    readable = True
    try:
        rows = store.read_history()
    except (UserError, OSError) as e:
        rows, readable = [], False
        note = (f"damaged history.csv (line {e.line})" if isinstance(e, HistoryError)
                else "unreadable history.csv")
    best: dict[str, Any] | None = None
    if store.best.exists():
        try:
            best = store.read_best()
        except UserError:
            best = None
    # The champion counts for the row only once the history has a generation: best.json
    # without one is a damaged run, whose row says so rather than show its numbers.
    shown: Mapping[str, Any] = {}
    if note:
        pass  # the history says nothing more
    elif not rows:
        note = "no generation yet"
    elif not store.best.exists():
        note = "unfinished"
    elif best is None:
        note = "unreadable best.json"
    else:
        shown = best
        note = ", ".join((best.get("info") or {}).get("labels") or [])
    fitness = shown.get("fitness")
    if not isinstance(fitness, int | float):
        # NaN ranks below every number (a generation of only NaN has best NaN): max()
        # would keep whichever came first.
        numbers = [r["best"] for r in rows if not math.isnan(r["best"])]
        fitness = max(numbers, default=math.nan)
    environment, _ = config_part(config, "environment")
    _, search = config_part(config, "optimizer")
    target = search.get("target_fitness")
    return RunSummary(
        run=name, path=run_dir, config=config, history=tuple(rows),
        history_readable=readable, best=best, note=note,
        preset=str(shown.get("preset") or environment or "?"),
        seed=shown.get("seed", config.get("seed")),
        target=float(target) if isinstance(target, int | float) else None,
        generations=len(rows),
        evaluations=int(rows[-1]["evaluations"]) if rows else 0,
        fitness=float(fitness),
    )


def config_part(config: Mapping[str, Any], part: str) -> tuple[str | None, Mapping[str, Any]]:
    """A part's kind and keys in a raw config.toml of either form: a section with its
    ``kind`` (``[optimizer] kind = "ga"``), or, as earlier run directories hold it, a
    top-level name and the section of that name (``optimizer = "ga"`` and ``[ga]``)."""
    value = config.get(part)
    if isinstance(value, dict):
        kind = value.get("kind")
        return (str(kind) if kind is not None else None), value
    if isinstance(value, str):
        section = config.get(value)
        return value, section if isinstance(section, dict) else {}
    return None, {}
