"""`evobots report`: the summary statistics of a sweep with known fitness values, the files
it writes, folders without sweep.json, single runs, and the page in real headless Chromium
(no console errors, no network, the tables, images and videos, the CI shown)."""

from __future__ import annotations

import csv
import html
import json
import os
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from evobots.config import run_config_header
from evobots.report import stats
from evobots.report.sweep_data import number
from evobots.runs.store import RunStore
from evobots.runs.sweep import load_sweep, run_sweep

from . import gl

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]

#: The known sweep: each cell's best fitness per seed; the target is 8.
LOW = [1.0, 2.0, 3.0, 4.0, 10.0]
HIGH = [5.0, 6.0, 7.0, 8.0, 9.0]
TARGET = 8.0


def fake_run(root: Path, seed: int, best: float, *, finished: bool = True, rate: float = 0.1,
             labels: tuple[str, ...] = ()) -> None:
    """A run directory written through the store, whose best fitness is ``best``, reached
    in its third and last generation; "evaluations to success" is ten times the best."""
    store = RunStore(root)
    root.mkdir(parents=True)
    store.config.write_text(run_config_header("known") + 'environment = "onemax"\n'
                            f'optimizer = "es"\nseed = {seed}\n[es]\n'
                            f"mutation_rate = {rate}\ntarget_fitness = {TARGET}\n")
    store.start_files()
    for g, value in enumerate([best - 2, best - 1, best]):
        store.append_generation({"generation": g, "evaluations": 10 * (g + 1), "best": value,
                                 "mean": value - 1, "min": value - 2, "std": 0.5,
                                 "diversity": 0.1, "best_ever": value, "wall_s": 0.0},
                                np.array([value]))
    if finished:
        store.write_best({"environment": "onemax", "preset": "known", "seed": seed,
                          "fitness": best, "info": {"labels": list(labels)},
                          "generations": 3, "evaluations": 30, "stop_reason": "generations",
                          "evaluations_to_success": int(10 * best) if best >= TARGET else None})


@pytest.fixture
def known_sweep(tmp_path: Path) -> Path:
    """Two cells of five finished seeds, a run the results database says failed and one
    never started."""
    out = tmp_path / "known"
    cells = []
    for cell, rate, values in (("Low", 0.01, LOW), ("High", 0.2, HIGH)):
        for seed, value in enumerate(values, 1):
            name = f"{cell}{seed:02d}"
            fake_run(out / name, seed, value, rate=rate,
                     labels=("sliding",) if value == 10.0 else ())
            cells.append({"run": name, "cell": cell, "labels": {"rate": cell},
                          "overrides": {"es.mutation_rate": rate}, "seed": seed})
    fake_run(out / "High06", 6, 3.0, finished=False, rate=0.2)
    cells += [{"run": "High06", "cell": "High", "labels": {"rate": "High"},
               "overrides": {"es.mutation_rate": 0.2}, "seed": 6},
              {"run": "Low06", "cell": "Low", "labels": {"rate": "Low"},
               "overrides": {"es.mutation_rate": 0.01}, "seed": 6}]
    (out / "sweep.json").write_text(json.dumps({
        "label": "known", "description": "Known fitness values", "source": "test",
        "base": "onemax", "metrics": ["best", "evaluations_to_success"], "cells": cells}))
    record_statuses(out, cells, {"Low01": ("finished", None),
                                 "High06": ("failed", "RuntimeError: the worker died\nmore")})
    return out


def record_statuses(out: Path, cells: list[dict], told: dict[str, tuple[str, str | None]],
                    db: str | None = None) -> None:
    """The sweep's results database as its driver writes it (``db``, else OUT/results.db,
    recorded in sweep-id.json) holding the runs of ``told`` (of ``cells``), each with its
    status and error; the others have no row, as before a sweep lists them."""
    from types import SimpleNamespace

    from evobots.runs.db import ResultsDB, database_url
    from evobots.runs.summary import read_run_summary
    from evobots.runs.sweep import sweep_identity

    results = ResultsDB(database_url(db, out), writer=True)
    try:
        sweep_id = results.ensure_sweep(sweep_identity(out, db), name="known",
                                        description="", source="test", spec="",
                                        base="onemax", metrics=["best"], out=out)
        ids = results.ensure_runs(sweep_id, [
            SimpleNamespace(name=c["run"], cell_label=c["cell"], overrides=c["overrides"],
                            labels=c["labels"], seed=c["seed"])
            for c in cells if c["run"] in told])
        for name, (status, error) in told.items():
            results.record(ids[name], status=status, error=error, host="test", started=None,
                           finished=None, data=read_run_summary(out / name))
    finally:
        results.close()


MEDIA_SWEEP = """
description = "Tiny CGP quadruped"
base = "quadruped-cgp"
seeds = 1
name = "{rate}-{seed:02d}"
[set]
"ga.population" = 3
"ga.generations" = 2
"physics.seconds" = 0.3
"physics.settle" = 0.1
[axes.rate]
Low = { "ga.mutation_rate" = 0.05 }
High = { "ga.mutation_rate" = 0.5 }
"""


@pytest.fixture(scope="module")
def media_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real sweep whose champions have a still, an mp4, a CGP diagram and C code."""
    gl.require()
    root = tmp_path_factory.mktemp("media")
    spec = root / "tiny.toml"
    spec.write_text(MEDIA_SWEEP)
    sweep = load_sweep(str(spec))
    out = root / "out"
    run_sweep(sweep, out)
    return out


class _Links(HTMLParser):
    """Every src and href of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.urls += [v or "" for k, v in attrs if k in ("src", "href")]


def external_links(page: str) -> list[str]:
    parser = _Links()
    parser.feed(page)
    found = [u[:60] for u in parser.urls if not u.startswith("data:")]
    return found + re.findall(r"url\((?!['\"]?data:)[^)]*\)|@import", page)


# ---------------------------------------------------------------------------- no browser
def test_known_sweep_summary_ci_success_and_tests(known_sweep, run_cli):
    r = run_cli("report", str(known_sweep))
    assert r.returncode == 0, r.stderr
    page = (known_sweep / "report.html").read_text()
    rows = {row["cell"]: row for row in csv.DictReader((known_sweep / "summary.csv").open())}
    assert list(rows) == ["Low", "High"]
    for cell, values in (("Low", LOW), ("High", HIGH)):
        row = rows[cell]
        lo, hi = stats.bootstrap_ci(values)
        assert (float(row["ci_low"]), float(row["ci_high"])) == (lo, hi)
        assert lo < np.mean(values) < hi
        assert float(row["mean"]) == np.mean(values)
        assert float(row["median"]) == np.median(values)
        assert float(row["best"]) == max(values)
        assert (row["finished"], row["runs"]) == ("5", "6")
        assert f"[{number(lo)}, {number(hi)}]" in page
    assert float(rows["Low"]["success_rate"]) == 0.2 and rows["High"]["success_rate"] == "0.4"
    assert rows["Low"]["evaluations_to_success"] == "100.0"
    assert rows["High"]["evaluations_to_success"] == "85.0"
    # The sweep's other metric: over the successful runs only.
    assert rows["High"]["evaluations_to_success_mean"] == "85.0"
    lo, hi = stats.bootstrap_ci([80, 90])
    assert (rows["High"]["evaluations_to_success_ci_low"],
            rows["High"]["evaluations_to_success_ci_high"]) == (repr(lo), repr(hi))
    assert rows["Low"]["champion"] == "Low05" and rows["High"]["champion"] == "High05"
    md = (known_sweep / "summary.md").read_text()
    (pair,) = stats.mann_whitney_holm({"Low": LOW, "High": HIGH})
    assert f"| Low | High | {number(pair.u, 6)} | {number(pair.p, 3)} |" in md
    assert pair.a12 == stats.vargha_delaney_a(LOW, HIGH) and pair.a12 < 0.5
    assert "| High06 | High | failed | RuntimeError: the worker died |" in md
    assert "| Low06 | Low | not started |" in md
    assert "## evaluations_to_success" in md and "| High | 2 | 85 | 85 | 80 | 90 |" in md
    assert external_links(page) == []
    assert "sliding" in page


def test_a_folder_of_runs_without_sweep_json_is_grouped_by_config(known_sweep, run_cli):
    (known_sweep / "sweep.json").unlink()
    (known_sweep / "Low03" / "best.json").write_text("{")
    out = known_sweep / "elsewhere" / "r.html"
    r = run_cli("report", str(known_sweep), "--out", str(out))
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out.parent / "r.summary.csv").open()))
    by_cell = {row["cell"]: row for row in rows}
    assert set(by_cell) == {"es.mutation_rate=0.01", "es.mutation_rate=0.2"}
    assert by_cell["es.mutation_rate=0.01"]["best"] == "10.0"
    assert (by_cell["es.mutation_rate=0.01"]["finished"],
            by_cell["es.mutation_rate=0.01"]["runs"]) == ("4", "5")
    md = (out.parent / "r.summary.md").read_text()
    assert "| Low03 | es.mutation_rate=0.01 | unreadable best.json |" in md
    assert by_cell["es.mutation_rate=0.2"]["runs"] == "6"


def test_a_folder_that_is_neither_a_run_nor_a_sweep_is_one_line(tmp_path, run_cli):
    (tmp_path / "empty").mkdir()
    r = run_cli("report", str(tmp_path / "empty"))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and str(tmp_path / "empty") in r.stderr
    assert "Traceback" not in r.stderr and "neither a run" in r.stderr
    r = run_cli("report", str(tmp_path / "missing"))
    assert r.returncode == 2 and "no such folder" in r.stderr


def test_a_run_report_has_its_curves_champion_and_code(media_sweep, run_cli, tmp_path):
    run = media_sweep / "Low-01"
    out = tmp_path / "run.html"
    r = run_cli("report", str(run), "--out", str(out))
    assert r.returncode == 0, r.stderr
    page = out.read_text()
    code = (run / "controller.c").read_text()
    assert "<pre" in page and html.escape(code) in page
    assert page.count("data:video/mp4;base64,") == 1 and "data:image/svg+xml" in page
    assert external_links(page) == []
    assert not (tmp_path / "summary.md").exists()


def test_a_run_without_fitness_png_gets_its_curve_drawn(known_sweep, run_cli):
    assert run_cli("report", str(known_sweep / "Low05")).returncode == 0
    page = (known_sweep / "Low05" / "report.html").read_text()
    assert '<img id="curves" src="data:image/svg+xml;base64,' in page
    assert "<span>sliding</span>" in page and "<td>Evaluations to success</td><td>100</td>" in page
    assert run_cli("report", str(known_sweep / "High06")).returncode == 0
    assert "<td>Status</td><td>unfinished</td>" in (known_sweep / "High06" / "report.html"
                                                    ).read_text()


# ---------------------------------------------------------------------------- browser
def chromium():
    """Playwright's sync API with Debian's Chromium; skip (fail under CI) without them."""
    reason = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        reason = "playwright is not installed (pip install playwright; never `playwright install`)"
    if reason is None and not CHROMIUM.exists():
        reason = f"{CHROMIUM} is missing (apt-get install chromium)"
    if reason:
        if gl.under_ci():
            pytest.fail(f"{reason} (CI=true: the browser test must not skip)", pytrace=False)
        print(f"skipped: {reason}")
        pytest.skip(reason)
    return sync_playwright


def open_page(browser, path: Path):
    """The report in a new page; returns it with its console errors and requested URLs."""
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    errors: list[str] = []
    requests: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda req: requests.append(req.url))
    page.goto(path.resolve().as_uri(), wait_until="load")
    return page, errors, requests


def test_the_report_in_headless_chromium(media_sweep, known_sweep, tmp_path, run_cli):
    sync_playwright = chromium()
    assert run_cli("report", str(media_sweep)).returncode == 0
    assert run_cli("report", str(known_sweep)).returncode == 0
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page, errors, requests = open_page(browser, media_sweep / "report.html")
            assert page.locator("#summary tbody tr").count() == 2
            assert page.locator("#comparisons tbody tr").count() == 1
            assert page.locator("#runs tbody tr").count() == 2
            # Curves, and each champion's still and CGP diagram, all decoded.
            assert page.locator("img").count() == 5
            assert page.evaluate("Array.from(document.images).every("
                                 "i => i.complete && i.naturalWidth > 0)")
            assert page.locator("video[controls]").count() == 2
            page.wait_for_function("Array.from(document.querySelectorAll('video')).every("
                                   "v => v.readyState >= 2 || v.error)", timeout=10_000)
            assert page.evaluate("Array.from(document.querySelectorAll('video')).map("
                                 "v => [v.error === null, v.duration > 0])") == [[True] * 2] * 2
            shot = tmp_path / "report.png"
            page.screenshot(path=str(shot), full_page=True)
            assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 10_000
            if os.environ.get("EVOBOTS_KEEP_SCREENSHOT"):
                shutil.copy(shot, os.environ["EVOBOTS_KEEP_SCREENSHOT"])
            assert errors == []
            assert [u[:40] for u in requests if not u.startswith(("file:", "data:"))] == []

            page, errors, requests = open_page(browser, known_sweep / "report.html")
            for cell, values in (("Low", LOW), ("High", HIGH)):
                lo, hi = stats.bootstrap_ci(values)
                row = page.locator(f'#summary tr[data-key="{cell}"] td')
                assert row.nth(5).inner_text() == f"[{number(lo)}, {number(hi)}]"
                assert row.nth(2).inner_text() == number(float(np.mean(values)))
            assert page.locator("#metric-evaluations_to_success tbody tr").count() == 2
            assert page.locator("#unfinished tbody tr").count() == 2
            failed = page.locator('#unfinished tr[data-key="High06"]').inner_text()
            assert "failed" in failed and "RuntimeError: the worker died" in failed
            assert errors == []
            assert [u[:40] for u in requests if not u.startswith(("file:", "data:"))] == []
        finally:
            browser.close()
