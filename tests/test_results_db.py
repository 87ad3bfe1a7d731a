"""The sweep results database on SQLite: one row per cell x seed, reruns that add nothing,
failed runs recorded with their error, stale heartbeats resumed, --status, and readers
that never meet a locked database while the driver writes."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from evobots import cli
from evobots.registry import EXECUTORS
from evobots.runs import db as results_db
from evobots.runs.db import ResultsDB, database_url
from evobots.runs.executors import LocalExecutor, RunJob, execute
from evobots.runs.sweep import execute_sweep, load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "sweeps" / "onemax-grid.toml"


def explode(genomes: np.ndarray) -> np.ndarray:
    """A fitness function that crashes for 7-gene genomes, the way a buggy environment
    would, and scores the others by their ones."""
    if genomes.shape[1] == 7:
        raise ValueError("seven genes are bad luck")
    return genomes.sum(axis=1).astype(np.float64)


CRASHY = """
base = "{base}"
seeds = 2
name = "g{{genes}}-{{seed:02d}}"
[grid]
"function.genes" = [8, 7]
"""

FUNCTION_CONFIG = """
environment = "function"
[function]
name = "tests.test_results_db:explode"
space = "bits"
genes = 8
[ga]
population = 6
generations = 3
"""

TINY = """
description = "tiny onemax grid"
base = "onemax"
seeds = 2
name = "p{population}-{seed:02d}"
[set]
"onemax.bits" = 12
"ga.generations" = 3
[grid]
"ga.population" = [6, 8]
"""


def _sql(path: Path, query: str) -> list[tuple]:
    with sqlite3.connect(path) as conn:
        return conn.execute(query).fetchall()


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_the_example_grid_records_cells_times_seeds_and_a_rerun_runs_nothing(tmp_path,
                                                                             capsys):
    out = tmp_path / "sw"
    assert cli.main(["sweep", str(EXAMPLE), "--out", str(out), "--seeds", "1"]) == 0
    cells = load_sweep(str(EXAMPLE)).cells(seeds=1)
    db = out / "results.db"
    assert _sql(db, "select count(*) from runs") == [(len(cells),)]
    assert _sql(db, "select distinct status from runs") == [("finished",)]
    assert _sql(db, "pragma journal_mode") == [("wal",)]
    # Each run's generations and champion are what its run directory holds.
    for (name, run_id, best) in _sql(db, "select name, id, best_fitness from runs"):
        history = (out / name / "history.csv").read_text().splitlines()[1:]
        assert _sql(db, f"select count(*) from generations where run_id = {run_id}") \
            == [(len(history),)]
        champion = json.loads((out / name / "best.json").read_text())
        genome, fitness = _sql(db, f"select genome, fitness from champions "
                                   f"where run_id = {run_id}")[0]
        assert json.loads(genome) == champion["genome"] and fitness == best
    before = _sql(db, "select id, started, finished from runs order by id")
    capsys.readouterr()
    assert cli.main(["sweep", str(EXAMPLE), "--out", str(out), "--seeds", "1"]) == 0
    err = capsys.readouterr().err
    assert "running" not in err and err.count("finished before, skipped") == len(cells)
    assert _sql(db, "select id, started, finished from runs order by id") == before
    record = json.loads((out / "sweep.json").read_text())
    assert [c["run"] for c in record["cells"]] == [c.name for c in cells]
    assert record["metrics"] == ["best", "evaluations_to_success"]


def test_a_crashing_run_is_recorded_failed_and_the_others_finish(tmp_path, capsys):
    (tmp_path / "fn.toml").write_text(FUNCTION_CONFIG)
    path = tmp_path / "crashy.toml"
    path.write_text(CRASHY.format(base=tmp_path / "fn.toml"))
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "g7-01: failed: ValueError: seven genes are bad luck" in err
    assert "2 of 4 runs failed" in err and f"evobots sweep --status {out}" in err
    rows = _sql(out / "results.db", "select name, status, error from runs order by name")
    assert rows == [("g7-01", "failed", "ValueError: seven genes are bad luck"),
                    ("g7-02", "failed", "ValueError: seven genes are bad luck"),
                    ("g8-01", "finished", None), ("g8-02", "finished", None)]
    table = (out / "table.md").read_text()
    assert "| g7-02 | nan | failed: ValueError: seven genes are bad luck |" in table
    assert cli.main(["sweep", "--status", str(out)]) == 0
    status = capsys.readouterr().out.splitlines()
    assert status[1].split() == ["cell", "done", "running", "stale", "failed", "pending"]
    assert status[2].split() == ["8", "2", "0", "0", "0", "0"]
    assert status[3].split() == ["7", "0", "0", "0", "2", "0"]
    assert "  g7-01: ValueError: seven genes are bad luck" in status


def test_a_stale_run_is_shown_and_resumed_and_a_live_one_left_alone(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    run_sweep(load_sweep(str(tiny)), out)
    db = out / "results.db"
    # p6-01's driver died mid-run: its row says running, its heartbeat is an hour old and
    # its run directory has a checkpoint but no best.json. p8-02 is held by a live driver.
    (out / "p6-01" / "best.json").unlink()
    history = (out / "p6-01" / "history.csv").read_bytes()
    now = time.time()
    with sqlite3.connect(db) as conn:
        conn.execute("update runs set status = 'running', heartbeat = ?, host = 'gone' "
                     "where name = 'p6-01'", (now - 3600,))
        conn.execute("update runs set status = 'running', heartbeat = ?, host = 'alive' "
                     "where name = 'p8-02'", (now + 60,))
    (out / "p8-02" / "best.json").unlink()
    assert cli.main(["sweep", "--status", str(out)]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[2].split() == ["6", "1", "0", "1", "0", "0"]
    assert lines[3].split() == ["8", "1", "1", "0", "0", "0"]
    assert "  p6-01 (on gone)" in lines
    # Exit status 1: a run is held elsewhere, so the sweep is not done.
    assert cli.main(["sweep", str(tiny), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "p6-01: resuming" in err and "p8-02: another sweep process (alive, pid " in err
    assert "1 of 4 runs are held by another sweep process" in err
    assert (out / "p6-01" / "best.json").exists() and not (out / "p8-02" / "best.json").exists()
    assert (out / "p6-01" / "history.csv").read_bytes() == history  # resumed, not redone
    rows = dict(_sql(db, "select name, status from runs"))
    assert rows == {"p6-01": "finished", "p6-02": "finished", "p8-01": "finished",
                    "p8-02": "running"}


#: ``python -c GATED GATE_DIR ARGS...``: ``evobots ARGS`` whose sweep driver, each time it
#: has committed a run's record, touches GATE_DIR/recorded-N and waits for GATE_DIR/go-N.
GATED = """
import sys, time
from pathlib import Path
from evobots.runs import db
gate, record, count = Path(sys.argv[1]), db.ResultsDB.record, [0]
def gated(self, *args, **kwargs):
    record(self, *args, **kwargs)
    count[0] += 1
    (gate / f"recorded-{count[0]}").touch()
    deadline = time.monotonic() + 120
    while not (gate / f"go-{count[0]}").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
db.ResultsDB.record = gated
from evobots.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _wait_for(path: Path, proc: subprocess.Popen) -> None:
    """Until ``path`` exists; a failure if ``proc`` ends first or two minutes pass."""
    deadline = time.monotonic() + 120
    while not path.exists():
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before {path.name}: "
                        f"{proc.stderr.read() if proc.stderr else ''}")
        assert time.monotonic() < deadline, f"no {path.name} in two minutes"
        time.sleep(0.01)


def test_readers_never_block_the_driver_of_another_process(tiny, tmp_path):
    """WAL: a reader holding one read transaction open across the sweep (which in
    rollback-journal mode would keep the driver from ever committing) keeps one snapshot,
    while the driver in another process commits every later run, and --status in this
    process reads each record as soon as it is committed. The driver waits at each record
    until the test has looked, so every step is seen, however fast or slow the machine."""
    from evobots.commands.sweeps import sweep_status_text

    out, gate = tmp_path / "out", tmp_path / "gate"
    gate.mkdir()
    tiny.write_text(TINY.replace("seeds = 2", "seeds = 3"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", GATED, str(gate), "sweep", str(tiny),
                             "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env)
    held: sqlite3.Connection | None = None
    snapshot: list[int] = []
    latest: list[int] = []
    done: list[str] = []
    try:
        for k in range(1, 7):
            _wait_for(gate / f"recorded-{k}", proc)
            if held is None:
                held = sqlite3.connect(out / "results.db", timeout=0, isolation_level=None)
                held.execute("BEGIN")
            snapshot.append(held.execute("select count(*) from generations").fetchone()[0])
            latest += _sql(out / "results.db", "select count(*) from generations")[0]
            total = next(line for line in sweep_status_text(out, None).splitlines()
                         if line.startswith("total"))
            done.append(total.split()[1])
            (gate / f"go-{k}").touch()
    finally:
        for k in range(1, 7):
            (gate / f"go-{k}").touch()
        proc.wait(timeout=120)
        if held is not None:
            held.close()
    assert proc.returncode == 0, proc.stderr.read() if proc.stderr else ""
    assert done == ["1", "2", "3", "4", "5", "6"]  # --status saw each record at once
    assert snapshot == [snapshot[0]] * 6  # one snapshot, held open throughout
    # ... while the driver went on committing: each record added the run's generations.
    assert latest[0] == snapshot[0] and all(
        b > a for a, b in zip(latest[:-1], latest[1:], strict=True))
    assert _sql(out / "results.db", "select count(*) from runs") == [(6,)]
    assert _sql(out / "results.db", "pragma journal_mode") == [("wal",)]


class CheckingExecutor(LocalExecutor):
    """Looks at the database as a second process would before running its jobs: all of them
    are running at once, and the driver's heartbeats keep coming for every one."""

    seen: list[list[tuple[str, float]]] = []

    def run(self, jobs, done, start=None):
        assert start is not None and all(start(j) for j in jobs)  # every job claimed
        reader = ResultsDB(self.url)
        snaps = []
        for _ in range(2):
            with BEATS:
                # Two beats committed after the last look: the second began after it.
                seen = BEATS.count
                rows = [s for s in reader.states(1) if s.name in {j.name for j in jobs}]
                assert all(s.status == "running" for s in rows)
                snaps.append([(s.name, s.heartbeat) for s in rows])
                assert BEATS.wait_for(lambda seen=seen: BEATS.count >= seen + 2, timeout=120), \
                    "the driver's heartbeat stopped"
        reader.close()
        type(self).seen = snaps
        super().run(jobs, done)  # already claimed: no start again


class _Beats(threading.Condition):
    """Counts the driver's committed heartbeats and wakes whoever waits for one."""

    count = 0


BEATS = _Beats()


def test_an_executor_running_many_jobs_at_once_keeps_them_all_beating(tiny, tmp_path,
                                                                    monkeypatch):
    monkeypatch.setattr(results_db, "HEARTBEAT_SECONDS", 0.05)
    beat = ResultsDB.beat

    def counted(self, run_ids):
        beat(self, run_ids)
        with BEATS:
            BEATS.count += 1
            BEATS.notify_all()

    monkeypatch.setattr(ResultsDB, "beat", counted)
    out = tmp_path / "out"
    CheckingExecutor.url = database_url(None, out)
    EXECUTORS.register("checking", CheckingExecutor)
    result = execute_sweep(load_sweep(str(tiny)), out, executor="checking")
    first, second = CheckingExecutor.seen
    assert len(first) == 4 and not result.failed
    assert all(b[1] > a[1] for a, b in zip(first, second, strict=True))
    assert _sql(out / "results.db", "select distinct status, heartbeat from runs") \
        == [("finished", None)]


def test_execute_turns_any_exception_into_a_failed_outcome(tmp_path):
    job = RunJob(name="x", run_dir=str(tmp_path / "x"), config={"environment": "nope"},
                 parts={}, preset="nope", workers=None, resume=False)
    outcome = execute(job)
    assert outcome.status == "failed" and outcome.error.startswith("UserError: run x: ")
    assert "\n" not in outcome.error and outcome.finished >= outcome.started


@pytest.mark.parametrize("args, message", [
    (["--executor", "nope"], "executor 'nope': must be one of"),
    (["--address", "ray://x:1"], "--address ray://x:1: only for --executor ray"),
    (["--db", "::nonsense"], "--db ::nonsense: not a database URL"),
])
def test_bad_sweep_options_are_one_line_before_any_run(tiny, tmp_path, capsys, args,
                                                       message):
    out = tmp_path / "o"
    assert cli.main(["sweep", str(tiny), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not list(out.glob("*/history.csv"))


def test_status_of_a_folder_without_a_sweep_is_one_line(tmp_path, capsys):
    assert cli.main(["sweep", "--status", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not a sweep folder" in err


def test_a_db_url_elsewhere_is_used_and_named_in_the_sweep_folder(tiny, tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'team.db'}"
    out = tmp_path / "out"
    assert cli.main(["sweep", str(tiny), "--out", str(out), "--db", url, "--seeds", "1"]) == 0
    assert not (out / "results.db").exists()
    assert json.loads((out / "sweep-id.json").read_text())["db"] == url
    assert _sql(tmp_path / "team.db", "select count(*) from runs") == [(2,)]
    capsys.readouterr()
    assert cli.main(["sweep", "--status", str(out)]) == 0
    assert "team.db" in capsys.readouterr().out


class InterruptedExecutor(LocalExecutor):
    """Finishes its first job, then the user presses Ctrl-C."""


    def run(self, jobs, done, start=None):
        assert start is not None and start(jobs[0])
        done(execute(jobs[0]))
        raise KeyboardInterrupt


def test_an_interrupted_sweep_leaves_its_unfinished_runs_pending(tiny, tmp_path):
    out = tmp_path / "out"
    EXECUTORS.register("interrupted", InterruptedExecutor)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(str(tiny)), out, executor="interrupted")
    assert _sql(out / "results.db", "select status, count(*) from runs group by status "
                                    "order by status") == [("finished", 1), ("pending", 3)]
    assert run_sweep(load_sweep(str(tiny)), out)  # and the next sweep does the rest
    assert _sql(out / "results.db", "select distinct status from runs") == [("finished",)]


def test_a_run_that_fails_before_its_first_generation_leaves_the_outputs_whole(tiny, tmp_path,
                                                                                capsys):
    # A damaged checkpoint and nothing else: the run fails on resuming, with no history to
    # draw; the table and the plot still cover the others.
    out = tmp_path / "out"
    (out / "p6-01").mkdir(parents=True)
    (out / "p6-01" / "checkpoint").write_bytes(b"not a checkpoint")
    # --force: the folder is no sweep's yet.
    assert cli.main(["sweep", str(tiny), "--out", str(out), "--force"]) == 1
    err = capsys.readouterr().err
    assert "1 of 4 runs failed" in err and "Traceback" not in err
    assert (out / "fitness.png").stat().st_size > 0
    table = (out / "table.md").read_text()
    assert "| p6-01 | nan | failed: " in table and "| p8-02 | " in table


def test_a_run_finished_by_another_driver_is_not_claimed_again(tmp_path):
    # A driver lists its pending runs first and claims each just before it starts it: a run
    # another driver finished in between must not be run (and its best.json replaced) again.
    import types

    import sqlalchemy as sa

    from evobots.runs.db import ResultsDB, runs

    db = ResultsDB(f"sqlite:///{tmp_path / 'results.db'}", writer=True)
    sid = db.ensure_sweep("u-1", name="s", description="", source="", spec="", base="onemax",
                          metrics=["best"], out=tmp_path)
    cells = [types.SimpleNamespace(name=n, cell_label="c", overrides={}, labels={}, seed=1)
             for n in ("r01", "r02", "r03")]
    ids = db.ensure_runs(sid, cells)
    assert db.claim(ids["r01"], "here", pid=1)  # pending: taken
    assert not db.claim(ids["r01"], "there", pid=2)  # running, fresh heartbeat: not taken
    with db.begin() as conn:
        conn.execute(runs.update().where(runs.c.id == ids["r02"])
                     .values(status="finished", heartbeat=0.0))
        conn.execute(runs.update().where(runs.c.id == ids["r03"])
                     .values(status="running", heartbeat=0.0))
    assert not db.claim(ids["r02"], "here", pid=1)  # finished long ago: never again
    assert db.claim(ids["r03"], "here", pid=1)  # running with a stale heartbeat: taken over
    with db.begin() as conn:
        status = dict(conn.execute(sa.select(runs.c.name, runs.c.status)).all())
    assert status == {"r01": "running", "r02": "finished", "r03": "running"}
    db.close()
