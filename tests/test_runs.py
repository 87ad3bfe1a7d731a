"""Run directories: outputs, worker-count independence, kill -9 and exact resume."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from evobots.config import build_config
from evobots.evaluation import Serial
from evobots.problem import rng_for
from evobots.runs import RunLoop
from evobots.runs.experiment import GA_STREAM, run_seed_sequences

from .conftest import EVOBOTS, ROOT, cli, evolve, read_history


def test_x_squared_finds_255_with_all_outputs(run_cli, tmp_path):
    out = tmp_path / "a"
    r = run_cli("run", "x-squared", "--seed", "1", "--out", str(out))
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
    assert run_cli("run", str(out / "config.toml"), "--out", str(again), "--quiet").returncode == 0
    assert read_history(again / "history.csv") == rows


def test_same_history_with_one_and_two_workers(run_cli, tmp_path):
    hist = []
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        r = run_cli("run", "onemax", "--seed", "3", "--set", "ga.generations=40", "--out",
                    str(out), "--workers", str(w), "--quiet")
        assert r.returncode == 0, r.stderr
        hist.append(_outputs(out))
    assert len(hist[0][0]) == 40 and hist[0] == hist[1]  # history, fitness.f64 and best.json


def _outputs(run_dir: Path) -> tuple[list[dict[str, str]], bytes, dict]:
    """Everything a run leaves that must not depend on workers or kills (wall time aside)."""
    best = json.loads((run_dir / "best.json").read_text())
    best.pop("wall_s")
    return read_history(run_dir / "history.csv"), (run_dir / "fitness.f64").read_bytes(), best


# Noisy OneMax: every evaluation draws from its own key, so a wrong key, a shared stream or
# an order-dependent draw anywhere would change the history. A partial generation gap makes
# survivors, origins and the best-so-far part of the state too.
NOISY = ["ga.generations=12", "onemax.bits=64", "ga.population=30", "onemax.noise=0.7",
         "ga.generation_gap=0.6", "ga.elitism=2"]


def _noisy_run(run_dir: Path, workers: int = 1) -> RunLoop:
    config, _ = build_config("onemax", NOISY, seed=21)
    return RunLoop.create(config, run_dir, preset="onemax", workers=workers)


@pytest.fixture(scope="module")
def noisy_reference(tmp_path_factory) -> tuple:
    run_dir = tmp_path_factory.mktemp("noisy") / "ref"
    _noisy_run(run_dir).run()
    return _outputs(run_dir)


def test_noisy_evaluations_do_not_depend_on_the_worker_count(tmp_path, noisy_reference):
    _noisy_run(tmp_path / "w2", workers=2).run()
    assert _outputs(tmp_path / "w2") == noisy_reference
    history = noisy_reference[0]
    assert any(not float(r["best"]).is_integer() for r in history)  # the noise is there


CRASH_POINTS = ["before_first_generation", "fitness_append", "history_append",
                "checkpoint_write", "after_last_generation"]


@pytest.mark.parametrize("point", CRASH_POINTS)
def test_resume_after_a_kill_at_each_write(point, tmp_path, noisy_reference):
    """The files exactly as a SIGKILL leaves them at each point of a generation's writes.

    A generation appends fitness.f64, then history.csv, then writes .checkpoint.tmp and
    renames it over checkpoint. To stand for a kill inside generation k, the generation is
    run whole and what the kill would have prevented is undone.
    """
    run_dir = tmp_path / "run"
    runner = _noisy_run(run_dir)
    store, evaluate = runner.store, Serial(runner.environment).evaluate
    if point == "after_last_generation":
        while not runner.optimizer.done:
            runner.step(evaluate)
        (run_dir / "fitness.png").write_bytes(b"\x89PNG half")  # killed while plotting
    else:
        for _ in range(0 if point == "before_first_generation" else 5):
            runner.step(evaluate)
        old_ck = store.checkpoint.read_bytes() if store.checkpoint.exists() else None
        old_hist, old_fit = store.history.read_bytes(), store.fitness_log.read_bytes()
        runner.step(evaluate)
        new_ck = store.checkpoint.read_bytes()
        new_hist, new_fit = store.history.read_bytes(), store.fitness_log.read_bytes()
        if old_ck is None:
            store.checkpoint.unlink()
        else:
            store.checkpoint.write_bytes(old_ck)
        if point in ("before_first_generation", "fitness_append"):
            store.fitness_log.write_bytes(new_fit[: len(old_fit) + 13])  # half a value
            store.history.write_bytes(old_hist)
        elif point == "history_append":
            store.history.write_bytes(new_hist[: (len(old_hist) + len(new_hist)) // 2])
        else:
            (run_dir / ".checkpoint.tmp").write_bytes(new_ck[: len(new_ck) // 2])
    del runner  # the killed process is gone; a new one resumes
    RunLoop.open(run_dir, resume=True).run()
    assert _outputs(run_dir) == noisy_reference
    assert (run_dir / "fitness.png").stat().st_size > 1000


def test_every_random_stream_is_distinct():
    """The GA, generation 0 and every individual's evaluation draw from separate streams.

    (A short SeedSequence entropy list is zero-padded, so naive lists such as [seed, s] and
    [seed, s, 0] silently give the same stream.)
    """
    def first(seq: np.random.SeedSequence | np.random.Generator) -> tuple[int, ...]:
        gen = seq if isinstance(seq, np.random.Generator) else np.random.default_rng(seq)
        return tuple(gen.integers(0, 2**63, size=4).tolist())

    for seed in (0, 7, 2**40 + 3):
        ga_seq, initial_seq = run_seed_sequences(seed)
        streams = [first(ga_seq), first(initial_seq)]
        for gen, idx, stream in [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (GA_STREAM, 0, 0),
                                 (GA_STREAM, 0, 1), (0, GA_STREAM, 0), (5, 3, 0)]:
            streams.append(first(rng_for((seed, gen, idx), stream)))
        assert len(set(streams)) == len(streams), seed
        assert first(rng_for((seed, 5, 3), 0)) == first(rng_for((seed, 5, 3), 0))
    assert first(rng_for((0, 1, 2))) != first(rng_for((1, 1, 2)))


def test_different_seeds_differ(tmp_path):
    a = evolve("onemax", ["ga.generations=5"], seed=1)
    b = evolve("onemax", ["ga.generations=5"], seed=2)
    assert not np.array_equal(a.population, b.population)


def _wait_for_generation(run_dir: Path, gen: int, proc: subprocess.Popen, timeout: float = 60):
    """Until history.csv holds generation ``gen`` (the checkpoint, written at most once a
    second, may be older: resuming goes back to it)."""
    history = run_dir / "history.csv"
    t0 = time.time()
    while time.time() - t0 < timeout:
        if proc.poll() is not None:
            raise AssertionError("run ended before it could be killed")
        try:
            if history.read_bytes().count(b"\n") >= gen + 2:
                return
        except OSError:
            pass
        time.sleep(0.005)
    raise AssertionError("run too slow")


def test_kill_9_then_resume_is_identical(run_cli, tmp_path):
    sets = ["--set", "ga.generations=60", "--set", "onemax.bits=3000", "--set",
            "ga.population=400", "--seed", "11"]
    ref = tmp_path / "ref"
    assert run_cli("run", "onemax", *sets, "--out", str(ref), "--quiet").returncode == 0
    for target in (3, 17, 41):
        run = tmp_path / f"killed{target}"
        proc = subprocess.Popen([*EVOBOTS, "run", "onemax", *sets, "--out", str(run), "--quiet"],
                                cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _wait_for_generation(run, target, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        partial = read_history(run / "history.csv")
        assert len(partial) < 60  # really killed mid-run
        r = run_cli("resume", str(run), "--quiet")
        assert r.returncode == 0, r.stderr
        assert read_history(run / "history.csv") == read_history(ref / "history.csv")
        a, b = (json.loads((d / "best.json").read_text()) for d in (run, ref))
        assert a["genome"] == b["genome"] and a["fitness"] == b["fitness"]
        assert (np.fromfile(run / "fitness.f64") == np.fromfile(ref / "fitness.f64")).all()


def test_resume_before_first_checkpoint_and_after_finish(run_cli, tmp_path):
    ref = tmp_path / "ref"
    short = ("--set", "ga.generations=8", "--quiet")
    assert run_cli("run", "onemax", *short, "--out", str(ref)).returncode == 0
    run = tmp_path / "run"
    assert run_cli("run", "onemax", *short, "--out", str(run)).returncode == 0
    # Simulate a kill before generation 0 was checkpointed: its lines are written, and the
    # next generation's half (a lost checkpoint with more history is refused: test_damage).
    (run / "checkpoint").unlink()
    (run / "best.json").unlink()
    lines = (run / "history.csv").read_text().splitlines(keepends=True)
    (run / "history.csv").write_text("".join(lines[:2]) + lines[2][:9])
    assert run_cli("resume", str(run), "--quiet").returncode == 0
    assert read_history(run / "history.csv") == read_history(ref / "history.csv")
    r = run_cli("resume", str(run), "--quiet")
    assert r.returncode == 0 and "already finished" in r.stdout


def test_resume_elsewhere_with_executor_gives_the_same_run(run_cli, tmp_path):
    ref = tmp_path / "ref"
    sets = ("--set", "ga.generations=12", "--set", "ga.population=40", "--quiet")
    assert run_cli("run", "onemax", *sets, "--out", str(ref)).returncode == 0
    run = tmp_path / "run"
    assert run_cli("run", "onemax", *sets, "--out", str(run)).returncode == 0
    config_text = (run / "config.toml").read_text()
    (run / "checkpoint").unlink()  # back to before generation 0's checkpoint
    (run / "best.json").unlink()
    lines = (run / "history.csv").read_text().splitlines(keepends=True)
    (run / "history.csv").write_text("".join(lines[:2]))
    r = run_cli("resume", str(run), "--address", "127.0.0.1:1", "--executor", "pool")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "--address 127.0.0.1:1: only for --executor ray" in r.stderr
    r = run_cli("resume", str(run), "--executor", "nowhere")
    assert r.returncode == 2 and "--executor nowhere: must be one of" in r.stderr
    r = run_cli("resume", str(run), "--executor", "pool", "--workers", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    assert read_history(run / "history.csv") == read_history(ref / "history.csv")
    # Where it ran this time is not written into the run: config.toml is as it was.
    assert (run / "config.toml").read_text() == config_text


def test_existing_run_is_not_overwritten_without_force(run_cli, tmp_path):
    out = tmp_path / "r"
    r = run_cli("run", "onemax", "--set", "ga.generations=2", "--out", str(out), "--quiet")
    assert r.returncode == 0
    r = run_cli("run", "onemax", "--set", "ga.generations=2", "--out", str(out), "--quiet")
    assert r.returncode == 2 and "already holds a run" in r.stderr
    r = run_cli("run", "onemax", "--set", "ga.generations=3", "--out", str(out), "--quiet",
                "--force")
    assert r.returncode == 0 and len(read_history(out / "history.csv")) == 3
    # Starting over leaves nothing of the old run that could pass for the new one's results.
    config, _ = build_config("onemax", ["ga.generations=3"])
    RunLoop.create(config, out, preset="onemax", force=True)
    assert not (out / "best.json").exists() and not (out / "fitness.png").exists()
    assert not (out / "checkpoint").exists() and len(read_history(out / "history.csv")) == 0


def test_show_plot_presets_and_bad_dirs(run_cli, tmp_path):
    out = tmp_path / "r"
    assert run_cli("run", "x-squared", "--out", str(out), "--quiet").returncode == 0
    r = run_cli("show", str(out))
    assert r.returncode == 0
    for word in ("best ever:", "generations:", "evaluations:", "wall time:"):
        assert word in r.stdout
    assert "champion:     fitness 65025, generation" in r.stdout
    assert '"x": 255' in r.stdout.split("phenotype:")[1]
    (out / "fitness.png").unlink()
    r = run_cli("plot", str(out))
    assert r.returncode == 0 and (out / "fitness.png").stat().st_size > 1000
    r = run_cli("presets")
    assert r.returncode == 0 and "x-squared" in r.stdout and "onemax" in r.stdout
    for cmd in ("show", "resume", "plot"):
        r = run_cli(cmd, str(tmp_path / "nothing"))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (cmd, r.stderr)


def test_progress_bar_and_quiet(run_cli, tmp_path):
    env = {**os.environ, "EVOBOTS_PROGRESS": "1", "COLUMNS": "160"}
    r = subprocess.run([*EVOBOTS, "run", "onemax", "--set", "ga.generations=5", "--out",
                        str(tmp_path / "p")], capture_output=True, text=True, cwd=ROOT, env=env)
    bar = r.stdout + r.stderr
    assert r.returncode == 0
    assert re.search(r"gen 5/5 .*best \d+  mean [\d.]+  [\d,]+ evals/s ETA \d+:\d\d:\d\d", bar)
    # Without a terminal: a plain line every ~10% of the run, with the same fields.
    r = run_cli("run", "onemax", "--set", "ga.generations=5", "--out", str(tmp_path / "n"))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 0 and len(lines) == 5
    assert re.fullmatch(r"gen 5/5  best \d+  mean [\d.]+  [\d,]+ evals/s  ETA \d+ s", lines[-1])
    r = run_cli("run", "onemax", "--set", "ga.generations=5", "--out", str(tmp_path / "q"),
                "--quiet")
    assert r.returncode == 0 and r.stderr == ""


def test_module_entry_point_matches_console_script():
    exe = Path(sys.executable).with_name("evobots")
    r = subprocess.run([str(exe), "presets"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "onemax" in r.stdout


def test_a_run_being_written_is_locked_against_a_second_writer(run_cli, tmp_path):
    from evobots.runs import RunStore

    out = tmp_path / "r"
    assert run_cli("run", "x-squared", "--seed", "1", "--out", str(out), "--quiet").returncode == 0
    def files():
        return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != ".lock"}

    before = files()
    held = RunStore(out).lock()  # as a run still going on would hold it
    try:
        # The writers are other processes, as they would be.
        for args in (["resume", str(out)], ["run", "x-squared", "--out", str(out), "--force"]):
            r = cli(*args)
            assert r.returncode == 2, r.stderr
            assert len(r.stderr.strip().splitlines()) == 1
            assert f"pid {os.getpid()}" in r.stderr and "is writing this run" in r.stderr
        # Read-only commands still work, and the refused writers changed nothing.
        assert run_cli("show", str(out)).returncode == 0
        assert files() == before
    finally:
        held.close()
    assert run_cli("resume", str(out), "--quiet").returncode == 0


def test_a_finished_run_leaves_no_lock_file_behind(run_cli, tmp_path):
    from evobots.runs import RunStore

    out = tmp_path / "r"
    assert run_cli("run", "x-squared", "--seed", "1", "--out", str(out), "--quiet").returncode == 0
    assert not (out / ".lock").exists()
    assert run_cli("resume", str(out), "--quiet").returncode == 0
    assert not (out / ".lock").exists()
    # A lock taken and let go removes its file; a new one can be taken after it.
    store = RunStore(out)
    held = store.lock()
    assert (out / ".lock").read_text() == str(os.getpid())
    store.unlock(held)
    assert not (out / ".lock").exists()
    store.unlock(store.lock())


@pytest.mark.parametrize("args", [
    ["run", "x-squared", "--out", "{file}"],
    ["run", "x-squared", "--out", "{file}/sub"],
    ["plot", "{run}", "--out", "{file}/f.png"],
    ["plot", "{run}", "--out", "{tmp}/f.xyz"],
    ["export", "{lsrun}", "--format", "lasm", "--out", "{file}/b.lasm"],
])
def test_outputs_that_cannot_be_written_are_one_line(run_cli, tmp_path, args):
    run = tmp_path / "run"
    assert run_cli("run", "x-squared", "--out", str(run), "--quiet").returncode == 0
    afile = tmp_path / "afile"
    afile.write_text("")
    lsrun = tmp_path / "ls"
    if "{lsrun}" in args:
        r = run_cli("run", "light-seeker", "--set", "ga.generations=2", "--out", str(lsrun),
                    "--quiet")
        assert r.returncode == 0, r.stderr
    argv = [a.format(file=afile, run=run, tmp=tmp_path, lsrun=lsrun) for a in args]
    r = run_cli(*argv)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "--out" in r.stderr
    assert "Traceback" not in r.stderr


def test_ctrl_c_names_the_run_and_outputs_wait_for_best_json(run_cli, tmp_path):
    out = tmp_path / "r"
    # Ctrl-C as a terminal sends it. A shell that starts the suite in the background
    # ignores SIGINT in its children, and Python then never raises KeyboardInterrupt: give
    # the run the default disposition back.
    proc = subprocess.Popen(
        [*EVOBOTS, "run", "onemax", "--set", "ga.generations=100000", "--set",
         "onemax.bits=2000", "--out", str(out), "--quiet"],
        cwd=ROOT, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "checkpoint").exists():
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err.strip() == f"evobots: interrupted; `evobots resume {out}` continues the run"
    r = run_cli("show", str(out))
    assert r.returncode == 0 and "unfinished" in r.stdout


def slow_once_told(x):
    """Sum of the genes; 60 s a call once ``EVOBOTS_TEST_SLOW`` names a file that exists
    (a long evaluation in flight when the run is stopped)."""
    if Path(os.environ["EVOBOTS_TEST_SLOW"]).exists():
        time.sleep(60)
    return x.sum(axis=1)


def test_sigterm_stops_a_run_and_its_workers_as_ctrl_c_does(tmp_path):
    """``kill`` (a scheduler, a closing session) stops a run on two pool workers as Ctrl-C
    does, and at once: exit 143, one line naming the run, its checkpoint resumable, and no
    worker process of it left, even in the middle of a long evaluation (the workers are
    killed, not waited for)."""
    out, slow = tmp_path / "r", tmp_path / "slow"
    config = tmp_path / "c.toml"
    config.write_text('[environment]\nkind = "function"\n[function]\n'
                      'name = "tests.test_runs:slow_once_told"\ngenes = 4\n'
                      '[optimizer]\npopulation = 8\ngenerations = 1000000\n')
    proc = subprocess.Popen(
        [*EVOBOTS, "run", str(config), "--workers", "2", "--out", str(out), "--quiet"],
        cwd=ROOT, stderr=subprocess.PIPE, text=True, start_new_session=True,
        env={**os.environ, "EVOBOTS_TEST_SLOW": str(slow)})
    try:
        _terminate_in_flight(proc, out, slow)
    finally:  # whatever failed, leave nothing of the run behind
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    slow.unlink()
    r = subprocess.run([*EVOBOTS, "show", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "unfinished" in r.stdout, r.stderr


def _terminate_in_flight(proc: subprocess.Popen[str], out: Path, slow: Path) -> None:
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "checkpoint").exists():
        time.sleep(0.05)
    assert (out / "checkpoint").exists()
    slow.write_text("")
    time.sleep(1.0)  # the workers are inside their 60 s now
    proc.send_signal(signal.SIGTERM)
    # Well before the 60 s a worker waited for would take.
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert err.strip() == f"evobots: terminated; `evobots resume {out}` continues the run"
    # Nothing of its session survives it (the pool's workers and loky's resource tracker
    # are in the run's process group).
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("worker processes of the terminated run are still running")
