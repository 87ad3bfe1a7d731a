"""Sweeps that must not mix configs or overwrite files: one line, its exit status, nothing
changed.

Each refused case starts from a copy of a small finished sweep (``s/``, made once from
``om.toml``), lays out what a user would have (an edited sweep file, another sweep's file,
folders of their own files, a hand-edited ``sweep-id.json``), runs one ``evobots sweep`` in
this process from that folder and checks its exact one-line message, its exit status, and
that every file and folder there is as it was: same sha256, nothing added, nothing left
behind. The cases that run (a dead holder taken over, unfinished runs kept out of the
averages, a sweep edited since) check that table.md, ``--status`` and the report agree.
"""

from __future__ import annotations

import gc
import hashlib
import json
import shlex
import shutil
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from evobots.cli import main
from evobots.registry import EXECUTORS
from evobots.runs.executors import LocalExecutor, execute

from .cli_helpers import evobots

SETTINGS = """
[set]
"onemax.bits" = 12
"ga.population" = 6
"ga.generations" = 3
"""

OM = """
description = "a tiny onemax sweep"
base = "onemax"
seeds = 2
name = "r{seed:02d}"
""" + SETTINGS + """
[quick]
"ga.generations" = 2
"""


def snapshot(root: Path) -> dict[str, str]:
    """Every path below ``root``: a file's sha256, "dir" for a folder."""
    return {str(p.relative_to(root)): ("dir" if p.is_dir() else
                                       hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding om.toml and its finished sweep s/ (2 runs), made once."""
    root = tmp_path_factory.mktemp("base")
    (root / "om.toml").write_text(OM)
    assert main(["sweep", str(root / "om.toml"), "--out", str(root / "s"), "--quiet"]) == 0
    gc.collect()
    return root


@pytest.fixture
def here(finished: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the finished sweep, the current folder."""
    copy = tmp_path / "w"
    shutil.copytree(finished, copy)
    monkeypatch.chdir(copy)
    return copy


# ---------------------------------------------------------------------------- setups
def write(name: str, text: str) -> Callable[[Path], None]:
    def setup(root: Path) -> None:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return setup


def sweep_file(extra: str = "", head: str = "") -> Callable[[Path], None]:
    """t.toml: a one-seed onemax sweep with ``head`` (top-level keys) and ``extra``
    (tables) in it."""
    return write("t.toml", f'base = "onemax"\nseeds = 1\n{head}\n{SETTINGS}\n{extra}\n')


def steps(*setups: Callable[[Path], None]) -> Callable[[Path], None]:
    def setup(root: Path) -> None:
        for s in setups:
            s(root)
    return setup


def edit(name: str, old: str, new: str) -> Callable[[Path], None]:
    def setup(root: Path) -> None:
        text = (root / name).read_text()
        assert old in text
        (root / name).write_text(text.replace(old, new, 1))
    return setup


class StopAfterOne(LocalExecutor):
    """Finishes its first job, then the user presses Ctrl-C."""

    def run(self, jobs, done, start=None):
        assert start is not None and start(jobs[0])
        done(execute(jobs[0]))
        raise KeyboardInterrupt


def interrupted_quick(root: Path) -> None:
    """Ctrl-C inside a --quick sweep of 3 seeds: its carry-on hint, kept in hint.txt."""
    EXECUTORS.register("stop-after-one", StopAfterOne)
    (root / "q.toml").write_text(OM)
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["sweep", "q.toml", "--out", "qs", "--quick", "--seeds", "3",
                     "--workers", "1", "--executor", "stop-after-one", "--quiet"])
    gc.collect()
    assert code == 130
    line = err.getvalue().strip().splitlines()[-1]
    hint = line.split("`")[1]
    assert hint == ("evobots sweep q.toml --out qs --quick --seeds 3 --workers 1 "
                    "--executor stop-after-one --quiet"), line
    (root / "hint.txt").write_text(hint)


def carry_on_without_quick(root: Path) -> list[str]:
    words = shlex.split((root / "hint.txt").read_text())[1:]
    words.remove("--quick")
    return words


def finished_run_of_mine(root: Path) -> None:
    assert main(["run", "onemax", "--set", "ga.generations=2", "--set", "onemax.bits=10",
                 "--set", "ga.population=6", "--out", "mine", "--quiet"]) == 0
    gc.collect()


@dataclass
class Case:
    setup: Callable[[Path], None] | None
    #: The command's arguments after ``evobots`` (or a function of the folder giving them).
    args: list[str] | Callable[[Path], list[str]]
    #: The one line on stderr after "evobots: error: ".
    message: str
    status: int = 2
    #: Paths the command may add (a database's -wal/-shm files while opening it).
    may_add: set[str] = field(default_factory=set)


STRETCH = "x" * 300

CASES: dict[str, Case] = {
    # A sweep folder holds one sweep, and a sweep reuses only runs of its own config.
    "another sweep into the folder": Case(
        write("x2.toml", 'base = "x-squared"\nseeds = 2\nname = "r{seed:02d}"\n'),
        ["sweep", "x2.toml", "--out", "s"],
        "--out s: holds the sweep 'om' (base 'onemax'), not 'x2' (base 'x-squared'); a sweep "
        "folder holds one sweep: give another --out"),
    "another sweep of the same name": Case(
        write("other/om.toml", 'base = "x-squared"\nseeds = 2\nname = "r{seed:02d}"\n'
              '[set]\n"ga.population" = 6\n"ga.generations" = 3\n'),
        ["sweep", "other/om.toml", "--out", "s"],
        "s/r01: environment.kind is 'onemax' there, the sweep now asks for 'x-squared'; a sweep "
        "reuses only runs of its own config: undo the edit, or give another --out"),
    "[set] ga.generations edited": Case(
        edit("om.toml", '"ga.generations" = 3', '"ga.generations" = 2'),
        ["sweep", "om.toml", "--out", "s"],
        "s/r01: optimizer.generations is 3 there, the sweep now asks for 2; a sweep reuses only "
        "runs of its own config: undo the edit, or give another --out"),
    "a --quick sweep carried on without --quick": Case(
        interrupted_quick, carry_on_without_quick,
        "qs/r01: optimizer.generations is 2 there, the sweep now asks for 3 (it was made with "
        "--quick: add --quick); a sweep reuses only runs of its own config: undo the edit, "
        "or give another --out"),
    "a full sweep carried on with --quick": Case(
        None, ["sweep", "om.toml", "--out", "s", "--quick"],
        "s/r01: optimizer.generations is 3 there, the sweep now asks for 2 (it was made without "
        "--quick: drop --quick); a sweep reuses only runs of its own config: undo the edit, "
        "or give another --out"),
    # --out never writes over the user's files (as run --out).
    "--out a folder of the user's files": Case(
        steps(write("mine/table.md", "my notes"), write("mine/fitness.png", "my picture")),
        ["sweep", "om.toml", "--out", "mine"],
        "--out mine: the folder holds files and no evobots sweep (fitness.png, table.md); "
        "give a new or empty folder, or --force to write the sweep's files (table.md, "
        "table.csv, fitness.png...) among them"),
    "--out '' (the current folder)": Case(
        None, ["sweep", "om.toml", "--out", ""],
        "--out .: the folder holds files and no evobots sweep (om.toml, s); give a new or "
        "empty folder, or --force to write the sweep's files (table.md, table.csv, "
        "fitness.png...) among them"),
    "--out a run directory": Case(
        finished_run_of_mine, ["sweep", "om.toml", "--out", "mine"],
        "--out mine: is a run directory (best.json, checkpoint, config.toml, ...); give a new "
        "or empty folder for the sweep"),
    "--out a run directory, --force": Case(
        finished_run_of_mine, ["sweep", "om.toml", "--out", "mine", "--force"],
        "--out mine: is a run directory (best.json, checkpoint, config.toml, ...); give a new "
        "or empty folder for the sweep"),
    "--out a run of the sweep": Case(
        None, ["sweep", "om.toml", "--out", "s/r01"],
        "--out s/r01: is a run directory (best.json, checkpoint, config.toml, ...); give a "
        "new or empty folder for the sweep"),
    "--out below a file": Case(
        write("afile", "mine"), ["sweep", "om.toml", "--out", "afile/x"],
        "--out afile/x: cannot create the folder afile/x (Not a directory)"),
    "--out a file": Case(
        write("afile", "mine"), ["sweep", "om.toml", "--out", "afile"],
        "--out afile: is a file, not a folder"),
    # [[plots]] files are checked when the sweep file loads.
    "plot file outside the folder": Case(
        sweep_file('[[plots]]\nx = "ga.population"\nfile = "../../escaped.png"'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: plots[0].file = '../../escaped.png': give a plain file name (no folders), "
        "written into the sweep folder"),
    "plot file in a subfolder": Case(
        sweep_file('[[plots]]\nx = "ga.population"\nfile = "sub/x.png"'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: plots[0].file = 'sub/x.png': give a plain file name (no folders), written "
        "into the sweep folder"),
    "plot file fitness.png": Case(
        sweep_file('[[plots]]\nx = "ga.population"\nfile = "fitness.png"'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: plots[0].file = 'fitness.png': the sweep's own file; give another name"),
    "plot file table.md": Case(
        sweep_file('[[plots]]\nx = "ga.population"\nfile = "table.md"'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: plots[0].file = 'table.md': the sweep's own file; give another name"),
    "two plots into one file": Case(
        sweep_file('[[plots]]\nx = "ga.population"\n[[plots]]\nx = "ga.population"\n'
                   'lines = "onemax.bits"'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: plots[1]: draws into 'fitness-vs-population.png', as plots[0] does; give "
        "one of them another file"),
    # The runs are counted before any is made.
    "a grid of 1000 x 1000 values": Case(
        sweep_file('[grid]\n"ga.mutation_rate" = [{}]\n"ga.crossover_rate" = [{}]'.format(
            ", ".join(str(i / 1000) for i in range(1000)),
            ", ".join(str(i / 1000) for i in range(1000)))),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: the sweep has 1,000,000 runs (cells x seeds), more than the limit of "
        "10,000; give --max-runs 1000000 to run them all, or fewer values"),
    "more runs than --max-runs": Case(
        None, ["sweep", "om.toml", "--out", "s", "--seeds", "4", "--max-runs", "3"],
        "om.toml: the sweep has 4 runs (cells x seeds), more than the limit of 3; give "
        "--max-runs 4 to run them all, or fewer values"),
    # Sweep files: one line naming the key, before anything is written.
    "name indexing the seed": Case(
        sweep_file(head='name = "{seed[0]}"'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: name = '{seed[0]}': {seed[0]} is not a field; name the seed or an axis, as "
        "{seed:02d} or {population}"),
    "name with a NUL": Case(
        sweep_file(head='name = "a\\u0000{seed}"'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: name: holds a NUL character, which no file name may"),
    "name of a huge width": Case(
        sweep_file(head='name = "{seed:>100000000}"'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: name = '{seed:>100000000}': the field {seed} asks for 100000000 characters, "
        "more than a file name holds (255 bytes)"),
    "name over 255 bytes": Case(
        sweep_file(head=f'name = "{STRETCH}{{seed}}"'), ["sweep", "t.toml", "--out", "n"],
        f"t.toml: name = '{STRETCH[:75]}...' gives a run name of 301 bytes "
        f"('{STRETCH[:35]}...'), more than a file name holds (255)"),
    "a grid key named seed": Case(
        sweep_file('[grid]\n"seed" = [1, 2]'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: grid.seed: 'seed' is the run's seed, not an axis; list the seeds in "
        "seeds = [...]"),
    "an axis named seed": Case(
        sweep_file('[axes.seed]\nA = { "ga.population" = 6 }'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: axes.seed: 'seed' is the run's seed, not an axis; list the seeds in "
        "seeds = [...]"),
    "grid values of one label": Case(
        sweep_file('[grid]\n"ga.mutation_rate" = [0.1, 0.1000001]'),
        ["sweep", "t.toml", "--out", "n"],
        "t.toml: grid.ga.mutation_rate: the values 0.1 and 0.1000001 round to the same text "
        "'0.1' in run names and cell labels; give values that differ in their first 6 "
        "digits"),
    "a grid value twice": Case(
        sweep_file('[grid]\n"ga.population" = [6, 8, 6]'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: grid.ga.population: lists the value 6 twice"),
    "seeds = true": Case(
        write("t.toml", 'base = "onemax"\nseeds = true\n'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: seeds = true: input should be a valid integer"),
    "seeds = '3'": Case(
        write("t.toml", 'base = "onemax"\nseeds = "3"\n'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: seeds = '3': input should be a valid integer"),
    "a typo in [quick] without --quick": Case(
        sweep_file('[quick]\n"ga.popluation" = 3'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: quick: optimizer.popluation = 3: unknown key (allowed: crossover, crossover_rate, "
        "elitism, generation_gap, generations, kind, mutation_probability, mutation_rate, "
        "mutations_per_generation, population, scaling, scaling_c, scaling_range, selection, "
        "stagnation, target_fitness, tournament_size)"),
    "a baseline typo": Case(
        sweep_file('[axes.rate]\nLow = { "ga.mutation_rate" = 0.01 }\n'
                   'High = { "ga.mutation_rate" = 0.2 }', head='baseline = "low"\n'
                   'name = "{rate}{seed}"'), ["sweep", "t.toml", "--out", "n"],
        "t.toml: baseline = 'low': not a value of the axis rate (Low, High)"),
    # The results database and the sweep's record of it.
    "--db in a folder that does not exist": Case(
        None, ["sweep", "om.toml", "--out", "n", "--db", "sqlite:////nonexistent/dir/x.db"],
        "--db sqlite:////nonexistent/dir/x.db: cannot create the results database (no "
        "folder /nonexistent/dir)"),
    "--db mysql:// without its driver": Case(
        None, ["sweep", "om.toml", "--out", "n", "--db", "mysql://me:secret@dbhost/x"],
        "--db mysql://me:***@dbhost/x: its driver is not installed (MySQLdb); install it "
        "with pip, or use sqlite:///PATH or postgresql://"),
    "--db sqlite:// (in memory)": Case(
        None, ["sweep", "om.toml", "--out", "n", "--db", "sqlite://"],
        "--db sqlite://: an in-memory database is gone when the sweep ends; give a file "
        "(sqlite:///PATH) or a server"),
    "--db a damaged file, --out new folders": Case(
        write("bad.db", "not a database"),
        ["sweep", "om.toml", "--out", "new/deeper", "--db", "sqlite:///bad.db"],
        "--db sqlite:///bad.db: file is not a database"),
    "a damaged results.db, no --db": Case(
        write("s/results.db", "not a database"), ["sweep", "om.toml", "--out", "s"],
        "s/results.db: file is not a database", may_add={"s/results.db-wal",
                                                         "s/results.db-shm"}),
    "sweep-id.json holding []": Case(
        write("s/sweep-id.json", "[]"), ["sweep", "om.toml", "--out", "s"],
        "s/sweep-id.json: unreadable or not a JSON object; it records the sweep's key in its "
        "results database (remove it to start a new record)"),
    'sweep-id.json holding {"db": 5}': Case(
        write("s/sweep-id.json", '{"db": 5}'), ["sweep", "om.toml", "--out", "s"],
        "s/sweep-id.json: db = 5: not a string; the file records the sweep's key in its "
        "results database (remove it to start a new record)"),
    "--status of sweep-id.json holding []": Case(
        write("s/sweep-id.json", "[]"), ["sweep", "--status", "s"],
        "s/sweep-id.json: unreadable or not a JSON object; it records the sweep's key in its "
        "results database (remove it to start a new record)"),
    '--status of sweep-id.json holding {"db": 5}': Case(
        write("s/sweep-id.json", '{"db": 5}'), ["sweep", "--status", "s"],
        "s/sweep-id.json: db = 5: not a string; the file records the sweep's key in its "
        "results database (remove it to start a new record)"),
}


@pytest.mark.parametrize("case", CASES.values(), ids=list(CASES))
def test_a_refused_sweep_is_one_line_and_changes_nothing(here, capsys, case):
    if case.setup is not None:
        case.setup(here)
    args = case.args(here) if callable(case.args) else case.args
    before = snapshot(here)
    started = time.monotonic()
    code, _, err = evobots(capsys, *args)
    assert err.splitlines() == [f"evobots: error: {case.message}"], err
    assert code == case.status
    assert time.monotonic() - started < 30
    after = snapshot(here)
    added = set(after) - set(before) - case.may_add
    assert not added, added
    assert {k: v for k, v in after.items() if k in before} == before


# ---------------------------------------------------------------------------- runs
def test_force_writes_a_sweep_among_the_users_files_and_keeps_theirs(here, capsys):
    (here / "mine").mkdir()
    (here / "mine" / "notes.txt").write_text("my notes")
    code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "mine", "--force")
    assert code == 0, err
    assert (here / "mine" / "notes.txt").read_text() == "my notes"
    assert (here / "mine" / "r02" / "best.json").exists()
    # The folder is the sweep's now: no --force needed again.
    assert evobots(capsys, "sweep", "om.toml", "--out", "mine")[0] == 0


def test_the_carry_on_hint_names_every_flag_and_hides_the_password():
    import argparse

    from evobots.commands.sweeps import carry_on

    args = argparse.Namespace(spec="my sweep.toml", quick=True, seeds=4, workers=2,
                              executor="ray", address="10.0.0.5:6379",
                              db="postgresql://me:secret@dbhost/evobots", max_runs=None,
                              quiet=False, trust=False)
    assert carry_on(args, Path("runs/sw")) == (
        "evobots sweep 'my sweep.toml' --out runs/sw --quick --seeds 4 --workers 2 "
        "--executor ray --address 10.0.0.5:6379 --db 'postgresql://me:***@dbhost/evobots'")


def test_a_relative_base_is_read_from_the_sweep_files_folder(here, capsys):
    (here / "sub").mkdir()
    (here / "sub" / "my.toml").write_text('environment = "onemax"\n[onemax]\nbits = 10\n'
                                          '[ga]\npopulation = 6\ngenerations = 2\n')
    (here / "sub" / "rel.toml").write_text('base = "my.toml"\nseeds = 1\n')
    code, _, err = evobots(capsys, "sweep", "sub/rel.toml", "--out", "rel", "--quiet")
    assert code == 0, err
    assert err == ""  # --quiet: no progress lines
    assert "bits = 10" in (here / "rel" / "01" / "config.toml").read_text()


def _running(db: Path, name: str, host: str, pid: int) -> None:
    with sqlite3.connect(db) as conn:
        conn.execute("update runs set status = 'running', heartbeat = ?, host = ?, pid = ? "
                     "where name = ?", (time.time() + 5, host, pid, name))


def test_a_run_held_by_a_dead_process_is_taken_over_and_a_live_one_is_not(here, capsys):
    import socket

    host = socket.gethostname()
    (here / "s" / "r01" / "best.json").unlink()
    (here / "s" / "r02" / "best.json").unlink()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        # A fresh heartbeat, as right after kill -9: only the process tells them apart.
        _running(here / "s" / "results.db", "r01", host, dead.pid)
        _running(here / "s" / "results.db", "r02", host, live.pid)
        code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "s")
        assert code == 1, err
        assert f"r01: its sweep process ({host}, pid {dead.pid}) is gone; taking it over" \
            in err and "[1/2] r01: resuming" in err
        assert f"r02: another sweep process ({host}, pid {live.pid}) holds it, left alone" \
            in err
        assert err.splitlines()[-1].startswith("evobots: 1 of 2 runs are held by another "
                                               "sweep process and did not run here;")
        assert (here / "s" / "r01" / "best.json").exists()
        assert not (here / "s" / "r02" / "best.json").exists()
    finally:
        live.kill()
        live.wait()


def test_unfinished_runs_are_shown_and_left_out_of_the_table_as_of_the_report(here, capsys):
    """A run still held elsewhere (so not resumed) is in table.md, marked, and in no mean or
    interval: table.md and the report count the same runs."""
    from evobots.report.sweep_data import load_sweep_dir, summarise_cell

    text = (here / "om.toml").read_text().replace('name = "r{seed:02d}"',
                                                  'name = "r{seed:02d}"\ntable = "cells"')
    (here / "om.toml").write_text(text)
    (here / "s" / "r01" / "best.json").unlink()
    _running(here / "s" / "results.db", "r01", "elsewhere", 1)
    code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "s")
    assert code == 1, err
    r02 = json.loads((here / "s" / "r02" / "best.json").read_text())["fitness"]
    row = (here / "s" / "table.md").read_text().splitlines()[4]
    assert row == (f"| {r02:.4g} | [{r02:.4g}, {r02:.4g}] | 1 of 2 | 1 unfinished (r01), "
                   "not counted |")
    csv_row = (here / "s" / "table.csv").read_text().splitlines()[1].split(",")
    assert float(csv_row[0]) == r02 and csv_row[3] == "1"
    cell = summarise_cell(load_sweep_dir(here / "s").cells[0])
    assert (cell.finished, cell.runs, cell.mean) == (1, 2, r02)


def test_status_table_and_report_agree_after_an_edited_grid_and_fewer_seeds(here, capsys):
    from evobots.report.sweep_data import load_sweep_dir

    (here / "g.toml").write_text('base = "onemax"\nseeds = 2\nname = "p{population}-{seed}"\n'
                                 'table = "cells"\n[set]\n"onemax.bits" = 12\n'
                                 '"ga.generations" = 2\n[grid]\n"ga.population" = [6, 8]\n')
    assert evobots(capsys, "sweep", "g.toml", "--out", "g", "--quiet")[0] == 0
    edit("g.toml", "[6, 8]", "[6, 10]")(here)
    assert evobots(capsys, "sweep", "g.toml", "--out", "g", "--seeds", "1", "--quiet")[0] == 0
    code, out, _ = evobots(capsys, "sweep", "--status", "g")
    lines = out.splitlines()
    assert code == 0 and [ln.split()[:2] for ln in lines[2:5]] == [
        ["6", "1"], ["10", "1"], ["total", "2"]]
    assert lines[5] == ("not counted: 3 runs of the database that the sweep as last run does "
                        "not have (an edited grid, fewer --seeds), as in table.md and "
                        "reports: p6-2, p8-1, p8-2")
    table = [r.split(" | ")[0].strip("| ") for r in
             (here / "g" / "table.md").read_text().splitlines()[4:]]
    report = load_sweep_dir(here / "g")
    assert table == [c.label for c in report.cells] == ["6", "10"]
    assert [len(c.runs) for c in report.cells] == [1, 1]


def test_a_sweep_made_before_config_hashes_is_adopted(here, capsys):
    """A sweep folder from before the database kept config hashes (no config_sha256 or pid
    column, and so from before the schema's versions): its runs are checked by their
    config.toml and skipped, and the database gets the columns."""
    db = here / "s" / "results.db"
    with sqlite3.connect(db) as conn:
        conn.execute("drop table alembic_version")
        conn.execute("alter table runs drop column config_sha256")
        conn.execute("alter table runs drop column pid")
    code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "s")
    assert code == 0, err
    assert err.count("finished before, skipped") == 2
    with sqlite3.connect(db) as conn:
        hashes = conn.execute("select config_sha256 from runs").fetchall()
    assert len(hashes) == 2 and all(h and len(h) == 64 for (h,) in hashes)


def test_a_sweep_of_other_workers_reuses_its_runs(here, capsys):
    # [run] keys (workers) never change results: not a change of config.
    code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "s", "--workers", "2")
    assert code == 0 and err.count("finished before, skipped") == 2, err



def test_a_pickled_checkpoint_of_an_earlier_evobots_resumes_only_with_trust(here, capsys):
    """A sweep folder from before checkpoints were data: its unfinished run fails, saying
    how to trust it, and resumes with --trust (its finished runs are skipped either way)."""
    import pickle

    from evobots.runs import statedata

    run = here / "s" / "r01"
    (run / "best.json").unlink()
    state = statedata.decode((run / "checkpoint").read_bytes())
    state["format"] = 3
    state["optimizer"]["best_origin"] = tuple(state["optimizer"]["best_origin"])
    (run / "checkpoint").write_bytes(pickle.dumps(state))
    code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "s")
    assert code == 1, err
    assert "[1/2] r01: failed: UserError: " in err and "[2/2] r02: finished before" in err
    assert "`evobots sweep om.toml --out s --trust` reads it once" in err
    code, _, err = evobots(capsys, "sweep", "om.toml", "--out", "s", "--trust")
    assert code == 0, err
    assert (run / "best.json").exists()
    assert (run / "checkpoint").read_bytes().startswith(statedata.ZIP_MAGIC)


def test_a_sweep_over_the_progress_size_says_how_far_its_expansion_got(tmp_path, capsys):
    from evobots.runs.sweep import PROGRESS_RUNS, load_sweep

    n = int(PROGRESS_RUNS ** 0.5) + 1
    path = tmp_path / "big.toml"
    path.write_text(
        'base = "onemax"\nname = "p{population}-m{mutation_rate}-{seed}"\nseeds = 1\n'
        f'[grid]\n"ga.population" = {list(range(10, 10 + n))}\n'
        f'"ga.mutation_rate" = {[round(0.0001 * i, 4) for i in range(1, n + 1)]}\n')
    cells = load_sweep(str(path)).cells(max_runs=None)
    assert len(cells) == n * n >= PROGRESS_RUNS
    lines = capsys.readouterr().err.splitlines()
    assert 9 <= len(lines) <= 11
    assert lines[-1] == f"{path}: expanding runs, {n * n:,} of {n * n:,}"
