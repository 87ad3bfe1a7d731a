"""``evobots report``: one self-contained HTML page of a sweep or a run, and a sweep's
summaries beside it, written by :func:`write_report`.

A sweep's page has the summary table (mean, median, best, bootstrap CI, success), the
pairwise tests, the mean best-so-far curves of every cell with their 95% bands, each cell's
champion (still, video, cheat labels, CGP diagram) and the runs that did not finish; a run's
page its curves, its champion and its exported code. Missing pieces are left out, never an
error. The page's pieces are :mod:`.html_blocks`, what a large sweep leaves out
:mod:`.sweep_plan`, and where the files may go :mod:`.targets`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..errors import UserError
from ..files import writable_file
from . import stats
from .html_blocks import (
    GENERATOR,
    Curve,
    champion_html,
    curves_svg,
    data_uri,
    escape,
    html_page,
    html_table,
    map_html,
    robustness_html,
    svg_img,
)
from .sweep_data import (
    COMPARISON_HEADS,
    METRIC_HEADS,
    SUMMARY_HEADS,
    CellData,
    CellSummary,
    RunData,
    SweepData,
    comparison_cells,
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
from .sweep_plan import FULL_CELLS, Plan, plan_sweep, planned_tests, warm_intervals
from .targets import Target, check_target, summary_paths, write_whole

# GENERATOR and FULL_CELLS are read from here by the tests, as they were before the split.
__all__ = ["BIG_SWEEP_RUNS", "FULL_CELLS", "GENERATOR", "markdown", "run_page", "sweep_page",
           "write_report"]


def sweep_page(data: SweepData, rows: list[CellSummary],
               pairs: list[stats.Comparison], plan: Plan | None = None,
               metric_tests: Mapping[str, list[stats.Comparison]] | None = None) -> str:
    """The HTML of a sweep's report (``plan``: what a large sweep's page leaves out)."""
    plan = plan or Plan()
    title = data.description or data.label
    body = [f"<h1>{escape(title)}</h1>",
            f'<p class="meta">sweep {escape(data.label)}'
            + (f", base {escape(data.base)}" if data.base else "")
            + f", {sum(len(c.runs) for c in data.cells)} runs in {len(data.cells)} cells"
            "</p>",
            "<h2>Best fitness per cell</h2>",
            "<p>Over the finished seeds; the interval is the 95% percentile bootstrap CI of "
            "the mean (one seed: the value itself). Success: runs that reached the target "
            "fitness, and the median evaluations they took.</p>",
            html_table(SUMMARY_HEADS, [summary_cells(s) for s in rows], "summary",
                   [s.label for s in rows])]
    if pairs:
        body += ["<h2>Pairwise comparisons</h2>",
                 "<p>Two-sided Mann&ndash;Whitney U on best fitness, p-values Holm-corrected "
                 "over all the pairs tested; A12 = P(A &gt; B) + &frac12;P(A = B), effect by "
                 "Vargha and Delaney's thresholds (0.56, 0.64, 0.71).</p>"]
        if plan.tests_note:
            body.append(f'<p class="capped" id="comparisons-note">{escape(plan.tests_note)}</p>')
        body.append(html_table(COMPARISON_HEADS, [comparison_cells(c) for c in pairs],
                           "comparisons", [f"{c.a} vs {c.b}" for c in pairs]))
    for metric in extra_metrics(data):
        tests = (metric_tests or {}).get(metric)
        if tests is None:
            tests = planned_tests(data, plan, metric)
        body += [f"<h2>{escape(metric.replace('_', ' ').capitalize())} per cell</h2>",
                 html_table(METRIC_HEADS, [metric_cells(summarise_metric(c, metric))
                                       for c in data.cells], f"metric-{escape(metric)}",
                        [c.label for c in data.cells])]
        if tests:
            body.append(html_table(COMPARISON_HEADS, [comparison_cells(c) for c in tests],
                               f"comparisons-{escape(metric)}", [f"{c.a} vs {c.b}" for c in tests]))
    shown = [c for c in data.cells if plan.shown is None or c.label in plan.shown]
    curves = [Curve(c.label, tuple(r.curve for r in c.runs if len(r.curve))) for c in shown]
    if any(c.runs for c in curves):
        body.append("<h2>Fitness curves</h2>")
        if plan.shown_note:
            body.append(f'<p class="capped" id="curves-note">{escape(plan.shown_note)}</p>')
        body.append(svg_img(curves_svg(curves, title), "mean best fitness per generation"))
    body.append("<h2>Champions</h2>")
    if plan.shown_note:
        body.append(f'<p class="capped">{escape(plan.shown_note)}</p>')
    for cell in shown:
        champ = cell.champion()
        if champ is None:
            continue
        body += [f"<h3>{escape(cell.label)}: {escape(champ.name)} (seed {escape(champ.seed)}), "
                 f"best fitness {escape(number(champ.fitness, 6))}</h3>", champion_html(champ)]
    body += ["<h2>All runs</h2>", _runs_table(data.cells)]
    missing = data.not_finished()
    if missing:
        body += ["<h2>Runs that did not finish</h2>",
                 html_table(["Run", "Cell", "Status", "Error"],
                        [[r.name, c.label, r.status, r.error or "-"] for c, r in missing],
                        "unfinished", [r.name for _, r in missing])]
    return html_page(title, body)


def markdown(data: SweepData, rows: list[CellSummary], pairs: list[stats.Comparison],
             plan: Plan, metric_tests: Mapping[str, list[stats.Comparison]]) -> str:
    """summary.md: :func:`summary_markdown`'s tables, with the plan's pairwise tests of
    the other metrics and its note on what was left out."""
    return summary_markdown(data, rows, pairs, metric_tests, plan.tests_note)


def _runs_table(cells: Sequence[CellData]) -> str:
    rows = [[r.name, c.label, "-" if r.seed is None else str(r.seed), r.status,
             number(r.fitness, 6), str(r.generations), str(r.evaluations),
             ", ".join(r.labels or ()) or "-"] for c in cells for r in c.runs]
    return html_table(["Run", "Cell", "Seed", "Status", "Best fitness", "Generations",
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
    body = [f"<h1>{escape(title)}</h1>", html_table(["", ""], facts, "facts"), "<h2>Fitness</h2>"]
    if run.media.fitness_plot:
        body.append(f'<div class="figure"><img id="curves" '
                    f'src="{data_uri(run.media.fitness_plot)}" alt="fitness per generation">'
                    "</div>")
    elif len(run.curve):
        body.append(svg_img(curves_svg([Curve(run.name, (run.curve,))]),
                             "best fitness per generation"))
    champion = champion_html(run)
    if champion:
        body += ["<h2>Champion</h2>", champion]
    if run.media.map is not None:
        body += map_html(run)
    body += robustness_html(run)
    for code in run.media.code:
        text = code.read_text(errors="replace")
        body += [f"<h2>{escape(code.name)}</h2>", f'<pre class="code">{escape(text)}</pre>']
    return html_page(title, body)


# ---------------------------------------------------------------------------- writing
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
        write_whole(paths[0], run_page(run))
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
    warm_intervals(data)
    rows = [summarise_cell(c) for c in data.cells]
    plan = plan_sweep(data, rows)
    if say and plan.pairs is not None:
        say(f"{folder}: {len(data.cells)} cells: {len(plan.pairs)} pairwise tests per metric "
            f"(each cell against the best cell and the baseline)")
    pairs = planned_tests(data, plan)
    metric_tests = {m: planned_tests(data, plan, m) for m in extra_metrics(data)}
    if say:
        say(f"{folder}: writing {out}")
    write_whole(paths[0], sweep_page(data, rows, pairs, plan, metric_tests))
    write_whole(paths[1], markdown(data, rows, pairs, plan, metric_tests))
    write_whole(paths[2], summary_csv(data, rows))
    return [t.path for t in targets]
