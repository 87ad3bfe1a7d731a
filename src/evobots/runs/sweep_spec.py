"""Sweep files parsed into runs: the keys of a sweep TOML file, its axes and every cell ×
seed it asks for, each with its name, labels and config overrides.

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
    "optimizer.population" = 6

Axes can also be written as plain value lists: ``[grid]`` crosses every listed key's values
with everything else, ``[zip]`` pairs its keys' values position by position (seed 001's
Table 1 pairs population 10/20/30/40 with mutation 0.1/0.2/0.3/0.4) and crosses the pairs
with the rest::

    name = "p{population}-m{mutation_rate}-x{crossover_rate}-{seed:02d}"
    table = "cells"                    # one row per cell: mean best fitness over seeds
    metrics = ["best", "evaluations_to_success"]   # what reports compare (METRICS)
    [grid]
    "optimizer.crossover_rate" = [0.5, 0.7]
    [zip]
    "optimizer.population" = [10, 20, 30, 40]
    "optimizer.mutation_rate" = [0.1, 0.2, 0.3, 0.4]
    [columns]                          # table headings -> the key (or axis) each shows
    "Population Size" = "optimizer.population"
    [[plots]]                          # mean best fitness (95% CI) against x, a line per value
    x = "optimizer.population"
    lines = "optimizer.mutation_rate"

A listed key's value is named in ``name`` by the key's last part (``population``). A cell
(every seed of one grid point) is named by :attr:`Cell.cell_label`.
"""

from __future__ import annotations

import itertools
import re
import string
import sys
import tomllib
from dataclasses import dataclass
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

from ..config import describe_error, read_text
from ..errors import UserError

#: A run's config overrides: dotted key -> value.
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
        return self.file or f"fitness-vs-{key_field(self.x).replace('_', '-')}.png"


def key_field(key: str) -> str:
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
        raise ValueError(f"name = {short_text(name)}: {e}") from None
    for _, field, spec, _conversion in parsed:
        if field is None:
            continue
        if not field or "[" in field or "." in field or field.isdigit():
            raise ValueError(f"name = {short_text(name)}: {{{field}}} is not a field; name the "
                             "seed or an axis, as {seed:02d} or {population}")
        if "{" in (spec or ""):
            raise ValueError(f"name = {short_text(name)}: nested fields are not allowed")
        widths = [int(n) for n in re.findall(r"\d+", spec or "")]
        if any(w > NAME_BYTES for w in widths):
            raise ValueError(f"name = {short_text(name)}: the field {{{field}}} asks for "
                             f"{max(widths)} characters, more than a file name holds "
                             f"({NAME_BYTES} bytes)")


def short_text(text: str, limit: int = 80) -> str:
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
    "coverage": "a map's share of cells filled (best.json; map-elites and cma-me runs)",
    "qd_score": "a map's QD-score, the sum of its elites' fitness (best.json)",
    "archive_size": "how many elites a map holds (best.json)",
    "symmetry": "the champion's gait symmetry score, 0 to 1 (best.json info.symmetry; "
                "quadruped runs)",
    "test": "the champion's mean fitness on terrain.test_terrains held-out worlds "
            "(best.json test.mean)",
    "test_worst": "the champion's worst fitness on those worlds (best.json test.worst)",
    "transfer": "the champion's transfer score across robustness.test_samples perturbed "
                "robots (best.json robustness.transfer; quadruped runs)",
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
                if key_field(key) in self.axes:
                    raise ValueError(f"{part}.{key}: its name field {key_field(key)!r} is also "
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
            # A column may show an axis itself: each cell's label on it.
            if key not in known and key not in self.axes:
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
                if key_field(key) == "seed":
                    raise ValueError(f"{part}.{key}: 'seed' is the run's seed, not an axis; "
                                     "list the seeds in seeds = [...]")
        for part in ("grid", "zip"):
            for key, values in getattr(self, part).items():
                shown: dict[str, Any] = {}
                for v in values:
                    text = value_label(v)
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
            out.append((key_field(key), [({key_field(key): value_label(v)}, {key: v})
                                         for v in values]))
        if self.spec.zip:
            keys = list(self.spec.zip)
            n = len(self.spec.zip[keys[0]])
            out.append(("zip", [({key_field(k): value_label(self.spec.zip[k][i]) for k in keys},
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
            raise UserError(f"{self.source}: name = {short_text(self.spec.name)}: {e!s} "
                            f"(fields: {fields})".replace("\n", " ")) from None
        if not name or "/" in name or "\0" in name or name in (".", ".."):
            raise UserError(f"{self.source}: name = {short_text(self.spec.name)} gives the run "
                            f"name {short_text(name)}, not a folder name")
        if len(name.encode()) > NAME_BYTES:
            raise UserError(f"{self.source}: name = {short_text(self.spec.name)} gives a run name "
                            f"of {len(name.encode())} bytes ({short_text(name, 40)}), more than "
                            f"a file name holds ({NAME_BYTES})")
        return name


def value_label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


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



def default_out(label: str, quick: bool) -> Path:
    safe = "".join(ch if ch in string.ascii_letters + string.digits + "-_." else "_"
                   for ch in label)
    return Path("runs") / "sweeps" / (f"{safe}-quick" if quick else safe)
