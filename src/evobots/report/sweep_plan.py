"""What a sweep's report tests and draws: every pair of cells and every cell, or, above
:data:`FULL_CELLS` cells, each cell against the best cell and the baseline only, and the
best cells' curves and champions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

from . import stats
from .sweep_data import CellSummary, SweepData, comparisons, extra_metrics

#: Up to this many cells a report tests every pair of cells and draws every cell's curve and
#: champion; above it, each cell is tested against the best cell and the baseline only (a
#: table of every pair of 10,000 cells would have 50 million rows).
FULL_CELLS = 30
#: Above :data:`FULL_CELLS` cells, the curves and champions of this many best cells (by mean
#: best fitness) and of the baseline are shown.
SHOWN_CELLS = 10


@dataclass(frozen=True)
class Plan:
    """What a sweep's report tests and draws: every pair and every cell, or, for a large
    sweep, the pairs with the best cell and the baseline, and the best cells' curves."""

    #: The pairs of cell labels to test; None: every pair.
    pairs: tuple[tuple[str, str], ...] | None = None
    #: The cells whose curves and champions are drawn; None: all of them.
    shown: tuple[str, ...] | None = None
    #: What the page says about what was left out ("" when nothing was).
    tests_note: str = ""
    shown_note: str = ""


def _baseline(data: SweepData) -> tuple[str, str]:
    """The baseline cell's label and how it was chosen: the cell sweep.json's ``baseline``
    names (by label, or by one of its labels' values), else the sweep's first cell."""
    labels = [c.label for c in data.cells]
    try:
        named = json.loads((data.path / "sweep.json").read_text()).get("baseline")
    except (OSError, ValueError, AttributeError):
        named = None
    if isinstance(named, str) and named:
        for cell in data.cells:
            if cell.label == named or named in cell.labels.values():
                return cell.label, "the sweep's baseline"
    return labels[0], "the sweep's first cell, as it names no baseline"


def plan_sweep(data: SweepData, rows: Sequence[CellSummary]) -> Plan:
    """Every pair and every cell up to :data:`FULL_CELLS` cells; above, the pairs of each
    cell with the best cell (highest mean best fitness) and with the baseline, and the
    curves and champions of the :data:`SHOWN_CELLS` best cells and the baseline."""
    n = len(data.cells)
    if n <= FULL_CELLS:
        return Plan()
    labels = [c.label for c in data.cells]
    ranked = sorted((i for i, r in enumerate(rows) if math.isfinite(r.mean)),
                    key=lambda i: -rows[i].mean)
    best = labels[ranked[0]] if ranked else labels[0]
    baseline, why = _baseline(data)
    pairs: list[tuple[str, str]] = []
    seen: set[frozenset[str]] = set()
    for ref in dict.fromkeys([best, baseline]):
        for other in labels:
            if other != ref and (key := frozenset((ref, other))) not in seen:
                seen.add(key)
                pairs.append((ref, other))
    shown = tuple(dict.fromkeys([labels[i] for i in ranked[:SHOWN_CELLS]] + [baseline]))
    refs = (f"the best cell ({best}) and the baseline ({baseline}, {why})"
            if best != baseline else f"the best cell ({best}, also the baseline: {why})")
    return Plan(
        tuple(pairs), shown,
        f"{n} cells, more than {FULL_CELLS}: each cell is tested against {refs} only, "
        f"{len(pairs)} pairs, and the p-values are Holm-corrected over those pairs.",
        f"{n} cells, more than {FULL_CELLS}: shown are the {min(SHOWN_CELLS, len(ranked))} "
        f"best cells by mean best fitness and the baseline ({baseline}).")


def planned_tests(data: SweepData, plan: Plan,
                  metric: str = "best") -> list[stats.Comparison]:
    """The plan's pairwise tests on best fitness or another metric."""
    if plan.pairs is None:
        return comparisons(data.cells, metric)
    return stats.mann_whitney_holm({c.label: c.fitness() if metric == "best"
                                    else c.metric(metric) for c in data.cells}, plan.pairs)


def warm_intervals(data: SweepData) -> None:
    """Compute every cell's bootstrap intervals together (the cells' summaries then find
    them made): one scipy call per sample size instead of one per cell and metric."""
    samples = [c.fitness() for c in data.cells]
    for metric in extra_metrics(data):
        samples += [c.metric(metric) for c in data.cells]
    stats.bootstrap_cis(samples)
