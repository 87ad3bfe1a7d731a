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
goes on where it stopped; but a run kept (finished, or checkpointed) must have been made
with the config the sweep now gives it, else the sweep is refused in one line naming the
run and its first changed key (:func:`check_runs`). ``OUT`` belongs to one sweep, and is
never a run directory or, without ``force``, a folder of other files (:func:`check_out`).

``table.md`` and ``table.csv`` hold one row per run (Run, Max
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
import re
import socket
import string
import sys
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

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


#: The most runs (cells × seeds) a sweep makes unless told more (``--max-runs``).
MAX_RUNS = 10_000
#: Sweeps of at least this many runs say how far their expansion has got.
PROGRESS_RUNS = 100_000

#: The files a sweep folder holds besides its runs; a [[plots]] file must be none of them.
SWEEP_FILES = ("sweep.json", "sweep-id.json", "table.md", "table.csv", "fitness.png",
               "results.db", "results.db-wal", "results.db-shm", "results.db-journal")
#: What a [[plots]] file may be (matplotlib writes each of these).
PICTURE_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")
#: The longest file name most filesystems take, in bytes.
NAME_BYTES = 255


def _check_plot_file(key: str, file: str) -> None:
    """A [[plots]] file: a new picture's plain name in the sweep folder."""
    if (not file or "/" in file or "\\" in file or "\0" in file or file in (".", "..")
            or file.startswith(".")):
        raise ValueError(f"{key} = {file!r}: give a plain file name (no folders), written "
                         "into the sweep folder")
    if len(file.encode()) > NAME_BYTES:
        raise ValueError(f"{key}: longer than {NAME_BYTES} bytes")
    if file in SWEEP_FILES:
        raise ValueError(f"{key} = {file!r}: the sweep's own file; give another name")
    if not file.lower().endswith(PICTURE_SUFFIXES):
        raise ValueError(f"{key} = {file!r}: not a picture name; end it in "
                         f"{', '.join(PICTURE_SUFFIXES)}")


def check_name_template(name: str) -> None:
    """The ``name`` template's fields: known kinds of field, no indexing, widths a file
    name can hold (a width of 10**8 would make a 100 MB name before any check)."""
    if "\0" in name:
        raise ValueError("name: holds a NUL character, which no file name may")
    try:
        parsed = list(string.Formatter().parse(name))
    except ValueError as e:
        raise ValueError(f"name = {_short(name)}: {e}") from None
    for _, field, spec, _conversion in parsed:
        if field is None:
            continue
        if not field or "[" in field or "." in field or field.isdigit():
            raise ValueError(f"name = {_short(name)}: {{{field}}} is not a field; name the "
                             "seed or an axis, as {seed:02d} or {population}")
        if "{" in (spec or ""):
            raise ValueError(f"name = {_short(name)}: nested fields are not allowed")
        widths = [int(n) for n in re.findall(r"\d+", spec or "")]
        if any(w > NAME_BYTES for w in widths):
            raise ValueError(f"name = {_short(name)}: the field {{{field}}} asks for "
                             f"{max(widths)} characters, more than a file name holds "
                             f"({NAME_BYTES} bytes)")


def _short(text: str, limit: int = 80) -> str:
    """``repr(text)``, cut to ``limit`` characters for a message."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[:limit - 4] + "...'"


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
    seeds: StrictInt | list[StrictInt] = Field(3)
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
        files: dict[str, int] = {}
        for i, plot in enumerate(self.plots):
            for what in ("x", "lines"):
                key = getattr(plot, what)
                if key is not None and key not in known:
                    raise ValueError(f"plots[{i}].{what} = {key!r}: no axis or [set] key")
            if plot.file is not None:
                _check_plot_file(f"plots[{i}].file", plot.file)
            name = plot.filename()
            if name in files:
                raise ValueError(f"plots[{i}]: draws into {name!r}, as plots[{files[name]}] "
                                 "does; give one of them another file")
            files[name] = i
        for part in ("axes", "grid", "zip"):
            for key in getattr(self, part):
                if _field(key) == "seed":
                    raise ValueError(f"{part}.{key}: 'seed' is the run's seed, not an axis; "
                                     "list the seeds in seeds = [...]")
        for part in ("grid", "zip"):
            for key, values in getattr(self, part).items():
                shown: dict[str, Any] = {}
                for v in values:
                    text = _label(v)
                    if text in shown and shown[text] == v:
                        raise ValueError(f"{part}.{key}: lists the value {v!r} twice")
                    if text in shown:
                        raise ValueError(
                            f"{part}.{key}: the values {shown[text]!r} and {v!r} round to the "
                            f"same text {text!r} in run names and cell labels; give values "
                            "that differ in their first 6 digits")
                    shown[text] = v
        check_name_template(self.name)
        if self.baseline is not None:
            first = next(iter(self.axes), None)
            if first is None:
                raise ValueError(f"baseline = {self.baseline!r}: the sweep has no [axes.NAME] "
                                 "whose value it could name")
            if self.baseline not in self.axes[first]:
                raise ValueError(f"baseline = {self.baseline!r}: not a value of the axis "
                                 f"{first} ({', '.join(self.axes[first])})")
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

    def run_count(self, seeds: int | None = None) -> int:
        """How many runs the sweep has (cells × seeds), counted without expanding them."""
        n = len(self.seed_list(seeds))
        for labelled in self.spec.axes.values():
            n *= len(labelled)
        for listed in self.spec.grid.values():
            n *= len(listed)
        if self.spec.zip:
            n *= len(next(iter(self.spec.zip.values())))
        return n

    def cells(self, seeds: int | None = None, quick: bool = False,
              max_runs: int | None = MAX_RUNS) -> list[Cell]:
        """Every run of the sweep; more than ``max_runs`` (None: no limit) is refused
        before any is made."""
        count = self.run_count(seeds)
        if max_runs is not None and count > max_runs:
            raise UserError(f"{self.source}: the sweep has {count:,} runs (cells x seeds), "
                            f"more than the limit of {max_runs:,}; give --max-runs {count} "
                            "to run them all, or fewer values")
        out: list[Cell] = []
        # A sweep this big (only past --max-runs) takes a while to expand: say how far.
        step = count // 10 if count >= PROGRESS_RUNS else 0
        for combo in itertools.product(*[values for _, values in self.axes()]):
            before = len(out) // step if step else 0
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
            if step and (len(out) // step > before or len(out) == count):
                print(f"{self.source}: expanding runs, {len(out):,} of {count:,}",
                      file=sys.stderr, flush=True)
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
        except (KeyError, IndexError, ValueError, TypeError, AttributeError) as e:
            fields = ", ".join(["seed", *labels]) or "seed"
            raise UserError(f"{self.source}: name = {_short(self.spec.name)}: {e!s} "
                            f"(fields: {fields})".replace("\n", " ")) from None
        if not name or "/" in name or "\0" in name or name in (".", ".."):
            raise UserError(f"{self.source}: name = {_short(self.spec.name)} gives the run "
                            f"name {_short(name)}, not a folder name")
        if len(name.encode()) > NAME_BYTES:
            raise UserError(f"{self.source}: name = {_short(self.spec.name)} gives a run name "
                            f"of {len(name.encode())} bytes ({_short(name, 40)}), more than "
                            f"a file name holds ({NAME_BYTES})")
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
    if (source == str(path) and parsed.base.endswith(".toml")
            and not Path(parsed.base).is_absolute()):
        # A config file named in a sweep file is where that file is, wherever it is run from.
        parsed = parsed.model_copy(update={"base": str(path.parent / parsed.base)})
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


def read_sweep_id(path: Path) -> dict[str, Any]:
    """sweep-id.json checked: ``{"id": str, "db": str or null}`` ({} when missing)."""
    record = read_record(path, "the sweep's key in its results database")
    for key in ("id", "db"):
        if record.get(key) is not None and not isinstance(record[key], str):
            raise UserError(f"{path}: {key} = {json.dumps(record[key])}: not a string; the "
                            "file records the sweep's key in its results database (remove "
                            "it to start a new record)")
    return record


def sweep_identity(out: Path, db: str | None = None) -> str:
    """The sweep's UUID, made on its first run and kept in OUT/sweep-id.json with the
    ``--db`` it last used (password hidden), so ``--status DIR`` finds both."""
    import uuid

    from .db import shown_url

    path = out / SWEEP_ID_FILE
    record = read_sweep_id(path)
    ident = str(record.get("id") or uuid.uuid4())
    shown = shown_url(db) if db else None
    if record.get("id") != ident or record.get("db") != shown:
        atomic_write_text(path, json.dumps({"id": ident, "db": shown}, indent=2) + "\n")
    return ident


def run_sweep(sweep: Sweep, out: Path, *, seeds: int | None = None, quick: bool = False,
              workers: int | None = None, report: Report | None = None,
              executor: str = "local", address: str | None = None,
              db: str | None = None, force: bool = False,
              max_runs: int | None = MAX_RUNS, trust: bool = False) -> list[Path]:
    """Run every cell (skipping finished runs), then write the table and the plot.
    :func:`execute_sweep` does the same and also says which runs failed."""
    return execute_sweep(sweep, out, seeds=seeds, quick=quick, workers=workers,
                         report=report, executor=executor, address=address, db=db,
                         force=force, max_runs=max_runs, trust=trust).outputs


# ---------------------------------------------------------------------------- checks
def read_record(path: Path, what: str) -> dict[str, Any]:
    """A JSON object the sweep wrote (sweep.json, sweep-id.json); {} when it is missing,
    a one-line UserError when it is not an object."""
    try:
        data = json.loads(path.read_text())
    except (FileNotFoundError, NotADirectoryError):
        return {}
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        data = None
    if not isinstance(data, dict):
        raise UserError(f"{path}: unreadable or not a JSON object; it records {what} "
                        "(remove it to start a new record)")
    return data


def check_out(sweep: Sweep, out: Path, force: bool = False) -> None:
    """Refuse a folder the sweep must not write into, before anything is written: another
    sweep's folder, a run directory, or a folder of other files (unless ``force``)."""
    if not out.exists():
        return
    flag = f"--out {out}"
    if not out.is_dir():
        raise UserError(f"{flag}: is a file, not a folder")
    record = read_record(out / "sweep.json", "which sweep the folder holds")
    if record:
        label, base = record.get("label"), record.get("base")
        if label != sweep.label:
            raise UserError(f"{flag}: holds the sweep {label!r} (base {base!r}), not "
                            f"{sweep.label!r} (base {sweep.spec.base!r}); a sweep folder "
                            "holds one sweep: give another --out")
        return
    if (out / SWEEP_ID_FILE).exists():
        return  # started (its database record made) before sweep.json was written
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return
    listed = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
    if RunStore(out).is_run() or (out / "history.csv").exists():
        raise UserError(f"{flag}: is a run directory ({listed}); give a new or empty folder "
                        "for the sweep")
    if not force:
        raise UserError(f"{flag}: the folder holds files and no evobots sweep ({listed}); "
                        "give a new or empty folder, or --force to write the sweep's files "
                        "(table.md, table.csv, fitness.png...) among them")


def _comparable(data: dict[str, Any]) -> dict[str, Any]:
    from .runner import UNRESULTED_KEYS

    return {k: v for k, v in data.items() if k not in UNRESULTED_KEYS}


def _shown(v: Any) -> str:
    from .runner import shown_value

    return shown_value(v)


def config_change(run_dir: Path, config: Any) -> str | None:
    """None when the run in ``run_dir`` was made with ``config`` (everything that decides
    its results); else its first changed key, as "KEY is OLD there, the sweep now asks for
    NEW". A run's config.toml is compared as written first (cheap, and nothing of it is
    loaded); only when the text differs is it validated, so that a key added to evobots
    since (with its default) is no change."""
    from ..config import load_run_config, parse_toml, to_toml, validate
    from .runner import config_record, first_change

    path = RunStore(run_dir).config
    want_text = to_toml(config)
    try:
        have_raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        return "config.toml is missing, so nothing says which config it ran"
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return "config.toml is unreadable, so nothing says which config it ran"
    want_raw = tomllib.loads(want_text)
    if _comparable(have_raw) == _comparable(want_raw):
        return None
    try:
        have, have_hash = config_record(load_run_config(path)[0])
        want, want_hash = config_record(validate(parse_toml(want_text, str(path)), str(path)))
    except UserError:
        have, want, have_hash, want_hash = (_comparable(have_raw), _comparable(want_raw),
                                            "", "-")
    if have_hash == want_hash:
        return None
    change = first_change(have, want)
    if change is None:
        return "its config differs"
    return (f"{change[0]} is {_shown(change[1])} there, the sweep now asks for "
            f"{_shown(change[2])}")


def check_runs(sweep: Sweep, out: Path, cells: list[Cell], configs: dict[str, Any],
               quick: bool) -> None:
    """Every run the sweep would skip (finished) or resume (checkpointed) must have been
    made with the config the sweep now gives it; else one line naming the run and its
    first changed key, before anything is written."""
    for c in cells:
        store = RunStore(out / c.name)
        if not (store.best.exists() or store.checkpoint.exists()):
            continue  # nothing kept: the run starts (over) with the config asked for
        if not store.best.exists() and not store.config.is_file():
            continue  # resuming refuses it, and the run is recorded failed with why
        change = config_change(out / c.name, configs[c.name][0])
        if change is None:
            continue
        hint = ""
        if sweep.spec.quick:
            other = build_config(sweep.spec.base, seed=c.seed,
                                 overrides=_quick_toggled(sweep, c, quick),
                                 overrides_from=f"{sweep.source}: run {c.name}")[0]
            if config_change(out / c.name, other) is None:
                hint = (" (it was made without --quick: drop --quick)" if quick
                        else " (it was made with --quick: add --quick)")
        raise UserError(f"{out / c.name}: {change}{hint}; a sweep reuses only runs of its "
                        "own config: undo the edit, or give another --out")


def _quick_toggled(sweep: Sweep, cell: Cell, quick: bool) -> Overrides:
    """The cell's overrides as the other --quick setting gives them."""
    if not quick:
        return cell.overrides | sweep.spec.quick
    plain = next(c for c in sweep.cells(max_runs=None) if c.name == cell.name)
    return plain.overrides


def _new_folders(out: Path) -> list[Path]:
    """The folders ``out.mkdir(parents=True)`` would create, deepest first."""
    made: list[Path] = []
    p = out.absolute()
    while not p.exists() and p != p.parent:
        made.append(p)
        p = p.parent
    return made


def _remove_new(made: list[Path]) -> None:
    """Undo :func:`_new_folders` after an early error: the sweep's own files in them, then
    the folders, where nothing else was put there."""
    if not made:
        return
    if not made[0].is_dir():
        return
    for name in SWEEP_FILES:
        (made[0] / name).unlink(missing_ok=True)
    for folder in made:
        try:
            folder.rmdir()
        except OSError:
            return


def execute_sweep(sweep: Sweep, out: Path, *, seeds: int | None = None, quick: bool = False,
                  workers: int | None = None, report: Report | None = None,
                  executor: str = "local", address: str | None = None,
                  db: str | None = None, force: bool = False,
                  max_runs: int | None = MAX_RUNS, trust: bool = False,
                  hint: str | None = None) -> SweepResult:
    """Run every cell × seed through ``executor``, recording each run in the results
    database ``db`` (default OUT/results.db): finished runs are skipped, unfinished and
    stale ones resumed from their checkpoints, and a run that raises is recorded failed
    while the others go on.

    Refused in one line before anything is written: more than ``max_runs`` runs, a bad
    config in any cell (or in [quick]), a folder that is another sweep's, a run directory
    or (without ``force``) a folder of other files, and a finished or checkpointed run
    whose config is not the one the sweep now gives it. ``trust``: read what only a trusted
    run directory may hold (a pickled checkpoint of an earlier evobots, code by value);
    ``hint``: how a run refused for it says so (default ``evobots sweep SWEEP --trust``)."""
    import os

    from ..files import writable_folder
    from ..registry import EXECUTORS, parts_of
    from .db import Heartbeat, ResultsDB, database_url, pid_alive, read_run, shown_url
    from .executors import RunJob, RunOutcome, unpack_run
    from .runner import config_record

    cells = sweep.cells(seeds, quick, max_runs)
    # Every cell's config is checked before the first run starts: a typo in the last axis
    # value must not cost the hours the first runs take.
    configs = {}
    for c in cells:
        configs[c.name] = build_config(sweep.spec.base, seed=c.seed, overrides=c.overrides,
                                       overrides_from=f"{sweep.source}: run {c.name}")
    if sweep.spec.quick and not quick and cells:
        # [quick]'s keys are checked even when this sweep is not quick.
        build_config(sweep.spec.base, seed=cells[0].seed,
                     overrides=cells[0].overrides | sweep.spec.quick,
                     overrides_from=f"{sweep.source}: quick")
    url = database_url(db, out)
    check_out(sweep, out, force)
    check_runs(sweep, out, cells, configs, quick)
    read_sweep_id(out / SWEEP_ID_FILE)
    origin = f"--db {shown_url(url)}" if db else str(out / "results.db")
    say = report or (lambda text: None)
    # The executor and the database before anything is written: a bad --address or an
    # unreachable --db is one line, with nothing left behind.
    runner = EXECUTORS.get(executor)(address=address, workers=workers)
    made = _new_folders(out)
    try:
        writable_folder(out, f"--out {out}")
        results = ResultsDB(url, writer=True, origin=origin)
    except BaseException:
        runner.close()
        _remove_new(made)
        raise
    try:
        try:
            atomic_write_text(out / "sweep.json",
                              json.dumps(sweep_record(sweep, cells), indent=2) + "\n")
            sweep_id = results.ensure_sweep(
                sweep_identity(out, db), name=sweep.label,
                description=sweep.spec.description, source=sweep.source,
                spec=sweep.text or sweep.spec.model_dump_json(), base=sweep.spec.base,
                metrics=sweep.spec.metrics, out=out)
            ids = results.ensure_runs(sweep_id, cells, {
                c.name: config_record(configs[c.name][0])[1] for c in cells})
        except BaseException:
            if made:
                results.close()
                _remove_new(made)
            raise
        states = {s.name: s for s in results.states(sweep_id)}
        with results.begin() as conn:
            now = results.now(conn)
            stale_before = results.stale_before(conn)
        host = socket.gethostname()
        spec = sweep.label if sweep.source == f"sweep {sweep.label}" else sweep.source
        trust_hint = f"`evobots sweep {spec} --out {out} --trust`"
        index = {c.name: i for i, c in enumerate(cells, 1)}
        jobs: list[RunJob] = []
        elsewhere: list[str] = []
        #: Runs held by a process of this machine that is gone: claimed from it.
        orphans: dict[str, int] = {}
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
                if (state.host == host and state.pid is not None
                        and state.pid != os.getpid() and not pid_alive(state.pid)):
                    say(f"{head}: its sweep process ({host}, pid {state.pid}) is gone; "
                        "taking it over")
                    orphans[c.name] = state.pid
                else:
                    who = (state.host or "?") + (f", pid {state.pid}" if state.pid else "")
                    age = max(0.0, now - (state.heartbeat or now))
                    say(f"{head}: another sweep process ({who}) holds it, left alone "
                        f"(last heartbeat {age:.0f} s ago; if that process is gone, the "
                        f"run is stale {now - stale_before:.0f} s after it)")
                    elsewhere.append(c.name)
                    continue
            config, preset = configs[c.name]
            jobs.append(RunJob(name=c.name, run_dir=str(run_dir.resolve()),
                               config=config.model_dump(mode="json"),
                               parts=parts_of(config.parts()), preset=preset,
                               workers=workers, resume=store.checkpoint.exists(),
                               trust=trust, hint=hint or trust_hint))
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
            if (Path(job.run_dir) / "best.json").exists():
                # Another sweep process finished it since this one listed its runs.
                say(f"{head}: finished meanwhile by another sweep process, skipped")
                return False
            # The folder says the run is unfinished, so a "finished" row is stale: the run
            # folder wins. (A driver records a run finished only after its best.json.)
            if not results.claim(ids[job.name], host, pid=os.getpid(),
                                 orphan_of=orphans.get(job.name), finished=True):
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
    # Only a run with a readable best.json is finished, as for `evobots report`: the others
    # keep their row (marked by their note) and count in no cell's average.
    rows = [r if _failed(r) or finished_run(out / c.name) else
            replace(r, note=_unfinished_note(r.note)) for c, r in zip(cells, rows, strict=True)]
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


#: The Note of a run that has no readable best.json starts with this.
UNFINISHED = "unfinished"


def finished_run(run_dir: Path) -> bool:
    """Whether the run finished: its best.json is there and readable."""
    store = RunStore(run_dir)
    if not store.best.exists():
        return False
    try:
        store.read_best()
    except UserError:
        return False
    return True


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
        return self.cell.overrides.get(key)

    def stats(self) -> tuple[float, float, float]:
        """Mean best fitness over the seeds and its 95% t interval (the mean twice when
        there is a single seed)."""
        import numpy as np

        f = np.array([r.fitness for r in self.rows if _counted(r)], dtype=np.float64)
        f = f[np.isfinite(f)]
        if len(f) == 0:
            return math.nan, math.nan, math.nan
        mean = float(f.mean())
        if len(f) < 2:
            return mean, mean, mean
        from scipy import stats

        half = float(stats.t.ppf(0.975, len(f) - 1) * f.std(ddof=1) / math.sqrt(len(f)))
        return mean, mean - half, mean + half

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
                                        _seeds(g), g.note()]) + " |")
    return "\n".join(lines) + "\n"


def _seeds(g: Group) -> str:
    """The seeds a cell's average is over, "2 of 3" while some are not counted."""
    n = g.counted()
    return str(n) if n == len(g.rows) else f"{n} of {len(g.rows)}"


def cells_csv(sweep: Sweep, groups: list[Group]) -> str:
    cols = _columns(sweep, groups)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*cols, "Average Best Fitness", "CI Low", "CI High", "Seeds", "Note"])
    for g in groups:
        mean, lo, hi = g.stats()
        w.writerow([*(g.value(k) for k in cols.values()), repr(mean), repr(lo), repr(hi),
                    g.counted(), g.note()])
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
