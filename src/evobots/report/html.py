"""``evobots report``: one self-contained HTML page of a sweep or a run.

Everything the page shows is inside the file: images and videos as ``data:`` URIs, the CSS
in a ``<style>`` element, no script and no font or stylesheet from anywhere else, so the
report opens offline and can be mailed or archived as one file. A sweep's page has the
summary table (mean, median, best, bootstrap CI, success), the pairwise tests, the mean
best-so-far curves of every cell with their 95% bands, each cell's champion (still, video,
cheat labels, CGP diagram) and the runs that did not finish; a run's page its curves, its
champion and its exported code. Missing pieces are left out, never an error.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import json
import math
import os
import stat
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..files import writable_file
from ..runs.store import OWNED, RunStore
from . import stats
from .sweep_data import (
    COMPARISON_HEADS,
    METRIC_HEADS,
    SUMMARY_HEADS,
    CellData,
    CellSummary,
    RunData,
    SweepData,
    comparison_cells,
    comparisons,
    extra_metrics,
    folder_kind,
    load_run,
    load_sweep_dir,
    metric_cells,
    number,
    summarise_cell,
    summarise_metric,
    summary_cells,
    summary_csv,
    summary_markdown,
)

MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml",
        ".jpg": "image/jpeg", ".mp4": "video/mp4", ".webm": "video/webm"}

CSS = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 1.5em auto; max-width: 1100px;
       padding: 0 1em; color: #222; background: #fff; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
h3 { font-size: 1.05em; margin-bottom: 0.3em; }
.meta { color: #666; margin-top: 0; }
table { border-collapse: collapse; margin: 0.5em 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
table[id^="comparisons"] td:nth-child(2), table[id^="comparisons"] th:nth-child(2) {
  text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
#facts td { text-align: left; } #facts td:first-child { font-weight: 600; }
img, video { max-width: 100%; height: auto; border: 1px solid #ddd; }
.figure img { max-width: 900px; }
.champion { display: flex; flex-wrap: wrap; gap: 12px; align-items: flex-start; }
.champion > * { max-width: 520px; }
.champion > img.diagram { max-width: 100%; flex-basis: 100%; }
.labels span { background: #fde2e2; color: #8a1c1c; border-radius: 3px; padding: 1px 6px;
               margin-right: 4px; }
.clean { color: #2a7a2a; }
pre { background: #f6f6f6; border: 1px solid #ddd; padding: 0.6em; overflow: auto;
      max-height: 30em; font-size: 12px; }
"""


def data_uri(path: Path) -> str:
    mime = MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _table(heads: Sequence[str], rows: Iterable[Sequence[str]], table_id: str,
           row_keys: Iterable[str] | None = None) -> str:
    keys = row_keys if row_keys is not None else itertools.repeat("")
    head = "".join(f"<th>{_e(h)}</th>" for h in heads)
    thead = f"<thead><tr>{head}</tr></thead>" if any(heads) else ""
    body = []
    for key, row in zip(keys, rows, strict=False):
        attr = f' data-key="{_e(key)}"' if key else ""
        body.append(f"<tr{attr}>" + "".join(f"<td>{_e(c)}</td>" for c in row) + "</tr>")
    return (f'<table id="{table_id}">{thead}<tbody>'
            + "".join(body) + "</tbody></table>")


def _page(title: str, body: list[str]) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            + GENERATOR +
            f"<title>{_e(title)}</title><style>{CSS}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n")


# ---------------------------------------------------------------------------- figures
@dataclass(frozen=True)
class Curve:
    """One line of the curves figure: a label and its runs' best-so-far per generation."""

    label: str
    runs: tuple[Sequence[float] | np.ndarray, ...]


def curves_svg(curves: Sequence[Curve], title: str = "") -> str:
    """Mean best-so-far fitness per generation of each curve, with its 95% t band."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(8, 4.5), dpi=100)
    ax = fig.subplots()
    colours = itertools.cycle(["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                               "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"])
    drawn = 0
    for curve, colour in zip(curves, colours, strict=False):
        runs = stats.pad_curves(curve.runs)
        if runs.size == 0:
            continue
        mean, lo, hi = stats.mean_band(runs)
        gens = range(runs.shape[1])
        ax.plot(gens, mean, color=colour, lw=1.5, label=f"{curve.label} (n={runs.shape[0]})")
        ax.fill_between(gens, lo, hi, color=colour, alpha=0.18, lw=0)
        drawn += 1
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("best fitness so far (mean, 95% CI)")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.25)
    if drawn:
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


def _svg_img(svg: str, alt: str) -> str:
    uri = "data:image/svg+xml;base64," + base64.b64encode(svg.encode()).decode("ascii")
    return f'<div class="figure"><img id="curves" src="{uri}" alt="{_e(alt)}"></div>'


# ---------------------------------------------------------------------------- champions
def _labels(run: RunData) -> str:
    if not run.finished or run.labels is None:
        return ""
    if not run.labels:
        return '<p class="labels clean">no cheat labels</p>'
    return ('<p class="labels">cheat labels: '
            + "".join(f"<span>{_e(x)}</span>" for x in run.labels) + "</p>")


def _champion(run: RunData) -> str:
    """The still, video and CGP diagram the run directory has, and its labels."""
    m = run.media
    parts = []
    if m.still:
        parts.append(f'<img class="still" src="{data_uri(m.still)}" '
                     f'alt="{_e(run.name)}: champion still">')
    if m.video and m.video.suffix == ".gif":
        parts.append(f'<img class="video" src="{data_uri(m.video)}" '
                     f'alt="{_e(run.name)}: champion animation">')
    elif m.video:
        parts.append(f'<video controls muted preload="auto" src="{data_uri(m.video)}">'
                     "</video>")
    if m.diagram:
        parts.append(f'<img class="diagram" src="{data_uri(m.diagram)}" '
                     f'alt="{_e(run.name)}: CGP graph">')
    media = f'<div class="champion">{"".join(parts)}</div>' if parts else ""
    return _labels(run) + media


# ---------------------------------------------------------------------------- large sweeps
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


def _tests(data: SweepData, plan: Plan, metric: str = "best") -> list[stats.Comparison]:
    """The plan's pairwise tests on best fitness or another metric."""
    if plan.pairs is None:
        return comparisons(data.cells, metric)
    return stats.mann_whitney_holm({c.label: c.fitness() if metric == "best"
                                    else c.metric(metric) for c in data.cells}, plan.pairs)


def _warm_intervals(data: SweepData) -> None:
    """Compute every cell's bootstrap intervals together (the cells' summaries then find
    them made): one scipy call per sample size instead of one per cell and metric."""
    samples = [c.fitness() for c in data.cells]
    for metric in extra_metrics(data):
        samples += [c.metric(metric) for c in data.cells]
    stats.bootstrap_cis(samples)


# ---------------------------------------------------------------------------- pages
def sweep_page(data: SweepData, rows: list[CellSummary],
               pairs: list[stats.Comparison], plan: Plan | None = None,
               metric_tests: Mapping[str, list[stats.Comparison]] | None = None) -> str:
    """The HTML of a sweep's report (``plan``: what a large sweep's page leaves out)."""
    plan = plan or Plan()
    title = data.description or data.label
    body = [f"<h1>{_e(title)}</h1>",
            f'<p class="meta">sweep {_e(data.label)}'
            + (f", base {_e(data.base)}" if data.base else "")
            + f", {sum(len(c.runs) for c in data.cells)} runs in {len(data.cells)} cells"
            "</p>",
            "<h2>Best fitness per cell</h2>",
            "<p>Over the finished seeds; the interval is the 95% percentile bootstrap CI of "
            "the mean (one seed: the value itself). Success: runs that reached the target "
            "fitness, and the median evaluations they took.</p>",
            _table(SUMMARY_HEADS, [summary_cells(s) for s in rows], "summary",
                   [s.label for s in rows])]
    if pairs:
        body += ["<h2>Pairwise comparisons</h2>",
                 "<p>Two-sided Mann&ndash;Whitney U on best fitness, p-values Holm-corrected "
                 "over all the pairs tested; A12 = P(A &gt; B) + &frac12;P(A = B), effect by "
                 "Vargha and Delaney's thresholds (0.56, 0.64, 0.71).</p>"]
        if plan.tests_note:
            body.append(f'<p class="capped" id="comparisons-note">{_e(plan.tests_note)}</p>')
        body.append(_table(COMPARISON_HEADS, [comparison_cells(c) for c in pairs],
                           "comparisons", [f"{c.a} vs {c.b}" for c in pairs]))
    for metric in extra_metrics(data):
        tests = (metric_tests or {}).get(metric)
        if tests is None:
            tests = _tests(data, plan, metric)
        body += [f"<h2>{_e(metric.replace('_', ' ').capitalize())} per cell</h2>",
                 _table(METRIC_HEADS, [metric_cells(summarise_metric(c, metric))
                                       for c in data.cells], f"metric-{_e(metric)}",
                        [c.label for c in data.cells])]
        if tests:
            body.append(_table(COMPARISON_HEADS, [comparison_cells(c) for c in tests],
                               f"comparisons-{_e(metric)}", [f"{c.a} vs {c.b}" for c in tests]))
    shown = [c for c in data.cells if plan.shown is None or c.label in plan.shown]
    curves = [Curve(c.label, tuple(r.curve for r in c.runs if len(r.curve))) for c in shown]
    if any(c.runs for c in curves):
        body.append("<h2>Fitness curves</h2>")
        if plan.shown_note:
            body.append(f'<p class="capped" id="curves-note">{_e(plan.shown_note)}</p>')
        body.append(_svg_img(curves_svg(curves, title), "mean best fitness per generation"))
    body.append("<h2>Champions</h2>")
    if plan.shown_note:
        body.append(f'<p class="capped">{_e(plan.shown_note)}</p>')
    for cell in shown:
        champ = cell.champion()
        if champ is None:
            continue
        body += [f"<h3>{_e(cell.label)}: {_e(champ.name)} (seed {_e(champ.seed)}), "
                 f"best fitness {_e(number(champ.fitness, 6))}</h3>", _champion(champ)]
    body += ["<h2>All runs</h2>", _runs_table(data.cells)]
    missing = data.not_finished()
    if missing:
        body += ["<h2>Runs that did not finish</h2>",
                 _table(["Run", "Cell", "Status", "Error"],
                        [[r.name, c.label, r.status, r.error or "-"] for c, r in missing],
                        "unfinished", [r.name for _, r in missing])]
    return _page(title, body)


def markdown(data: SweepData, rows: list[CellSummary], pairs: list[stats.Comparison],
             plan: Plan, metric_tests: Mapping[str, list[stats.Comparison]]) -> str:
    """summary.md: :func:`summary_markdown`'s tables, with the plan's pairwise tests of
    the other metrics and its note on what was left out."""
    text = summary_markdown(replace(data, metrics=("best",)), rows, pairs)
    if plan.tests_note and pairs:
        head = "\n## Pairwise Mann-Whitney U"
        text = text.replace(head, f"\n{plan.tests_note}\n{head}", 1)
    extra: list[str] = []
    for metric in extra_metrics(data):
        extra += ["", f"## {metric}", ""]
        extra += _md_table(METRIC_HEADS, [metric_cells(summarise_metric(c, metric))
                                          for c in data.cells])
        tests = metric_tests.get(metric) or []
        if tests:
            extra += [""] + _md_table(COMPARISON_HEADS, [comparison_cells(c) for c in tests])
    if not extra:
        return text
    block = "\n".join(extra) + "\n"
    missing = "\n## Runs that did not finish\n"
    at = text.find(missing)
    return text + block if at < 0 else text[:at] + block + text[at:]


def _md_table(heads: Sequence[str], body: Iterable[Sequence[str]]) -> list[str]:
    def esc(x: str) -> str:
        return x.replace("|", "\\|")
    return ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads),
            *("| " + " | ".join(map(esc, r)) + " |" for r in body)]


def _runs_table(cells: Sequence[CellData]) -> str:
    rows = [[r.name, c.label, "-" if r.seed is None else str(r.seed), r.status,
             number(r.fitness, 6), str(r.generations), str(r.evaluations),
             ", ".join(r.labels or ()) or "-"] for c in cells for r in c.runs]
    return _table(["Run", "Cell", "Seed", "Status", "Best fitness", "Generations",
                   "Evaluations", "Labels"], rows, "runs", [r[0] for r in rows])


def run_page(run: RunData) -> str:
    """The HTML of one run's report."""
    title = f"{run.preset or 'run'} {run.name}"
    facts = [("Run", str(run.path)), ("Preset", run.preset or "-"),
             ("Seed", "-" if run.seed is None else str(run.seed)), ("Status", run.status),
             ("Best fitness", number(run.fitness, 6)), ("Generations", str(run.generations)),
             ("Evaluations", str(run.evaluations)), ("Stopped by", run.stop_reason or "-")]
    if run.target is not None:
        facts += [("Target fitness", number(run.target, 6)),
                  ("Evaluations to success", "-" if run.evaluations_to_success is None
                   else str(run.evaluations_to_success))]
    body = [f"<h1>{_e(title)}</h1>", _table(["", ""], facts, "facts"), "<h2>Fitness</h2>"]
    if run.media.fitness_plot:
        body.append(f'<div class="figure"><img id="curves" '
                    f'src="{data_uri(run.media.fitness_plot)}" alt="fitness per generation">'
                    "</div>")
    elif len(run.curve):
        body.append(_svg_img(curves_svg([Curve(run.name, (run.curve,))]),
                             "best fitness per generation"))
    champion = _champion(run)
    if champion:
        body += ["<h2>Champion</h2>", champion]
    for code in run.media.code:
        text = code.read_text(errors="replace")
        body += [f"<h2>{_e(code.name)}</h2>", f'<pre class="code">{_e(text)}</pre>']
    return _page(title, body)


# ---------------------------------------------------------------------------- writing
#: The page says who wrote it, so a later report may replace it and nothing else.
GENERATOR = '<meta name="generator" content="evobots report">'
#: What a sweep folder holds besides its runs: the sweep's record, identity, results
#: database, tables and plots (``fitness-vs-*.png`` too), and lock and temporary files.
SWEEP_OWNED = ("sweep.json", "sweep-id.json", "results.db", "results.db-wal", "results.db-shm",
               "results.db-journal", "table.md", "table.csv", "fitness.png")
FILE_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
              (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a named pipe"),
              (stat.S_ISSOCK, "a socket"))


@dataclass(frozen=True)
class Target:
    """One file a report writes: what it is (for messages), where, and its kind."""

    what: str
    path: Path
    kind: str  # "page", "markdown" or "csv"


def summary_paths(out: Path) -> tuple[Path, Path]:
    """A sweep page's summaries, named after it: ``NAME.summary.md`` and
    ``NAME.summary.csv`` beside ``NAME.html``; the default page ``report.html`` keeps the
    plain ``summary.md`` and ``summary.csv``."""
    if out.name == "report.html":
        return out.with_name("summary.md"), out.with_name("summary.csv")
    stem = out.stem if out.suffix else out.name
    return out.with_name(f"{stem}.summary.md"), out.with_name(f"{stem}.summary.csv")


def _written_by_report(path: Path, kind: str) -> bool:
    """Whether ``path`` is a page or summary a report wrote (pages of earlier versions,
    without the generator tag, are known by their style sheet)."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    if kind == "page":
        return head.startswith("<!DOCTYPE html>") and (
            GENERATOR in head or CSS.strip().splitlines()[0] in head)
    lines = head.splitlines()
    if kind == "markdown":
        heads = "| " + " | ".join(SUMMARY_HEADS) + " |"
        return len(lines) > 2 and lines[0].startswith("# ") and lines[2] == heads
    # The columns of every summary, then those of the sweep's other metrics.
    head = summary_csv(SweepData(Path(), "", "", "", ()), []).splitlines()[0]
    return bool(lines) and (lines[0] == head or lines[0].startswith(head + ","))


def _run_or_sweep(folder: Path) -> tuple[str, Path] | None:
    """The nearest run directory or sweep folder holding ``folder`` (itself included)."""
    for here in (folder, *folder.parents):
        store = RunStore(here)
        # A config.toml alone may be anyone's: a run's starts with the run header.
        if store.history.exists() or store.checkpoint.exists() or store.is_run():
            return "run", here
        if (here / "sweep.json").is_file():
            return "sweep", here
    return None


def _sweep_runs(sweep: Path) -> set[str]:
    """The run folders sweep.json names (nothing where it cannot be read)."""
    try:
        meta = json.loads((sweep / "sweep.json").read_text())
        return {str(c["run"]) for c in meta["cells"] if isinstance(c, dict) and "run" in c}
    except (OSError, ValueError, TypeError, KeyError):
        return set()


def check_target(target: Target, force: bool) -> Path:
    """Where ``target`` may be written (symbolic links followed), or a one-line UserError:
    never over a file that a run or sweep owns, never onto something other than a regular
    file, and over a file no report wrote only with ``force``."""
    path = Path(os.path.realpath(target.path))
    try:
        mode: int | None = path.stat().st_mode
    except OSError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):
        kind = next((k for test, k in FILE_KINDS if test(mode)), "not a regular file")
        raise UserError(f"{target.what}: is {kind}, not a regular file; give a file name")
    ours = mode is not None and _written_by_report(path, target.kind)
    owner = _run_or_sweep(path.parent)
    if owner is not None and not ours:
        kind, folder = owner
        name = path.name
        owned = (name.startswith(".") or mode is not None or (
            name in OWNED if kind == "run" else
            name in SWEEP_OWNED or name in _sweep_runs(folder)
            or (name.startswith("fitness-vs-") and name.endswith(".png"))))
        if owned:
            raise UserError(f"{target.what}: belongs to the {kind} {folder}; a report never "
                            f"writes over a {kind}'s files (give another --out)")
    if mode is not None and not ours and not force:
        raise UserError(f"{target.what}: exists and is not a report evobots wrote; "
                        "--force replaces it")
    return path


def _write(path: Path, text: str) -> None:
    """Replace ``path`` whole (a temporary file renamed over it): a reader sees the old file
    or the new one, and a hard link to the old one keeps the old contents."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_report(folder: Path, out: Path | None = None, *, force: bool = False,
                 progress: Callable[[str], None] | None = None) -> list[Path]:
    """Write the report of a sweep or run folder; for a sweep also its summaries
    (:func:`summary_paths`). Returns the files written.

    Every file is checked before anything is read or written (:func:`check_target`).
    ``progress`` is told each stage of a large sweep's report (:data:`BIG_SWEEP_RUNS`).
    """
    folder = Path(folder)
    kind = folder_kind(folder)
    out = Path(out) if out is not None else folder / "report.html"
    targets = [Target(f"--out {out}", out, "page")]
    if kind == "sweep":
        md, table = summary_paths(out)
        targets += [Target(f"--out {out}: its summary {md}", md, "markdown"),
                    Target(f"--out {out}: its summary {table}", table, "csv")]
    paths = [check_target(t, force) for t in targets]
    writable_file(paths[0], "--out")
    if kind == "run":
        run = load_run(folder)
        if run.generations == 0:
            raise UserError(f"{folder}: the run has no generation yet ({run.status})")
        _write(paths[0], run_page(run))
        return [out]
    runs = _listed_runs(folder)
    say = progress if runs > BIG_SWEEP_RUNS else None
    if say:
        say(f"{folder}: reading {runs} runs")
    data = load_sweep_dir(folder)
    if len(data.cells) > FULL_CELLS:
        say = progress
    if say:
        say(f"{folder}: {len(data.cells)} cells: statistics")
    _warm_intervals(data)
    rows = [summarise_cell(c) for c in data.cells]
    plan = plan_sweep(data, rows)
    if say and plan.pairs is not None:
        say(f"{folder}: {len(data.cells)} cells: {len(plan.pairs)} pairwise tests per metric "
            f"(each cell against the best cell and the baseline)")
    pairs = _tests(data, plan)
    metric_tests = {m: _tests(data, plan, m) for m in extra_metrics(data)}
    if say:
        say(f"{folder}: writing {out}")
    _write(paths[0], sweep_page(data, rows, pairs, plan, metric_tests))
    _write(paths[1], markdown(data, rows, pairs, plan, metric_tests))
    _write(paths[2], summary_csv(data, rows))
    return [t.path for t in targets]


#: A sweep listing more runs than this says so before it reads them (reading 10,000 runs
#: takes seconds); one of more than :data:`FULL_CELLS` cells says each stage. Smaller
#: reports print nothing but the files they wrote.
BIG_SWEEP_RUNS = 1000


def _listed_runs(folder: Path) -> int:
    """How many runs sweep.json lists (0 where it cannot say)."""
    try:
        cells = json.loads((folder / "sweep.json").read_text()).get("cells")
    except (OSError, ValueError, AttributeError):
        return 0
    return len(cells) if isinstance(cells, list) else 0
