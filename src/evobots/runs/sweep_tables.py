"""A sweep's tables and plots: table.md and table.csv (one row per run, or per cell with
the mean best fitness over its seeds and the 95% t interval), fitness.png and each
``[[plots]]`` figure.

A run counts in its cell's statistics only when it finished (its best.json is readable)
and did not fail, as in ``evobots report``; the others keep their row, marked by their
note ("failed: <error>", "unfinished").
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import textwrap
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .intervals import t_interval
from .results import RunRow, run_row
from .summary import RunSummary, read_run_summary
from .sweep_spec import Cell, PlotSpec, Sweep, key_field, value_label


def write_outputs(sweep: Sweep, out: Path, cells: list[Cell],
                  failed: dict[str, str] | None = None) -> list[Path]:
    """table.md, table.csv, fitness.png and the [[plots]]; a failed run's Note is
    "failed: <error>" and it counts in no cell's average."""
    failed = failed or {}
    summaries = [read_run_summary(out / c.name, out) for c in cells]
    rows = [run_row(s) for s in summaries]
    rows = [replace(r, note=f"failed: {failed[c.name]}") if c.name in failed else r
            for c, r in zip(cells, rows, strict=True)]
    # Only a run with a readable best.json is finished, as for `evobots report`: the others
    # keep their row (marked by their note) and count in no cell's average.
    rows = [r if _failed(r) or s.finished else replace(r, note=_unfinished_note(r.note))
            for s, r in zip(summaries, rows, strict=True)]
    md, text = out / "table.md", out / "table.csv"
    if sweep.spec.table == "cells":
        groups = cell_groups(cells, rows)
        bests = {r.run: s.best for r, s in zip(rows, summaries, strict=True)}
        md.write_text(cells_markdown(sweep, groups, bests))
        text.write_text(cells_csv(sweep, groups, bests))
    else:
        md.write_text(table_markdown(sweep, rows))
        text.write_text(table_csv(rows))
    plots = [plot_against(sweep, p, cell_groups(cells, rows), out) for p in sweep.spec.plots]
    return [md, text, plot_sweep(sweep, out, cells, summaries), *plots]


def _failed(row: RunRow) -> bool:
    return row.note.startswith("failed: ")


#: The Note of a run that has no readable best.json starts with this.
UNFINISHED = "unfinished"


def _unfinished_note(note: str) -> str:
    return note if note.startswith(UNFINISHED) else (
        f"{UNFINISHED} ({note})" if note else UNFINISHED)


def _counted(row: RunRow) -> bool:
    """Whether a run counts in its cell's statistics: finished, not failed."""
    return not _failed(row) and not row.note.startswith(UNFINISHED)


@dataclass
class Group:
    """The runs of one cell (every seed)."""

    cell: Cell
    rows: list[RunRow]

    def value(self, key: str) -> Any:
        """The cell's value of a config key, or its label on an axis of that name."""
        if key in self.cell.overrides:
            return self.cell.overrides[key]
        return self.cell.labels.get(key)

    def stats(self) -> tuple[float, float, float]:
        """Mean best fitness over the seeds and its 95% t interval (the mean twice when
        there is a single seed)."""
        import numpy as np

        f = np.array([r.fitness for r in self.rows if _counted(r)], dtype=np.float64)
        f = f[np.isfinite(f)]
        if len(f) == 0:
            return math.nan, math.nan, math.nan
        mean, lo, hi = t_interval(f)
        return float(mean), float(lo), float(hi)

    def counted(self) -> int:
        """How many of its runs the statistics use (finished, not failed)."""
        return sum(map(_counted, self.rows))

    def note(self) -> str:
        labels = sorted({lb.strip() for r in self.rows if _counted(r)
                         for lb in r.note.split(",") if lb.strip()})
        n = sum(map(_failed, self.rows))
        waiting = [r.run for r in self.rows if not _failed(r) and not _counted(r)]
        return ", ".join([*labels, *([f"{n} failed"] if n else []),
                          *([f"{len(waiting)} unfinished ({' '.join(waiting)}), not "
                             "counted"] if waiting else [])])


def _number(best: Any, *path: str) -> float | None:
    """The number at ``path`` in a run's best.json (None where there is none)."""
    v: Any = best
    for key in path:
        v = v.get(key) if isinstance(v, dict) else None
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def _seen(g: Group, bests: dict[str, Any], read: Any) -> list[Any]:
    """What ``read`` finds in the best.json of each run of the cell that counts."""
    return [v for r in g.rows if _counted(r) and (v := read(bests.get(r.run))) is not None]


Gait = tuple[float, bool, float]


def _gait(best: Any) -> Gait | None:
    """A quadruped champion's gait symmetry score, whether it is lame, and its fitness
    without a symmetry reward (best.json's ``info``), None for another run or one without
    best.json."""
    score = _number(best, "info", "symmetry", "score")
    if score is None:
        return None
    info = best["info"]
    plain = info.get("unrewarded", best.get("fitness"))
    return (score, bool(info["symmetry"].get("lame")),
            float(plain) if isinstance(plain, int | float) else math.nan)


def _gait_columns(g: Group, bests: dict[str, Any]) -> list[str]:
    """A cell's mean fitness without the symmetry reward, its champions' mean symmetry
    score and how many are lame."""
    seen = _seen(g, bests, _gait)
    if not seen:
        return ["-", "-", "-"]
    return [f"{sum(v[2] for v in seen) / len(seen):.4g}",
            f"{sum(v[0] for v in seen) / len(seen):.3f}",
            f"{sum(v[1] for v in seen)} of {len(seen)}"]


def _mean_ci(values: list[float], digits: str) -> list[str]:
    """The mean of ``values`` and its 95% t interval, formatted."""
    import numpy as np

    mean, lo, hi = t_interval(np.array(values))
    return [f"{float(mean):{digits}}", f"[{float(lo):{digits}}, {float(hi):{digits}}]"]


def _numbers(best: Any, section: str, first: str, *more: str) -> list[float] | None:
    """``section``'s numbers ``first, *more`` in a run's best.json (NaN for a missing one
    of ``more``); None without ``first``."""
    lead = _number(best, section, first)
    if lead is None:
        return None
    rest = [_number(best, section, k) for k in more]
    return [lead, *(math.nan if v is None else v for v in rest)]


def _held_out_columns(g: Group, bests: dict[str, Any]) -> list[str]:
    """A cell's mean held-out fitness over its seeds (best.json's ``test``) with the 95% t
    interval, and the mean of its champions' worst held-out world."""
    seen = _seen(g, bests, lambda b: _numbers(b, "test", "mean", "worst"))
    if not seen:
        return ["-", "-", "-"]
    return [*_mean_ci([v[0] for v in seen], ".4g"),
            f"{sum(v[1] for v in seen) / len(seen):.4g}"]


def _transfer_columns(g: Group, bests: dict[str, Any]) -> list[str]:
    """A cell's mean nominal fitness, mean 10th percentile across the gap, and mean
    transfer score with its 95% t interval (best.json's ``robustness``)."""
    seen = _seen(g, bests, lambda b: _numbers(b, "robustness", "transfer", "nominal", "p10"))
    if not seen:
        return ["-", "-", "-", "-"]
    return [f"{sum(v[1] for v in seen) / len(seen):.4g}",
            f"{sum(v[2] for v in seen) / len(seen):.4g}", *_mean_ci([v[0] for v in seen], ".3f")]


#: The columns a cells table adds for a metric the sweep names: their heads and how a
#: cell's are worked out from its runs' best.json.
EXTRA_COLUMNS: dict[str, tuple[list[str], Any]] = {
    "symmetry": (["Unrewarded (mean)", "Symmetry (mean)", "Lame champions"], _gait_columns),
    "test": (["Held-out (mean)", "Held-out 95% CI", "Held-out worst (mean)"],
             _held_out_columns),
    "transfer": (["Nominal (mean)", "Across the gap, P10 (mean)", "Transfer (mean)",
                  "Transfer 95% CI"], _transfer_columns),
}


def _extra_heads(sweep: Sweep) -> list[str]:
    return [h for m, (heads, _) in EXTRA_COLUMNS.items() if m in sweep.spec.metrics
            for h in heads]


def _extra_cells(sweep: Sweep, g: Group, bests: dict[str, Any]) -> list[str]:
    return [c for m, (_, cells) in EXTRA_COLUMNS.items() if m in sweep.spec.metrics
            for c in cells(g, bests)]


def cell_groups(cells: list[Cell], rows: list[RunRow]) -> list[Group]:
    groups: dict[tuple[tuple[str, str], ...], Group] = {}
    for c, r in zip(cells, rows, strict=True):
        groups.setdefault(c.group, Group(c, [])).rows.append(r)
    return list(groups.values())


def _columns(sweep: Sweep, groups: list[Group]) -> dict[str, str]:
    if sweep.spec.columns:
        return sweep.spec.columns
    return {k: k for g in groups[:1] for k in g.cell.overrides if k not in sweep.spec.set
            and k not in sweep.spec.quick}


def cells_markdown(sweep: Sweep, groups: list[Group],
                   bests: dict[str, Any] | None = None) -> str:
    """One row per cell: its columns, the average best fitness over the seeds with its 95%
    interval, the seeds, and the labels of its champions (and, for a sweep comparing
    ``symmetry``, its champions' mean symmetry score and how many are lame; comparing
    ``test``, their held-out fitness); ``bests``: each run's best.json."""
    cols = _columns(sweep, groups)
    extra = _extra_heads(sweep)
    heads = [*cols, "Average Best Fitness", "95% CI", *extra, "Seeds", "Note"]
    lines = [f"# {sweep.spec.description or sweep.label}", "",
             "| " + " | ".join(heads) + " |",
             "|" + "---:|" * (len(heads) - 1) + "---|"]
    for g in groups:
        mean, lo, hi = g.stats()
        vals = [value_label(g.value(k)) for k in cols.values()]
        more = _extra_cells(sweep, g, bests or {})
        lines.append("| " + " | ".join([*vals, f"{mean:.4g}", f"[{lo:.4g}, {hi:.4g}]",
                                        *more, _seeds(g), g.note()]) + " |")
    return "\n".join(lines) + "\n"


def _seeds(g: Group) -> str:
    """The seeds a cell's average is over, "2 of 3" while some are not counted."""
    n = g.counted()
    return str(n) if n == len(g.rows) else f"{n} of {len(g.rows)}"


def cells_csv(sweep: Sweep, groups: list[Group], bests: dict[str, Any] | None = None) -> str:
    cols = _columns(sweep, groups)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    extra = _extra_heads(sweep)
    w.writerow([*cols, "Average Best Fitness", "CI Low", "CI High", *extra, "Seeds", "Note"])
    for g in groups:
        mean, lo, hi = g.stats()
        w.writerow([*(g.value(k) for k in cols.values()), repr(mean), repr(lo), repr(hi),
                    *_extra_cells(sweep, g, bests or {}), g.counted(), g.note()])
    return buf.getvalue()


def plot_against(sweep: Sweep, plot: PlotSpec, groups: list[Group], out: Path) -> Path:
    """Mean best fitness over seeds (with its 95% interval as error bars) against
    ``plot.x``, one line per value of ``plot.lines`` (seed 001's two study figures)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2), dpi=110)
    ax = fig.subplots()
    lines: dict[Any, list[tuple[Any, float, float, float]]] = {}
    for g in groups:
        key = g.value(plot.lines) if plot.lines else None
        mean, lo, hi = g.stats()
        lines.setdefault(key, []).append((g.value(plot.x), mean, lo, hi))
    colours = _colours()
    for key, points in lines.items():
        points.sort(key=lambda p: p[0])
        xs = [p[0] for p in points]
        ys = [p[1] for p in points]
        err = [[p[1] - p[2] for p in points], [p[3] - p[1] for p in points]]
        label = f"{key_field(plot.lines)} = {value_label(key)}" if plot.lines else None
        ax.errorbar(xs, ys, yerr=err, color=next(colours), marker="o", ms=4, lw=1.3,
                    capsize=3, label=label)
    ax.set_xlabel(key_field(plot.x).replace("_", " "))
    ax.set_ylabel("average best fitness (95% CI)")
    ax.set_title(textwrap.fill(plot.title or sweep.spec.description or sweep.label, 90),
                 fontsize=8)
    ax.grid(alpha=0.25)
    if plot.lines:
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / plot.filename()
    fig.savefig(path)
    return path


def table_markdown(sweep: Sweep, rows: list[RunRow]) -> str:
    """The thesis's table: Run, Max Fitness, Note."""
    lines = [f"# {sweep.spec.description or sweep.label}", "",
             "| Run | Max Fitness | Note |", "|---|---:|---|"]
    lines += [f"| {r.run} | {r.fitness:.6g} | {r.note} |" for r in rows]
    return "\n".join(lines) + "\n"


def table_csv(rows: list[RunRow]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["Run", "Max Fitness", "Note", "Seed", "Generations", "Evaluations"])
    for r in rows:
        w.writerow([r.run, repr(r.fitness), r.note, r.seed, r.generations, r.evaluations])
    return buf.getvalue()


def plot_sweep(sweep: Sweep, out: Path, cells: list[Cell],
               summaries: list[RunSummary] | None = None) -> Path:
    """Each run's best fitness per generation; one colour per first-axis value, the
    baseline's runs dotted (seed 002's comparison lines). ``summaries``: the cells' runs
    as already read (read here when not given)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), dpi=110)
    ax = fig.subplots()
    first = next(iter(sweep.spec.axes), None)
    if summaries is None:
        summaries = [read_run_summary(out / c.name, out) for c in cells]
    styles = curve_styles(sweep, cells)
    drawn: set[str] = set()
    for c, summary in zip(cells, summaries, strict=True):
        if not summary.history_readable:
            continue  # a run that failed before its first generation has no curve to draw
        rows = summary.history
        label, colour = styles[c.name]
        new = label not in drawn
        drawn.add(label)
        dotted = (sweep.spec.baseline is not None and first is not None
                  and c.labels.get(first) == sweep.spec.baseline)
        ax.plot([r["generation"] for r in rows], [r["best"] for r in rows], color=colour,
                lw=1.2, ls=":" if dotted else "-", label=label if new else None)
    ax.set_xlabel("generation")
    ax.set_ylabel("max fitness")
    ax.set_title(textwrap.fill(sweep.spec.description or sweep.label, 110), fontsize=8)
    ax.grid(alpha=0.25)
    if len(drawn) > 4:  # many cells: the legend beside the curves, not over them
        fig.set_size_inches(10.5, 4.5)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    else:
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = out / "fitness.png"
    fig.savefig(path)
    return path


def curve_styles(sweep: Sweep, cells: list[Cell]) -> dict[str, tuple[str, str]]:
    """Each run's legend entry and colour in fitness.png: its cell (every axis's value,
    headed as in ``[columns]``) while the cells fit the palette, else the first axis's
    value alone, so the seeds of one cell share a colour and no two cells do."""
    titles = {key_field(k): t for t, k in sweep.spec.columns.items()}
    axes = sweep.axes()
    # The first axis's label names (a [zip] axis has one per key).
    first = {k for labels, _ in axes[0][1] for k in labels} if axes else set()
    every = len({c.group for c in cells}) <= len(PALETTE)
    colours = _colours()
    by_label: dict[str, str] = {}
    out: dict[str, tuple[str, str]] = {}
    for c in cells:
        shown = {k: v for k, v in c.labels.items() if every or k in first}
        # A lone axis without a [columns] heading is its values ("Low", "SineCos").
        label = ", ".join(f"{titles[k]} {v}" if k in titles else
                          (v if len(shown) == 1 else f"{k} {v}")
                          for k, v in shown.items()) or sweep.label
        if label not in by_label:
            by_label[label] = next(colours)
        out[c.name] = (label, by_label[label])
    return out


PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")


def _colours() -> Iterator[str]:
    return itertools.cycle(PALETTE)

