"""A sweep or run folder read into what a report shows: cells of runs, each run's status,
best fitness, best-so-far curve and media files, and each cell's summary statistics.

A sweep folder lists its runs and their cells in ``sweep.json`` (written by ``evobots
sweep``); a folder of runs without one (an older sweep, or runs copied together) is
grouped by config: runs whose config.toml differ only in the seed form one cell. A run that
did not finish is kept with its status, so a report can say which seeds are missing; the
statistics use the finished runs only.
"""

from __future__ import annotations

import csv
import io
import json
import math
import zipfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..runs.results import find_runs
from ..runs.store import RunStore
from ..runs.summary import read_run_summary
from . import stats
from .sweep_db import db_status

#: A run's media, first found wins: stills, videos, CGP diagrams, exported code.
STILLS = ("champion.png", "path.png")
VIDEOS = ("champion.mp4", "champion.gif", "replay.mp4", "replay.gif", "path.gif")
DIAGRAMS = ("cgp.svg", "cgp.png")
CODE = ("controller.c", "controller.py", "best.lasm")
FINISHED = "finished"
#: Where in best.json each metric a sweep may compare is (sweep.json's ``metrics``).
METRIC_KEYS: dict[str, tuple[str, ...]] = {
    "best": ("fitness",), "evaluations": ("evaluations",),
    "evaluations_to_success": ("evaluations_to_success",),
    "generations": ("generations",), "wall_s": ("wall_s",),
    "coverage": ("coverage",), "qd_score": ("qd_score",), "archive_size": ("archive_size",),
    "symmetry": ("info", "symmetry", "score"),
    # The champion on held-out worlds (terrain.test_terrains): their mean and worst.
    "test": ("test", "mean"), "test_worst": ("test", "worst"),
    # The champion across the reality gap (robustness.test_samples): its transfer score.
    "transfer": ("robustness", "transfer"),
}


def _metric(best: Mapping[str, Any], path: tuple[str, ...]) -> float:
    """The number at ``path`` in best.json, NaN where there is none."""
    v: Any = best
    for key in path:
        v = v.get(key) if isinstance(v, Mapping) else None
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan


@dataclass(frozen=True)
class Elite:
    """One elite of a map's gallery: its number (``--elite N``), fitness, measures,
    labels and media."""

    number: int
    fitness: float
    measures: tuple[float, ...]
    labels: tuple[str, ...]
    still: Path | None = None
    video: Path | None = None


@dataclass(frozen=True)
class MapData:
    """A QD run's map: its size, picture and gallery, and a damage recovery's plot."""

    elites: int
    cells: int
    measure_names: tuple[str, ...]
    #: How many elites carry any label (cheats, falls).
    labelled: int
    picture: Path | None = None
    gallery: tuple[Elite, ...] = ()
    adapt_plot: Path | None = None


@dataclass(frozen=True)
class Media:
    """The files a run directory has for people to look at (None: not there)."""

    still: Path | None = None
    video: Path | None = None
    diagram: Path | None = None
    fitness_plot: Path | None = None
    code: tuple[Path, ...] = ()
    #: A quality-diversity run's map (None for the others).
    map: MapData | None = None
    #: ``evobots robustness``'s figure and its engines' numbers (robustness.json).
    robustness: Path | None = None
    transfer: tuple[dict[str, Any], ...] = ()


@dataclass(frozen=True)
class RunData:
    """One run as a report shows it."""

    name: str
    path: Path
    seed: int | None
    #: "finished", or why not: "unfinished", "not started", "failed", a damaged file...
    status: str
    fitness: float
    generations: int
    evaluations: int
    #: The champion's cheat labels; None where the environment labels nothing (OneMax).
    labels: tuple[str, ...] | None = None
    target: float | None = None
    evaluations_to_success: int | None = None
    stop_reason: str = ""
    preset: str = ""
    error: str = ""
    curve: np.ndarray = field(default_factory=lambda: np.zeros(0))
    media: Media = field(default_factory=Media)
    #: best.json's numbers by metric name (only for finished runs; NaN where missing).
    metrics: Mapping[str, float] = field(default_factory=dict)

    @property
    def finished(self) -> bool:
        return self.status == FINISHED

    @property
    def success(self) -> bool | None:
        """Whether the run reached its target fitness (None: no target, or unfinished)."""
        if self.target is None or not self.finished:
            return None
        return self.evaluations_to_success is not None or self.fitness >= self.target


@dataclass(frozen=True)
class CellData:
    """The runs of one cell of a sweep (one per seed)."""

    label: str
    labels: Mapping[str, str]
    runs: tuple[RunData, ...]

    def fitness(self) -> np.ndarray:
        """The best fitness of each finished run."""
        return np.array([r.fitness for r in self.runs if r.finished], dtype=np.float64)

    def metric(self, name: str) -> np.ndarray:
        """A metric of each finished run that has it."""
        values = np.array([r.metrics.get(name, math.nan) for r in self.runs if r.finished],
                          dtype=np.float64)
        return values[np.isfinite(values)]

    def champion(self) -> RunData | None:
        """The finished run with the highest best fitness."""
        done = [r for r in self.runs if r.finished and math.isfinite(r.fitness)]
        return max(done, key=lambda r: r.fitness) if done else None


@dataclass(frozen=True)
class SweepData:
    path: Path
    label: str
    description: str
    base: str
    cells: tuple[CellData, ...]
    #: What the sweep compares per cell besides the best fitness (sweep.json's metrics).
    metrics: tuple[str, ...] = ("best",)

    def not_finished(self) -> list[tuple[CellData, RunData]]:
        return [(c, r) for c in self.cells for r in c.runs if not r.finished]


@dataclass(frozen=True)
class CellSummary:
    """A cell's row of the summary table."""

    label: str
    finished: int
    runs: int
    mean: float
    median: float
    best: float
    ci_low: float
    ci_high: float
    #: Successful runs / finished runs, where the environment has a target fitness.
    success_rate: float | None
    #: The median evaluations to success over the successful runs.
    evaluations_to_success: float | None
    champion: str


@dataclass(frozen=True)
class MetricSummary:
    """A cell's row of a metric's table: its finished runs that have the metric."""

    label: str
    n: int
    mean: float
    median: float
    low: float
    high: float
    ci_low: float
    ci_high: float


# ---------------------------------------------------------------------------- reading
def folder_kind(path: Path) -> str:
    """"run" or "sweep"; a one-line UserError naming a folder that is neither."""
    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such folder")
    if not path.is_dir():
        raise UserError(f"{path}: is a file, not a run or sweep folder")
    if (path / "history.csv").exists():
        return "run"
    if (path / "sweep.json").exists() or any(path.rglob("history.csv")):
        return "sweep"
    raise UserError(f"{path}: neither a run directory (no history.csv) nor a sweep folder "
                    "(no sweep.json, no runs below it)")


def _media(root: Path) -> Media:
    def first(names: Iterable[str]) -> Path | None:
        return next((root / n for n in names if (root / n).is_file()), None)

    return Media(first(STILLS), first(VIDEOS), first(DIAGRAMS), first(["fitness.png"]),
                 tuple(root / n for n in CODE if (root / n).is_file()), _map(root),
                 first(["robustness.png"]), _transfer(root))


def _transfer(root: Path) -> tuple[dict[str, Any], ...]:
    """Each engine's row of robustness.json (nominal, median, 10th percentile, worst,
    transfer), none where it is missing or damaged."""
    try:
        data = json.loads((root / "robustness.json").read_text())
        rows = tuple({k: e[k] for k in ("engine", "nominal", "median", "p10", "worst",
                                         "transfer")} for e in data["engines"])
        return rows if all(isinstance(r["engine"], str) for r in rows) else ()
    except (OSError, ValueError, KeyError, TypeError):
        return ()


def _map(root: Path) -> MapData | None:
    """The map of a QD run directory (archive.npz: data, read without pickles), with the
    gallery's files under elites/; None without one or where it cannot be read."""
    try:
        with np.load(root / "archive.npz", allow_pickle=False) as z:
            a = {k: z[k] for k in ("fitness", "measures", "cells", "measure_names",
                                   "labels", "label_names") if k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, KeyError):
        return None
    if "fitness" not in a or "cells" not in a:
        return None
    n = len(a["fitness"])
    labels = np.asarray(a.get("labels", np.zeros((n, 0))), dtype=bool).reshape(n, -1)
    names = [str(x) for x in a.get("label_names", [])]
    gallery = []
    for still in sorted((root / "elites").glob("elite-*.png"),
                        key=lambda p: int(p.stem.partition("-")[2] or 0)):
        number = still.stem.partition("-")[2]
        if not number.isdigit() or int(number) >= n:
            continue
        k = int(number)
        video = next((still.with_suffix(s) for s in (".mp4", ".gif")
                      if still.with_suffix(s).is_file()), None)
        gallery.append(Elite(k, float(a["fitness"][k]),
                             tuple(float(v) for v in np.ravel(a["measures"][k])),
                             tuple(nm for nm, on in zip(names, labels[k], strict=False) if on),
                             still, video))
    adapt = root / "adapt.png"
    picture = root / "archive.png"
    return MapData(n, int(a["cells"]), tuple(str(x) for x in a.get("measure_names", [])),
                   int(labels.any(axis=1).sum()) if labels.size else 0,
                   picture if picture.is_file() else None, tuple(gallery),
                   adapt if adapt.is_file() else None)


def load_run(run_dir: Path, name: str | None = None, root: Path | None = None,
             db: Mapping[str, tuple[str, str]] | None = None) -> RunData:
    """A run directory as report data; a missing or damaged one still gives its row."""
    run_dir = Path(run_dir)
    label = name or run_dir.name
    # Without best.json the run directory cannot say a run failed; the database can (a
    # run that raised, a worker that died). Only best.json makes a run finished.
    told = (db or {}).get(label)
    told = told if told and told[0] != FINISHED else None
    if not run_dir.is_dir():
        status, error = told or ("not started", "")
        return RunData(label, run_dir, None, status, math.nan, 0, 0, error=error)
    summary = read_run_summary(run_dir, root)
    best: Mapping[str, Any] = summary.best or {}
    # The summary's note says why a run without a readable best.json is not finished.
    status, error = (FINISHED, "") if best else told or (summary.note or "unfinished", "")
    curve = np.array([h["best_ever"] for h in summary.history], dtype=np.float64)
    info = best.get("info")
    info = info if isinstance(info, dict) else {}
    labels = (tuple(str(x) for x in info["labels"])
              if isinstance(info.get("labels"), list) else None)
    ets = best.get("evaluations_to_success")
    metrics = {m: _metric(best, path) for m, path in METRIC_KEYS.items()} if best else {}
    return RunData(
        name=label, path=run_dir, seed=summary.seed, status=status,
        fitness=summary.fitness if status == FINISHED else (
            float(curve.max()) if len(curve) else math.nan),
        generations=summary.generations, evaluations=summary.evaluations, labels=labels,
        target=summary.target,
        evaluations_to_success=int(ets) if isinstance(ets, int | float) else None,
        stop_reason=str(best.get("stop_reason") or ""), preset=summary.preset, error=error,
        curve=curve, media=_media(run_dir), metrics=metrics)


def load_sweep_dir(path: Path) -> SweepData:
    """A sweep folder: from its sweep.json, or its runs grouped by config."""
    path = Path(path)
    index = path / "sweep.json"
    db = db_status(path)
    if not index.exists():
        return _grouped(path, db)
    try:
        meta = json.loads(index.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, OSError) as e:
        raise UserError(f"{index}: unreadable ({e})".splitlines()[0]) from None
    if not isinstance(meta, dict) or not isinstance(meta.get("cells"), list):
        raise UserError(f"{index}: no list of cells")
    cells: dict[str, tuple[dict[str, str], list[RunData]]] = {}
    for i, entry in enumerate(meta["cells"]):
        if not isinstance(entry, dict) or not isinstance(entry.get("run"), str):
            raise UserError(f"{index}: cells[{i}]: no run name")
        run = entry["run"]
        if not run or "/" in run or run in (".", ".."):
            raise UserError(f"{index}: cells[{i}].run = {run!r}: not a folder name")
        labels = entry.get("labels")
        labels = labels if isinstance(labels, dict) else {}
        cell = str(entry.get("cell") or ", ".join(f"{v}" for v in labels.values())
                   or meta.get("label") or path.name)
        data = load_run(path / run, run, path, db)
        if data.seed is None and isinstance(entry.get("seed"), int):
            data = replace(data, seed=entry["seed"])
        cells.setdefault(cell, ({str(k): str(v) for k, v in labels.items()}, []))[1].append(
            data)
    metrics = meta.get("metrics")
    names = tuple(str(m) for m in metrics) if isinstance(metrics, list) else ("best",)
    return SweepData(path, str(meta.get("label") or path.name),
                     str(meta.get("description") or ""), str(meta.get("base") or ""),
                     tuple(CellData(k, lab, tuple(runs)) for k, (lab, runs) in cells.items()),
                     names)


def _flat(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        if isinstance(v, dict):
            out |= _flat(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def _grouped(path: Path, db: Mapping[str, tuple[str, str]]) -> SweepData:
    """Runs below ``path`` grouped by their config minus the seed."""
    runs = find_runs([path])
    configs = [_flat(RunStore(r).config_data()) for r in runs]
    for c in configs:
        c.pop("seed", None)
    keys = [json.dumps(c, sort_keys=True, default=str) for c in configs]
    varying = sorted({k for c in configs for k in c
                      if len({json.dumps(o.get(k), default=str) for o in configs}) > 1})
    groups: dict[str, tuple[dict[str, str], list[RunData]]] = {}
    for run, config, key in zip(runs, configs, keys, strict=True):
        labels = {k: str(config.get(k, "-")) for k in varying}
        name = str(run.relative_to(path))
        groups.setdefault(key, (labels, []))[1].append(load_run(run, name, path, db))
    cells = []
    for labels, members in groups.values():
        label = ", ".join(f"{k}={v}" for k, v in labels.items()) or path.name
        cells.append(CellData(label, labels, tuple(members)))
    return SweepData(path, path.name, "", "", tuple(cells))


# ---------------------------------------------------------------------------- summaries
def summarise_cell(cell: CellData, seed: int = 0) -> CellSummary:
    """Mean, median, best and the 95% bootstrap CI of the mean best fitness over the
    finished seeds; the success rate and median evaluations to success with a target."""
    f = cell.fitness()
    f = f[np.isfinite(f)]
    lo, hi = stats.bootstrap_ci(f, seed=seed)
    done = [r for r in cell.runs if r.finished]
    with_target = [r for r in done if r.target is not None]
    rate = ets = None
    if with_target:
        wins = [r for r in with_target if r.success]
        rate = len(wins) / len(with_target)
        evals = [r.evaluations_to_success for r in wins if r.evaluations_to_success is not None]
        ets = float(np.median(evals)) if evals else None
    champ = cell.champion()
    nan = math.nan
    return CellSummary(
        cell.label, len(f), len(cell.runs), float(f.mean()) if len(f) else nan,
        float(np.median(f)) if len(f) else nan, float(f.max()) if len(f) else nan, lo, hi,
        rate, ets, champ.name if champ else "")


def comparisons(cells: Iterable[CellData], metric: str = "best") -> list[stats.Comparison]:
    """Every pair of cells: Mann-Whitney U (Holm-corrected) and A12 on best fitness, or on
    another metric."""
    return stats.mann_whitney_holm({c.label: c.fitness() if metric == "best"
                                    else c.metric(metric) for c in cells})


def extra_metrics(data: SweepData) -> list[str]:
    """The metrics the sweep compares besides the best fitness, which every report has."""
    return [m for m in data.metrics if m != "best"]


def summarise_metric(cell: CellData, metric: str, seed: int = 0) -> MetricSummary:
    """Mean, median, range and the 95% bootstrap CI of the mean of a metric (runs without
    it, e.g. evaluations to success of a run that did not succeed, are left out)."""
    v = cell.metric(metric)
    lo, hi = stats.bootstrap_ci(v, seed=seed)
    if not len(v):
        return MetricSummary(cell.label, 0, math.nan, math.nan, math.nan, math.nan, lo, hi)
    return MetricSummary(cell.label, len(v), float(v.mean()), float(np.median(v)),
                         float(v.min()), float(v.max()), lo, hi)


METRIC_HEADS = ["Cell", "Runs", "Mean", "Median", "Min", "Max", "95% CI (mean)"]


def metric_cells(s: MetricSummary) -> list[str]:
    return [s.label, str(s.n), number(s.mean), number(s.median), number(s.low),
            number(s.high), f"[{number(s.ci_low)}, {number(s.ci_high)}]"]


def number(x: float | None, digits: int = 4) -> str:
    """A table cell: ``digits`` significant digits, "-" for nothing."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{digits}g}"


SUMMARY_HEADS = ["Cell", "Runs", "Mean", "Median", "Best", "95% CI (mean)", "Success",
                 "Evals to success (median)", "Champion"]


def summary_cells(s: CellSummary) -> list[str]:
    return [s.label, f"{s.finished}/{s.runs}", number(s.mean), number(s.median),
            number(s.best), f"[{number(s.ci_low)}, {number(s.ci_high)}]",
            "-" if s.success_rate is None else f"{100 * s.success_rate:.0f}%",
            number(s.evaluations_to_success, 6), s.champion or "-"]


COMPARISON_HEADS = ["A", "B", "U", "p", "p (Holm)", "A12", "Effect"]


def comparison_cells(c: stats.Comparison) -> list[str]:
    return [c.a, c.b, number(c.u, 6), number(c.p, 3), number(c.p_holm, 3), number(c.a12, 3),
            c.magnitude]


def md_table(heads: Sequence[str], body: Iterable[Sequence[str]]) -> list[str]:
    """A markdown table's lines, a "|" in a cell escaped."""
    return ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads),
            *("| " + " | ".join(x.replace("|", "\\|") for x in r) + " |" for r in body)]


def summary_markdown(data: SweepData, rows: list[CellSummary], pairs: list[stats.Comparison],
                     metric_tests: Mapping[str, list[stats.Comparison]] | None = None,
                     tests_note: str = "") -> str:
    """The summary table, the pairwise tests (after ``tests_note``, what a large sweep left
    out), the other metrics' tables and tests (``metric_tests``, else every pair), and the
    runs that did not finish."""
    lines = [f"# {data.description or data.label}", ""]
    lines += md_table(SUMMARY_HEADS, [summary_cells(s) for s in rows])
    if pairs:
        lines += ["", tests_note] if tests_note else []
        lines += ["", "## Pairwise Mann-Whitney U (two-sided, Holm-corrected), "
                  "Vargha-Delaney A12", ""]
        lines += md_table(COMPARISON_HEADS, [comparison_cells(c) for c in pairs])
    for metric in extra_metrics(data):
        lines += ["", f"## {metric}", ""]
        lines += md_table(METRIC_HEADS, [metric_cells(summarise_metric(c, metric))
                                         for c in data.cells])
        tests = (comparisons(data.cells, metric) if metric_tests is None
                 else metric_tests.get(metric) or [])
        if tests:
            lines += [""] + md_table(COMPARISON_HEADS, [comparison_cells(c) for c in tests])
    missing = data.not_finished()
    if missing:
        lines += ["", "## Runs that did not finish", ""]
        lines += md_table(["Run", "Cell", "Status", "Error"],
                          [[r.name, c.label, r.status, r.error] for c, r in missing])
    return "\n".join(lines) + "\n"


def summary_csv(data: SweepData, rows: list[CellSummary]) -> str:
    """One line per cell, numbers in full precision; each other metric adds its mean,
    median and CI columns (``<metric>_mean``...)."""
    def full(x: float | None) -> str:
        return "" if x is None else repr(x)

    extra = extra_metrics(data)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["cell", "finished", "runs", "mean", "median", "best", "ci_low", "ci_high",
                "success_rate", "evaluations_to_success", "champion",
                *(f"{m}_{x}" for m in extra for x in ("mean", "median", "ci_low", "ci_high"))])
    for cell, s in zip(data.cells, rows, strict=True):
        more = []
        for m in extra:
            ms = summarise_metric(cell, m)
            more += [full(ms.mean), full(ms.median), full(ms.ci_low), full(ms.ci_high)]
        w.writerow([s.label, s.finished, s.runs, full(s.mean), full(s.median), full(s.best),
                    full(s.ci_low), full(s.ci_high), full(s.success_rate),
                    full(s.evaluations_to_success), s.champion, *more])
    return buf.getvalue()
