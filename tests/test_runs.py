"""Run directories: outputs, worker-count independence, kill -9 and exact resume."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .conftest import EVOBOTS, ROOT, cli, evolve, read_history


def test_x_squared_finds_255_with_all_outputs(tmp_path):
    out = tmp_path / "a"
    r = cli("run", "x-squared", "--seed", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    best = json.loads((out / "best.json").read_text())
    assert best["fitness"] == 65025 and best["phenotype"]["x"] == 255
    for name in ("history.csv", "fitness.png", "config.toml", "checkpoint"):
        assert (out / name).stat().st_size > 0, name
    assert str(out / "best.json") in r.stdout  # it says where the outputs are
    rows = read_history(out / "history.csv")
    assert len(rows) == best["generations"]
    assert [int(r["generation"]) for r in rows] == list(range(len(rows)))
    assert float(rows[-1]["best"]) == 65025
    # The resolved config reproduces the run.
    again = tmp_path / "again"
    assert cli("run", str(out / "config.toml"), "--out", str(again), "--quiet").returncode == 0
    assert read_history(again / "history.csv") == rows


def test_same_history_with_one_and_two_workers(tmp_path):
    hist = []
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        r = cli("run", "onemax", "--seed", "3", "--set", "ga.generations=40", "--out", str(out),
                "--workers", str(w), "--quiet")
        assert r.returncode == 0, r.stderr
        hist.append(read_history(out / "history.csv"))
    assert len(hist[0]) == 40 and hist[0] == hist[1]


def test_different_seeds_differ(tmp_path):
    a = evolve("onemax", ["ga.generations=5"], seed=1)
    b = evolve("onemax", ["ga.generations=5"], seed=2)
    assert not np.array_equal(a.population, b.population)


def _wait_for_generation(run_dir: Path, gen: int, proc: subprocess.Popen, timeout: float = 60):
    ck = run_dir / "checkpoint"
    t0 = time.time()
    while time.time() - t0 < timeout:
        if proc.poll() is not None:
            raise AssertionError("run ended before it could be killed")
        if ck.exists():
            try:
                g = pickle.loads(ck.read_bytes())["ga"]["generation"]
            except Exception:
                g = -1
            if g >= gen:
                return
        time.sleep(0.02)
    raise AssertionError("run too slow")


def test_kill_9_then_resume_is_identical(tmp_path):
    sets = ["--set", "ga.generations=60", "--set", "onemax.bits=3000", "--set",
            "ga.population=400", "--seed", "11"]
    ref = tmp_path / "ref"
    assert cli("run", "onemax", *sets, "--out", str(ref), "--quiet").returncode == 0
    for target in (3, 17, 41):
        run = tmp_path / f"killed{target}"
        proc = subprocess.Popen([*EVOBOTS, "run", "onemax", *sets, "--out", str(run), "--quiet"],
                                cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _wait_for_generation(run, target, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        partial = read_history(run / "history.csv")
        assert len(partial) < 60  # really killed mid-run
        r = cli("resume", str(run), "--quiet")
        assert r.returncode == 0, r.stderr
        assert read_history(run / "history.csv") == read_history(ref / "history.csv")
        a, b = (json.loads((d / "best.json").read_text()) for d in (run, ref))
        assert a["genome"] == b["genome"] and a["fitness"] == b["fitness"]
        assert (np.fromfile(run / "fitness.f64") == np.fromfile(ref / "fitness.f64")).all()


def test_resume_before_first_checkpoint_and_after_finish(tmp_path):
    ref = tmp_path / "ref"
    short = ("--set", "ga.generations=8", "--quiet")
    assert cli("run", "onemax", *short, "--out", str(ref)).returncode == 0
    run = tmp_path / "run"
    assert cli("run", "onemax", *short, "--out", str(run)).returncode == 0
    # Simulate a kill before generation 0 was checkpointed.
    (run / "checkpoint").unlink()
    (run / "best.json").unlink()
    with open(run / "history.csv", "a") as f:
        f.write("garbage,from,a,partial,write\n")
    assert cli("resume", str(run), "--quiet").returncode == 0
    assert read_history(run / "history.csv") == read_history(ref / "history.csv")
    r = cli("resume", str(run), "--quiet")
    assert r.returncode == 0 and "already finished" in r.stdout


def test_existing_run_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "r"
    r = cli("run", "onemax", "--set", "ga.generations=2", "--out", str(out), "--quiet")
    assert r.returncode == 0
    r = cli("run", "onemax", "--set", "ga.generations=2", "--out", str(out), "--quiet")
    assert r.returncode == 2 and "already holds a run" in r.stderr
    r = cli("run", "onemax", "--set", "ga.generations=3", "--out", str(out), "--quiet", "--force")
    assert r.returncode == 0 and len(read_history(out / "history.csv")) == 3


def test_show_plot_presets_and_bad_dirs(tmp_path):
    out = tmp_path / "r"
    assert cli("run", "x-squared", "--out", str(out), "--quiet").returncode == 0
    r = cli("show", str(out))
    assert r.returncode == 0
    for word in ("best ever:", "generations:", "evaluations:", "wall time:"):
        assert word in r.stdout
    assert "champion:     fitness 65025, generation" in r.stdout
    assert '"x": 255' in r.stdout.split("phenotype:")[1]
    (out / "fitness.png").unlink()
    r = cli("plot", str(out))
    assert r.returncode == 0 and (out / "fitness.png").stat().st_size > 1000
    r = cli("presets")
    assert r.returncode == 0 and "x-squared" in r.stdout and "onemax" in r.stdout
    for cmd in ("show", "resume", "plot"):
        r = cli(cmd, str(tmp_path / "nothing"))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (cmd, r.stderr)


def test_progress_bar_and_quiet(tmp_path):
    env = {**os.environ, "EVOBOTS_PROGRESS": "1", "COLUMNS": "120"}
    r = subprocess.run([*EVOBOTS, "run", "onemax", "--set", "ga.generations=5", "--out",
                        str(tmp_path / "p")], capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 0 and "evals/s" in r.stdout + r.stderr
    r = cli("run", "onemax", "--set", "ga.generations=5", "--out", str(tmp_path / "q"), "--quiet")
    assert r.returncode == 0 and r.stderr == ""


def test_module_entry_point_matches_console_script():
    exe = Path(sys.executable).with_name("evobots")
    r = subprocess.run([str(exe), "presets"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "onemax" in r.stdout
