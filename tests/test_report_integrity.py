"""`evobots report` never damages data: each case is a row with the exact one-line message,
the exit status and the sha256 of every file that was there before.

A report never writes over a file that a run or sweep owns (even with ``--force``), never
onto a device, pipe or folder, and over a file of the user's only with ``--force``; a
sweep's summaries are named after its page. Large sweeps: the pairwise tests are capped
and the page says so, and progress is shown.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Callable
from html import escape
from pathlib import Path

import pytest

from .cli_helpers import evobots
from .test_report import fake_run


def hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file below ``folder``."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """``S``: a sweep of two cells of two finished runs and a run not started, with its
    database and tables; ``U``: a folder of the user's own files; ``R``: an unfinished run."""
    base = Path(os.path.realpath(tmp_path))
    sweep = base / "S"
    cells = []
    for cell, rate in (("Low", 0.01), ("High", 0.2)):
        for seed in (1, 2):
            fake_run(sweep / f"{cell}0{seed}", seed, 3.0 * seed + rate, rate=rate)
            cells.append({"run": f"{cell}0{seed}", "cell": cell, "labels": {"rate": cell},
                          "seed": seed})
    cells.append({"run": "Low03", "cell": "Low", "labels": {"rate": "Low"}, "seed": 3})
    (sweep / "sweep.json").write_text(json.dumps({"label": "s", "cells": cells}))
    for name in ("results.db", "table.md", "table.csv", "fitness.png"):
        (sweep / name).write_text(f"the sweep's {name}\n")
    user = base / "U"
    user.mkdir()
    for name in ("summary.md", "summary.csv", "r.html", "notes.md"):
        (user / name).write_text(f"the user's own {name}\n")
    fake_run(base / "R", 1, 2.0, finished=False)
    return base


def _link(name: str, to: str) -> Callable[[Path], None]:
    def make(root: Path) -> None:
        (root / name).symlink_to(root / to)
    return make


def _summary(name: str) -> Callable[[Path], None]:
    def make(root: Path) -> None:
        (root / name).write_text("the user's own summary\n")
    return make


def _nothing(root: Path) -> None:
    pass


BELONGS = ("belongs to the {kind} {{root}}/{folder}; a report never writes over a {kind}'s "
           "files (give another --out)")
RUN_S = BELONGS.format(kind="run", folder="S/Low01")
SWEEP_S = BELONGS.format(kind="sweep", folder="S")
RUN_R = BELONGS.format(kind="run", folder="R")
USERS = "exists and is not a report evobots wrote; --force replaces it"

#: (id, prepare, args with {root}, message after "evobots: error: ").
REFUSED = [
    ("run-history", _nothing, ["S", "--out", "S/Low01/history.csv"],
     "--out {root}/S/Low01/history.csv: " + RUN_S),
    ("run-history-forced", _nothing, ["S", "--out", "S/Low01/history.csv", "--force"],
     "--out {root}/S/Low01/history.csv: " + RUN_S),
    ("run-config", _nothing, ["S", "--out", "S/Low01/config.toml"],
     "--out {root}/S/Low01/config.toml: " + RUN_S),
    ("run-best", _nothing, ["S", "--out", "S/Low01/best.json", "--force"],
     "--out {root}/S/Low01/best.json: " + RUN_S),
    ("run-checkpoint", _nothing, ["S/Low01", "--out", "S/Low01/checkpoint"],
     "--out {root}/S/Low01/checkpoint: " + RUN_S),
    ("run-fitness-log", _nothing, ["S/Low01", "--out", "S/Low01/fitness.f64"],
     "--out {root}/S/Low01/fitness.f64: " + RUN_S),
    # An unfinished run's best.json is not there yet: writing it would finish the run.
    ("unfinished-best", _nothing, ["R", "--out", "R/best.json"],
     "--out {root}/R/best.json: " + RUN_R),
    ("run-plot", _nothing, ["S/Low01", "--out", "S/Low01/fitness.png", "--force"],
     "--out {root}/S/Low01/fitness.png: " + RUN_S),
    ("run-lock", _nothing, ["R", "--out", "R/.lock"], "--out {root}/R/.lock: " + RUN_R),
    ("sweep-json", _nothing, ["S", "--out", "S/sweep.json"],
     "--out {root}/S/sweep.json: " + SWEEP_S),
    ("sweep-json-forced", _nothing, ["S", "--out", "S/sweep.json", "--force"],
     "--out {root}/S/sweep.json: " + SWEEP_S),
    ("sweep-db", _nothing, ["S", "--out", "S/results.db"],
     "--out {root}/S/results.db: " + SWEEP_S),
    ("sweep-table", _nothing, ["S", "--out", "S/table.md", "--force"],
     "--out {root}/S/table.md: " + SWEEP_S),
    ("sweep-plot", _nothing, ["S", "--out", "S/fitness-vs-rate.png"],
     "--out {root}/S/fitness-vs-rate.png: " + SWEEP_S),
    # A run of the sweep not started yet: a file of its name would block it.
    ("sweep-run-to-come", _nothing, ["S", "--out", "S/Low03"],
     "--out {root}/S/Low03: " + SWEEP_S),
    ("link-to-history", _link("U/link.html", "S/Low01/history.csv"),
     ["S", "--out", "U/link.html", "--force"], "--out {root}/U/link.html: " + RUN_S),
    ("users-page", _nothing, ["S", "--out", "U/r.html"], "--out {root}/U/r.html: " + USERS),
    ("users-summary", _summary("U/new.summary.csv"), ["S", "--out", "U/new.html"],
     "--out {root}/U/new.html: its summary {root}/U/new.summary.csv: " + USERS),
    ("dev-null", _nothing, ["S", "--out", "/dev/null"],
     "--out /dev/null: is a character device, not a regular file; give a file name"),
    ("folder", _nothing, ["S", "--out", "U"],
     "--out {root}/U: is a folder, not a regular file; give a file name"),
]


@pytest.mark.parametrize(("prepare", "args", "message"), [r[1:] for r in REFUSED],
                         ids=[r[0] for r in REFUSED])
def test_refused_in_one_line_and_nothing_changes(root, capsys, prepare, args, message):
    prepare(root)
    before = hashes(root)
    full = [a if a.startswith(("-", "/")) else str(root / a) for a in args]
    code, out, err = evobots(capsys, "report", *full)
    assert (code, out) == (2, ""), err
    assert err.splitlines() == ["evobots: error: " + message.format(root=root)]
    assert hashes(root) == before
    assert not Path("/dev/summary.md").exists() and not Path("/dev/null.summary.md").exists()


#: (id, args with {root}, the files written, relative to root).
WRITTEN = [
    # The user's summary.md and summary.csv beside --out stay theirs.
    ("summaries-named-after-page", ["S", "--out", "U/x.html"],
     ["U/x.html", "U/x.summary.md", "U/x.summary.csv"]),
    ("default", ["S"], ["S/report.html", "S/summary.md", "S/summary.csv"]),
    ("no-suffix", ["S", "--out", "U/page"], ["U/page", "U/page.summary.md",
                                              "U/page.summary.csv"]),
    ("forced-over-users-page", ["S", "--out", "U/r.html", "--force"],
     ["U/r.html", "U/r.summary.md", "U/r.summary.csv"]),
    ("run-report-in-run", ["S/Low01"], ["S/Low01/report.html"]),
    ("new-page-in-sweep", ["S", "--out", "S/other.html"],
     ["S/other.html", "S/other.summary.md", "S/other.summary.csv"]),
]


@pytest.mark.parametrize(("args", "written"), [r[1:] for r in WRITTEN],
                         ids=[r[0] for r in WRITTEN])
def test_written_files_are_exactly_the_report_and_its_summaries(root, capsys, args, written):
    before = hashes(root)
    full = [a if a.startswith("-") else str(root / a) for a in args]
    code, out, err = evobots(capsys, "report", *full)
    assert (code, err) == (0, ""), err
    assert out.splitlines() == [str(root / w) for w in written]
    after = hashes(root)
    kept = {k: v for k, v in before.items() if k not in written}
    assert {k: v for k, v in after.items() if k not in written} == kept
    assert set(after) - set(before) <= set(written)
    # Again: the report replaces its own files, and only them, without --force.
    again = evobots(capsys, "report", *[a for a in full if a != "--force"])
    assert again[0] == 0, again[2]
    assert {k: v for k, v in hashes(root).items() if k not in written} == kept


def test_force_onto_a_hard_link_leaves_the_linked_file_alone(root, capsys):
    history = root / "S" / "Low01" / "history.csv"
    os.link(history, root / "U" / "h.html")
    before = hashes(root / "S")
    code, _, err = evobots(capsys, "report", root / "S", "--out", root / "U" / "h.html")
    assert code == 2 and err.splitlines() == [
        f"evobots: error: --out {root}/U/h.html: {USERS}"]
    code, _, err = evobots(capsys, "report", root / "S", "--out", root / "U" / "h.html",
                           "--force")
    assert code == 0, err
    assert hashes(root / "S") == before
    assert (root / "U" / "h.html").read_text().startswith("<!DOCTYPE html>")


def test_a_folder_with_a_config_toml_of_its_own_is_no_run(root, capsys):
    (root / "U" / "config.toml").write_text("[tool]\nname = 'not a run'\n")
    before = hashes(root)
    code, _, err = evobots(capsys, "report", root / "S", "--out", root / "U" / "notes.md",
                           "--force")
    assert code == 0, err
    assert (root / "U" / "notes.md").read_text().startswith("<!DOCTYPE html>")
    assert {k: v for k, v in hashes(root).items() if k in before and k != "U/notes.md"} == {
        k: v for k, v in before.items() if k != "U/notes.md"}


def test_a_page_of_an_earlier_version_is_replaced_without_force(root, capsys):
    assert evobots(capsys, "report", root / "S", "--out", root / "U" / "old.html")[0] == 0
    page = root / "U" / "old.html"
    from evobots.report.html import GENERATOR

    page.write_text(page.read_text().replace(GENERATOR, "", 1))
    assert evobots(capsys, "report", root / "S", "--out", page)[0] == 0
    assert GENERATOR in page.read_text()


# ---------------------------------------------------------------------------- large sweeps
def big_sweep(root: Path, cells: int, baseline: str | None = None) -> Path:
    """``cells`` cells of two finished seeds; cell i's runs score i and i + 0.5 (the last
    cell is the best), and each has evaluations 30."""
    out = root / "big"
    entries = []
    for i in range(cells):
        for seed, value in ((1, float(i)), (2, i + 0.5)):
            name = f"c{i:03d}-{seed}"
            fake_run(out / name, seed, value)
            entries.append({"run": name, "cell": f"c{i:03d}", "labels": {"i": str(i)},
                            "seed": seed})
    record = {"label": "big", "metrics": ["best", "evaluations"], "cells": entries}
    if baseline:
        record["baseline"] = baseline
    (out / "sweep.json").write_text(json.dumps(record))
    return out


def test_a_sweep_of_many_cells_tests_against_the_best_and_the_baseline_only(tmp_path):
    from evobots.report import html, stats
    from evobots.report.sweep_data import load_sweep_dir

    n = html.FULL_CELLS + 5
    sweep = big_sweep(tmp_path, n, baseline="3")
    said: list[str] = []
    paths = html.write_report(sweep, progress=said.append)
    best, base = f"c{n - 1:03d}", "c003"
    note = (f"{n} cells, more than {html.FULL_CELLS}: each cell is tested against the best "
            f"cell ({best}) and the baseline ({base}, the sweep's baseline) only, "
            f"{2 * (n - 1) - 1} pairs, and the p-values are Holm-corrected over those pairs.")
    assert said == [f"{sweep}: {n} cells: statistics",
                    f"{sweep}: {n} cells: {2 * (n - 1) - 1} pairwise tests per metric (each "
                    "cell against the best cell and the baseline)",
                    f"{sweep}: writing {sweep / 'report.html'}"]
    page = paths[0].read_text()
    assert f'<p class="capped" id="comparisons-note">{escape(note)}</p>' in page
    md = paths[1].read_text()
    assert md.count(note) == 1
    pairs = [m.groups() for m in re.finditer(r"^\| (c\d{3}) \| (c\d{3}) \|", md, re.M)]
    # Best fitness and evaluations: each cell against the two, the two against each other once.
    expected = [(best, f"c{i:03d}") for i in range(n - 1)] + [
        (base, f"c{i:03d}") for i in range(n) if i not in (3, n - 1)]
    assert pairs == expected * 2
    # The numbers of one scipy test per pair.
    from scipy.stats import mannwhitneyu

    data = load_sweep_dir(sweep)
    samples = {c.label: c.fitness() for c in data.cells}
    some = stats.mann_whitney_holm(samples, [(base, "c010"), (best, "c000")])
    for c in some:
        res = mannwhitneyu(samples[c.a], samples[c.b], alternative="two-sided")
        assert (c.u, c.p, c.a12) == (res.statistic, res.pvalue,
                                     stats.vargha_delaney_a(samples[c.a], samples[c.b]))
    # Curves and champions: the ten best cells and the baseline.
    shown = [f"c{i:03d}" for i in range(n - 1, n - 11, -1)] + [base]
    assert [line.split(":")[0] for line in re.findall(r"<h3>([^<]*)</h3>", page)] == sorted(
        shown)
    assert page.count(f"shown are the 10 best cells by mean best fitness and the baseline "
                      f"({base}).") == 2
    # Again: its own page and summaries (with the other metric's columns) are replaced.
    assert paths[2].read_text().splitlines()[0].endswith(",evaluations_ci_high")
    assert html.write_report(sweep) == paths


def test_a_small_sweep_tests_every_pair_and_says_nothing(tmp_path):
    from evobots.report import html
    from evobots.report.sweep_data import (
        comparisons,
        load_sweep_dir,
        summarise_cell,
        summary_markdown,
    )

    sweep = big_sweep(tmp_path, 4)
    said: list[str] = []
    paths = html.write_report(sweep, progress=said.append)
    assert said == []
    data = load_sweep_dir(sweep)
    rows = [summarise_cell(c) for c in data.cells]
    assert paths[1].read_text() == summary_markdown(data, rows, comparisons(data.cells))
    assert "capped" not in paths[0].read_text()
