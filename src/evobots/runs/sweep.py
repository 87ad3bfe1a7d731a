"""Sweeps: a grid of configs × seeds, run by an executor (one after the other here, or on a
Ray cluster), recorded in a results database and summarised as the thesis's tables (seed
002, chapter 4) and one overlaid fitness plot.

A sweep is a TOML file (the named ones ship in ``evobots/sweeps/``)::

    description = "Seed 002, 4.2: the node function sets"
    base = "quadruped-cgp"             # a preset or a config file
    seeds = 3                          # seeds 1..3 (or a list of seeds)
    name = "{functions}Func{seed:02d}" # each run's name (axis labels and the seed's number)
    baseline = "Basic"                 # drawn dotted in the plot, as the thesis does
    [set]                              # overrides for every run
    "fitness.measure" = "distance"
    [axes.functions]                   # one axis: label -> overrides
    Basic = { "controller.functions" = "basic" }
    SineCos = { "controller.functions" = "sincos" }
    [quick]                            # --quick: small runs that finish in minutes
    "ga.population" = 6

Axes can also be written as plain value lists: ``[grid]`` crosses every listed key's values
with everything else, ``[zip]`` pairs its keys' values position by position (seed 001's
Table 1 pairs population 10/20/30/40 with mutation 0.1/0.2/0.3/0.4) and crosses the pairs
with the rest::

    name = "p{population}-m{mutation_rate}-x{crossover_rate}-{seed:02d}"
    table = "cells"                    # one row per cell: mean best fitness over seeds
    metrics = ["best", "evaluations_to_success"]   # what reports compare (METRICS)
    [grid]
    "ga.crossover_rate" = [0.5, 0.7]
    [zip]
    "ga.population" = [10, 20, 30, 40]
    "ga.mutation_rate" = [0.1, 0.2, 0.3, 0.4]
    [columns]                          # table headings -> the key each shows
    "Population Size" = "ga.population"
    [[plots]]                          # mean best fitness (95% CI) against x, a line per value
    x = "ga.population"
    lines = "ga.mutation_rate"

A listed key's value is named in ``name`` by the key's last part (``population``). A cell
(every seed of one grid point) is named by :attr:`Cell.cell_label`.

Runs live in ``OUT/<name>/``, each a normal run directory. Running a sweep again skips the
finished runs, resumes the unfinished ones and starts the missing ones, so a killed sweep
goes on where it stopped. ``table.md`` and ``table.csv`` hold one row per run (Run, Max
Fitness, and the Note with the champion's cheat labels), or with ``table = "cells"`` one row
per cell (its ``columns``, the average best fitness over the seeds with its 95% t interval,
and the labels its champions got); ``fitness.png`` shows the best fitness of every run per
generation, and each ``[[plots]]`` entry one more figure.

Before the first run, ``OUT/sweep.json`` says what the sweep is and which run is which cell
(for reports). Every run is a row of the results database (``OUT/results.db``, or ``--db``;
see runs/db.py and docs/results.md), which the driver alone writes: pending, running (with
a heartbeat), finished or failed. A run that raises is recorded failed with its one-line
error while the others go on (its Note in table.md reads "failed: <error>"), and the next
sweep retries it.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import socket
import string
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import build_config, describe_error, read_text
from ..errors import UserError
from .results import RunRow, summarise
from .store import RunStore, atomic_write_text

Overrides = dict[str, Any]


class PlotSpec(BaseModel):
    """One ``[[plots]]`` entry: mean best fitness over seeds against ``x``, one line per
    value of ``lines``."""

    model_config = ConfigDict(extra="forbid")

    x: str
    lines: str | None = None
    title: str = ""
    file: str | None = None

    def filename(self) -> str:
        return self.file or f"fitness-vs-{_field(self.x).replace('_', '-')}.png"


def _field(key: str) -> str:
    """The name field of a listed key: its last dotted part."""
    return key.rsplit(".", 1)[-1]


#: What a sweep file may name in ``metrics`` (what its report compares per cell), and
#: what each is: every one is a number of the run's best.json and of the results
#: database's ``runs`` table.
METRICS = {
    "best": "the champion's fitness (runs.best_fitness)",
    "evaluations": "evaluations the run used (runs.evaluations)",
    "evaluations_to_success": "evaluations until the best fitness first reached "
                              "target_fitness, empty without success (runs.evaluations_to_success)",
    "generations": "generations the run took (runs.generations)",
    "wall_s": "the run's evaluation time in seconds (runs.wall_s)",
}


class SweepFile(BaseModel):
    """The keys of a sweep TOML file."""

    model_config = ConfigDict(extra="forbid")

    description: str = ""
    base: str
    seeds: int | list[int] = Field(3)
    name: str = "{seed:02d}"
    baseline: str | None = None
    set: Overrides = Field(default_factory=dict)
    axes: dict[str, dict[str, Overrides]] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    zip: dict[str, list[Any]] = Field(default_factory=dict)
    quick: Overrides = Field(default_factory=dict)
    table: Literal["runs", "cells"] = "runs"
    columns: dict[str, str] = Field(default_factory=dict)
    plots: list[PlotSpec] = Field(default_factory=list)
    metrics: list[str] = Field(default_factory=lambda: ["best"])

    @field_validator("metrics")
    @classmethod
    def _metrics(cls, v: list[str]) -> list[str]:
        for i, m in enumerate(v):
            if m not in METRICS:
                raise ValueError(f"metrics[{i}] = {m!r}: must be one of {', '.join(METRICS)}")
        if len(set(v)) != len(v):
            raise ValueError("metrics: each metric once")
        return v

    @model_validator(mode="after")
    def _lists(self) -> SweepFile:
        for part in ("grid", "zip"):
            for key, values in getattr(self, part).items():
                if not values:
                    raise ValueError(f"{part}.{key}: give at least one value")
                if _field(key) in self.axes:
                    raise ValueError(f"{part}.{key}: its name field {_field(key)!r} is also "
                                     "an axis")
        lengths = {k: len(v) for k, v in self.zip.items()}
        if len(set(lengths.values())) > 1:
            k0, k1 = sorted(lengths, key=lengths.__getitem__)[::len(lengths) - 1]
            raise ValueError(f"zip: every key needs as many values: {k0} has "
                             f"{lengths[k0]}, {k1} has {lengths[k1]}")
        both = set(self.grid) & set(self.zip)
        if both:
            raise ValueError(f"grid and zip both list {sorted(both)[0]!r}")
        known = set(self.grid) | set(self.zip) | set(self.set) | {
            k for values in self.axes.values() for o in values.values() for k in o}
        for heading, key in self.columns.items():
            if key not in known:
                raise ValueError(f"columns.{heading} = {key!r}: no axis or [set] key")
        for i, plot in enumerate(self.plots):
            for what in ("x", "lines"):
                key = getattr(plot, what)
                if key is not None and key not in known:
                    raise ValueError(f"plots[{i}].{what} = {key!r}: no axis or [set] key")
        return self

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: int | list[int]) -> int | list[int]:
        if isinstance(v, int) and not 1 <= v <= 10_000:
            raise ValueError(f"seeds = {v}: must be in [1, 10000]")
        if isinstance(v, list) and (not v or len(set(v)) != len(v) or min(v) < 0):
            raise ValueError("seeds: a list of distinct seeds >= 0")
        return v

    @field_validator("axes")
    @classmethod
    def _axes(cls, v: dict[str, dict[str, Overrides]]) -> dict[str, dict[str, Overrides]]:
        for axis, values in v.items():
            if not values:
                raise ValueError(f"axes.{axis}: give at least one value")
        return v


@dataclass(frozen=True)
class Cell:
    """One run of a sweep."""

    name: str
    seed: int
    labels: dict[str, str]
    overrides: Overrides

    #: The sweep's ``name`` template: the order of the labels in :attr:`cell_label`.
    template: str = ""

    @property
    def group(self) -> tuple[tuple[str, str], ...]:
        """The cell's place in the grid, whatever its seed."""
        return tuple(sorted(self.labels.items()))

    @property
    def cell_label(self) -> str:
        """The cell's name, the same for every seed: the one label's value ("Basic"), or
        every label as ``key=value`` in the order the run name shows them
        ("population=10, mutation_rate=0.1, crossover_rate=0.5"); "all" without axes."""
        if not self.labels:
            return "all"
        if len(self.labels) == 1:
            return next(iter(self.labels.values()))
        named = [f for _, f, _, _ in string.Formatter().parse(self.template) if f]
        order = sorted(self.labels, key=lambda k: named.index(k) if k in named else len(named))
        return ", ".join(f"{k}={self.labels[k]}" for k in order)


@dataclass
class Sweep:
    """A parsed sweep: what to run, and where its file came from (for messages)."""

    spec: SweepFile
    source: str
    label: str
    #: The sweep file's text, as read (kept in the results database).
    text: str = ""

    def seed_list(self, count: int | None = None) -> list[int]:
        seeds = self.spec.seeds
        listed = list(range(1, seeds + 1)) if isinstance(seeds, int) else list(seeds)
        if count is not None:
            listed = list(range(1, count + 1))
        return listed

    def axes(self) -> list[tuple[str, list[tuple[dict[str, str], Overrides]]]]:
        """Every axis as (name, [(labels, overrides) per value]): the labelled ``axes``, one
        per ``grid`` key, and the ``zip`` keys as one axis of paired values."""
        out = [(axis, [({axis: label}, sets) for label, sets in values.items()])
               for axis, values in self.spec.axes.items()]
        for key, values in self.spec.grid.items():
            out.append((_field(key), [({_field(key): _label(v)}, {key: v}) for v in values]))
        if self.spec.zip:
            keys = list(self.spec.zip)
            n = len(self.spec.zip[keys[0]])
            out.append(("zip", [({_field(k): _label(self.spec.zip[k][i]) for k in keys},
                                 {k: self.spec.zip[k][i] for k in keys}) for i in range(n)]))
        return out

    def cells(self, seeds: int | None = None, quick: bool = False) -> list[Cell]:
        out = []
        for combo in itertools.product(*[values for _, values in self.axes()]):
            labels: dict[str, str] = {}
            over: Overrides = dict(self.spec.set)
            for lab, sets in combo:
                labels |= lab
                over |= sets
            if quick:
                over |= self.spec.quick
            for seed in self.seed_list(seeds):
                out.append(Cell(self._name(labels, seed), seed, labels, over,
                                self.spec.name))
        seen: set[str] = set()
        for c in out:
            if c.name in seen:
                raise UserError(f"{self.source}: name = {self.spec.name!r} gives two runs "
                                f"the name {c.name!r}; put every axis and the seed in it")
            seen.add(c.name)
        return out

    def _name(self, labels: dict[str, str], seed: int) -> str:
        try:
            name = self.spec.name.format(seed=seed, **labels)
        except (KeyError, IndexError, ValueError) as e:
            fields = ", ".join(["seed", *labels]) or "seed"
            raise UserError(f"{self.source}: name = {self.spec.name!r}: {e!s} (fields: "
                            f"{fields})") from None
        if not name or "/" in name or name in (".", ".."):
            raise UserError(f"{self.source}: name = {self.spec.name!r} gives the run name "
                            f"{name!r}, not a folder name")
        return name


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


# ---------------------------------------------------------------------------- loading
def sweep_names() -> list[str]:
    files = resources.files("evobots") / "sweeps"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def load_sweep(spec: str) -> Sweep:
    """A named sweep or a sweep TOML file; one-line errors naming the file and key."""
    path = Path(spec)
    if spec.endswith(".toml") or path.exists():
        if path.is_dir():
            raise UserError(f"{spec}: is a folder, not a sweep file")
        if not path.is_file():
            raise UserError(f"{spec}: no such sweep file")
        text, source, label = read_text(path), str(path), path.stem
    else:
        f = resources.files("evobots") / "sweeps" / f"{spec}.toml"
        if not f.is_file():
            raise UserError(f"unknown sweep {spec!r}: choose one of {', '.join(sweep_names())} "
                            "or give a .toml file")
        text, source, label = f.read_text(), f"sweep {spec}", spec
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserError(f"{source}: invalid TOML: {e}") from None
    try:
        parsed = SweepFile.model_validate(data)
    except ValidationError as err:
        _, msg = describe_error(err, SweepFile)
        raise UserError(f"{source}: {msg}") from None
    return Sweep(parsed, source, label, text)


# ---------------------------------------------------------------------------- running
Report = Callable[[str], None]

#: The sweep's identity in a results database (see runs/db.py), kept in its folder.
SWEEP_ID_FILE = "sweep-id.json"


@dataclass
class SweepResult:
    """What a sweep did: its outputs, and the runs that failed (name -> one-line error)."""

    out: Path
    outputs: list[Path]
    runs: int
    failed: dict[str, str]
    #: Runs another live driver holds (left alone).
    elsewhere: list[str]
    db: str


def sweep_record(sweep: Sweep, cells: list[Cell]) -> dict[str, Any]:
    """OUT/sweep.json: what the sweep is and which run is which cell, for reports."""
    return {
        "label": sweep.label,
        "description": sweep.spec.description,
        "source": sweep.source,
        "base": sweep.spec.base,
        "metrics": list(sweep.spec.metrics),
        "cells": [{"run": c.name, "cell": c.cell_label, "labels": c.labels,
                   "overrides": c.overrides, "seed": c.seed} for c in cells],
    }


def sweep_identity(out: Path, db: str | None = None) -> str:
    """The sweep's UUID, made on its first run and kept in OUT/sweep-id.json with the
    ``--db`` it last used (password hidden), so ``--status DIR`` finds both."""
    import uuid

    from .db import shown_url

    path = out / SWEEP_ID_FILE
    record: dict[str, Any] = {}
    if path.exists():
        try:
            record = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            raise UserError(f"{path}: unreadable; it names this sweep in its results "
                            "database (remove it to start a new sweep record)") from None
    ident = str(record.get("id") or uuid.uuid4())
    shown = shown_url(db) if db else None
    if record.get("id") != ident or record.get("db") != shown:
        atomic_write_text(path, json.dumps({"id": ident, "db": shown}, indent=2) + "\n")
    return ident


def run_sweep(sweep: Sweep, out: Path, *, seeds: int | None = None, quick: bool = False,
              workers: int | None = None, report: Report | None = None,
              executor: str = "local", address: str | None = None,
              db: str | None = None) -> list[Path]:
    """Run every cell (skipping finished runs), then write the table and the plot.
    :func:`execute_sweep` does the same and also says which runs failed."""
    return execute_sweep(sweep, out, seeds=seeds, quick=quick, workers=workers,
                         report=report, executor=executor, address=address, db=db).outputs


def execute_sweep(sweep: Sweep, out: Path, *, seeds: int | None = None, quick: bool = False,
                  workers: int | None = None, report: Report | None = None,
                  executor: str = "local", address: str | None = None,
                  db: str | None = None) -> SweepResult:
    """Run every cell × seed through ``executor``, recording each run in the results
    database ``db`` (default OUT/results.db): finished runs are skipped, unfinished and
    stale ones resumed from their checkpoints, and a run that raises is recorded failed
    while the others go on."""
    from ..registry import EXECUTORS, parts_of
    from .db import Heartbeat, ResultsDB, database_url, read_run
    from .executors import RunJob, RunOutcome, unpack_run

    cells = sweep.cells(seeds, quick)
    # Every cell's config is checked before the first run starts: a typo in the last axis
    # value must not cost the hours the first runs take.
    configs = {}
    for c in cells:
        configs[c.name] = build_config(sweep.spec.base, seed=c.seed, overrides=c.overrides,
                                       overrides_from=f"{sweep.source}: run {c.name}")
    url = database_url(db, out)
    say = report or (lambda text: None)
    # The executor and the database before anything is written: a bad --address or an
    # unreachable --db is one line, with nothing left behind.
    runner = EXECUTORS.get(executor)(address=address, workers=workers)
    try:
        out.mkdir(parents=True, exist_ok=True)
        results = ResultsDB(url, writer=True)
    except BaseException:
        runner.close()
        raise
    try:
        atomic_write_text(out / "sweep.json",
                          json.dumps(sweep_record(sweep, cells), indent=2) + "\n")
        sweep_id = results.ensure_sweep(
            sweep_identity(out, db), name=sweep.label, description=sweep.spec.description,
            source=sweep.source, spec=sweep.text or sweep.spec.model_dump_json(),
            base=sweep.spec.base, metrics=sweep.spec.metrics, out=out)
        ids = results.ensure_runs(sweep_id, cells)
        states = {s.name: s for s in results.states(sweep_id)}
        with results.begin() as conn:
            stale_before = results.stale_before(conn)
        host = socket.gethostname()
        index = {c.name: i for i, c in enumerate(cells, 1)}
        jobs: list[RunJob] = []
        elsewhere: list[str] = []
        for c in cells:
            run_dir = out / c.name
            store = RunStore(run_dir)
            head = f"[{index[c.name]}/{len(cells)}] {c.name}"
            state = states[c.name]
            if store.best.exists():
                say(f"{head}: finished before, skipped")
                if state.status != "finished":
                    # Finished without the database knowing (a driver killed between
                    # best.json and its write, or a new --db): the run directory decides.
                    results.record(ids[c.name], status="finished", error=None,
                                   host=state.host, started=None,
                                   finished=store.best.stat().st_mtime,
                                   data=read_run(run_dir))
                continue
            if state.status == "running" and (state.heartbeat or 0) >= stale_before:
                say(f"{head}: another sweep process ({state.host}) holds it, left alone")
                elsewhere.append(c.name)
                continue
            config, preset = configs[c.name]
            jobs.append(RunJob(name=c.name, run_dir=str(run_dir.resolve()),
                               config=config.model_dump(mode="json"),
                               parts=parts_of(config.parts()), preset=preset,
                               workers=workers, resume=store.checkpoint.exists()))
        failed: dict[str, str] = {}
        by_name = {j.name: j for j in jobs}

        def done(outcome: RunOutcome) -> None:
            job = by_name[outcome.name]
            head = f"[{index[job.name]}/{len(cells)}] {job.name}"
            status, error = outcome.status, outcome.error
            try:
                if outcome.files is not None:
                    unpack_run(outcome.files, Path(job.run_dir))
                data = read_run(Path(job.run_dir))
            except (UserError, OSError, ValueError) as e:
                from .executors import error_line

                status, error = "failed", f"cannot read the run's files: {error_line(e)}"
                data = read_run(Path(job.run_dir))
            if status == "finished" and data.best is None:
                status, error = "failed", "the run ended without writing best.json"
            results.record(ids[job.name], status=status, error=error, host=outcome.host,
                           started=outcome.started, finished=outcome.finished, data=data)
            heart.discard(ids[job.name])
            if status == "failed":
                failed[job.name] = error or "failed"
                say(f"{head}: failed: {error}")
            else:
                fitness = (data.best or {}).get("fitness")
                shown = f"{fitness:.6g}" if isinstance(fitness, int | float) else str(fitness)
                say(f"{head}: best fitness {shown}")

        def start(job: RunJob) -> bool:
            head = f"[{index[job.name]}/{len(cells)}] {job.name}"
            if not results.claim(ids[job.name], host):
                say(f"{head}: another sweep process holds it, left alone")
                elsewhere.append(job.name)
                return False
            heart.add(ids[job.name])
            say(f"{head}: {'resuming' if job.resume else 'running'}")
            return True

        with Heartbeat(results, warn=say) as heart:
            try:
                if jobs:
                    runner.run(jobs, done, start)
            finally:
                # Stopped (Ctrl-C, an error of the driver): what it held is pending again.
                results.release(heart.held())
    finally:
        try:
            runner.close()
        finally:
            results.close()
    outputs = write_outputs(sweep, out, cells, failed)
    return SweepResult(out, outputs, len(cells), failed, elsewhere, url)


def write_outputs(sweep: Sweep, out: Path, cells: list[Cell],
                  failed: dict[str, str] | None = None) -> list[Path]:
    """table.md, table.csv, fitness.png and the [[plots]]; a failed run's Note is
    "failed: <error>" and it counts in no cell's average."""
    failed = failed or {}
    rows = [summarise(out / c.name, out) for c in cells]
    rows = [replace(r, note=f"failed: {failed[c.name]}") if c.name in failed else r
            for c, r in zip(cells, rows, strict=True)]
    md, text = out / "table.md", out / "table.csv"
    if sweep.spec.table == "cells":
        groups = cell_groups(cells, rows)
        md.write_text(cells_markdown(sweep, groups))
        text.write_text(cells_csv(sweep, groups))
    else:
        md.write_text(table_markdown(sweep, rows))
        text.write_text(table_csv(rows))
    plots = [plot_against(sweep, p, cell_groups(cells, rows), out) for p in sweep.spec.plots]
    return [md, text, plot_sweep(sweep, out, cells), *plots]


def _failed(row: RunRow) -> bool:
    return row.note.startswith("failed: ")


@dataclass
class Group:
    """The runs of one cell (every seed)."""

    cell: Cell
    rows: list[RunRow]

    def value(self, key: str) -> Any:
        return self.cell.overrides.get(key)

    def stats(self) -> tuple[float, float, float]:
        """Mean best fitness over the seeds and its 95% t interval (the mean twice when
        there is a single seed)."""
        import numpy as np

        f = np.array([r.fitness for r in self.rows if not _failed(r)], dtype=np.float64)
        f = f[np.isfinite(f)]
        if len(f) == 0:
            return math.nan, math.nan, math.nan
        mean = float(f.mean())
        if len(f) < 2:
            return mean, mean, mean
        from scipy import stats

        half = float(stats.t.ppf(0.975, len(f) - 1) * f.std(ddof=1) / math.sqrt(len(f)))
        return mean, mean - half, mean + half

    def note(self) -> str:
        labels = sorted({lb.strip() for r in self.rows if not _failed(r)
                         for lb in r.note.split(",") if lb.strip()})
        n = sum(map(_failed, self.rows))
        return ", ".join([*labels, *([f"{n} failed"] if n else [])])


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


def cells_markdown(sweep: Sweep, groups: list[Group]) -> str:
    """One row per cell: its columns, the average best fitness over the seeds with its 95%
    interval, the seeds, and the labels of its champions."""
    cols = _columns(sweep, groups)
    heads = [*cols, "Average Best Fitness", "95% CI", "Seeds", "Note"]
    lines = [f"# {sweep.spec.description or sweep.label}", "",
             "| " + " | ".join(heads) + " |",
             "|" + "---:|" * (len(heads) - 1) + "---|"]
    for g in groups:
        mean, lo, hi = g.stats()
        vals = [_label(g.value(k)) for k in cols.values()]
        lines.append("| " + " | ".join([*vals, f"{mean:.4g}", f"[{lo:.4g}, {hi:.4g}]",
                                        str(len(g.rows)), g.note()]) + " |")
    return "\n".join(lines) + "\n"


def cells_csv(sweep: Sweep, groups: list[Group]) -> str:
    cols = _columns(sweep, groups)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*cols, "Average Best Fitness", "CI Low", "CI High", "Seeds", "Note"])
    for g in groups:
        mean, lo, hi = g.stats()
        w.writerow([*(g.value(k) for k in cols.values()), repr(mean), repr(lo), repr(hi),
                    len(g.rows), g.note()])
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
        label = f"{_field(plot.lines)} = {_label(key)}" if plot.lines else None
        ax.errorbar(xs, ys, yerr=err, color=next(colours), marker="o", ms=4, lw=1.3,
                    capsize=3, label=label)
    ax.set_xlabel(_field(plot.x).replace("_", " "))
    ax.set_ylabel("average best fitness (95% CI)")
    ax.set_title(plot.title or sweep.spec.description or sweep.label, fontsize=9)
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


def plot_sweep(sweep: Sweep, out: Path, cells: list[Cell]) -> Path:
    """Each run's best fitness per generation; one colour per first-axis value, the
    baseline's runs dotted (seed 002's comparison lines)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), dpi=110)
    ax = fig.subplots()
    first = next(iter(sweep.spec.axes), None)
    colours = _colours()
    by_label: dict[str, str] = {}
    for c in cells:
        try:
            rows = RunStore(out / c.name).read_history()
        except UserError:
            continue  # a run that failed before its first generation has no curve to draw
        label = c.labels[first] if first else sweep.label
        new = label not in by_label
        colour = by_label.setdefault(label, next(colours))
        dotted = sweep.spec.baseline is not None and label == sweep.spec.baseline
        ax.plot([r["generation"] for r in rows], [r["best"] for r in rows], color=colour,
                lw=1.2, ls=":" if dotted else "-", label=label if new else None)
    ax.set_xlabel("generation")
    ax.set_ylabel("max fitness")
    ax.set_title(sweep.spec.description or sweep.label, fontsize=9)
    ax.grid(alpha=0.25)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = out / "fitness.png"
    fig.savefig(path)
    return path


def _colours() -> Iterator[str]:
    return itertools.cycle(["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                            "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"])


def default_out(label: str, quick: bool) -> Path:
    safe = "".join(ch if ch in string.ascii_letters + string.digits + "-_." else "_"
                   for ch in label)
    return Path("runs") / "sweeps" / (f"{safe}-quick" if quick else safe)
