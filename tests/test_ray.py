"""Ray: the evaluator gives the serial and process-pool histories, survives a killed worker,
and says in one line when the cluster is not there; the sweep executor gives the local
executor's champions.

One real Ray cluster serves the whole module: ``ray start --head`` on a free port with 2
CPUs and its own temp dir, stopped at the end by the processes that temp dir names (and
their children), so no other Ray on the machine is touched. Its token is made here and
handed to it and to this process through ``RAY_AUTH_TOKEN``, so nothing is written to
~/.ray.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from evobots.config import build_config
from evobots.environments.onemax import OneMax
from evobots.problem import EvalResult, eval_keys
from evobots.registry import ENVIRONMENTS
from evobots.runs.experiment import build_environment
from evobots.runs.run_loop import RunLoop

from .conftest import read_history

if os.environ.get("CI") == "true":
    import ray  # noqa: F401 - under CI a missing Ray fails, never skips
else:
    pytest.importorskip("ray", reason="Ray is not installed (pip install evobots[ray])")

RAY = Path(sys.executable).with_name("ray")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _processes_of(temp_dir: str) -> list[int]:
    """The processes whose command line names ``temp_dir``, and all their descendants."""
    parents: dict[int, int] = {}
    roots: list[int] = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().decode(errors="replace")
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        pid = int(entry.name)
        parents[pid] = ppid
        if temp_dir in cmdline and pid != os.getpid():
            roots.append(pid)
    found = set(roots)
    grew = True
    while grew:
        kids = {p for p, pp in parents.items() if pp in found} - found
        found |= kids
        grew = bool(kids)
    return sorted(found)


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"  # a zombie has exited; only its parent's wait is left


def _stop(temp_dir: str) -> None:
    pids = _processes_of(temp_dir)
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + (2 if sig == signal.SIGTERM else 5)
        while time.monotonic() < deadline and any(_alive(p) for p in pids):
            time.sleep(0.1)


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """The address of a 2-CPU Ray head started for this module."""
    import ray

    temp_dir = tempfile.mkdtemp(prefix="evr", dir="/tmp")  # socket paths stay short
    port = _free_port()
    saved = {k: os.environ.get(k) for k in ("RAY_AUTH_TOKEN", "RAY_ADDRESS")}
    os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(16)
    os.environ.pop("RAY_ADDRESS", None)
    proc = subprocess.run(
        [str(RAY), "start", "--head", "--port", str(port), "--num-cpus", "2",
         "--node-ip-address", "127.0.0.1", "--disable-usage-stats", "--temp-dir", temp_dir,
         "--include-dashboard", "false"],
        capture_output=True, text=True, timeout=120, cwd=temp_dir)
    try:
        assert proc.returncode == 0, proc.stdout + proc.stderr
        yield f"127.0.0.1:{port}"
    finally:
        if ray.is_initialized():
            ray.shutdown()
        _stop(temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# Noisy OneMax with a partial generation gap: a wrong key, a lost or doubled row would
# change the history (as in test_runs.py).
NOISY = ["ga.generations=6", "onemax.bits=40", "ga.population=24", "onemax.noise=0.7",
         "ga.generation_gap=0.6", "ga.elitism=2"]


def _history(run_dir: Path, evaluator: str, address: str | None = None) -> tuple:
    sets = [*NOISY, f'run.evaluator="{evaluator}"']
    if address:
        sets.append(f'run.address="{address}"')
    config, _ = build_config("onemax", sets, seed=21)
    RunLoop.create(config, run_dir, preset="onemax", workers=2).run()
    best = json.loads((run_dir / "best.json").read_text())
    best.pop("wall_s")
    return read_history(run_dir / "history.csv"), (run_dir / "fitness.f64").read_bytes(), best


def test_same_history_as_serial_and_the_process_pool(cluster, tmp_path):
    ray_run = _history(tmp_path / "ray", "ray", cluster)
    assert ray_run == _history(tmp_path / "pool", "pool")
    assert ray_run == _history(tmp_path / "serial", "serial")
    assert any(not float(r["best"]).is_integer() for r in ray_run[0])  # the noise is there


def test_the_cli_executor_flag_runs_on_the_cluster(cluster, tmp_path, run_cli):
    out = tmp_path / "cli"
    r = run_cli("run", "light-seeker", "--seed", "4", "--set", "ga.population=8",
                "--set", "ga.generations=2", "--executor", "ray", "--address", cluster,
                "--workers", "2", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    ref = tmp_path / "ref"
    assert run_cli("run", "light-seeker", "--seed", "4", "--set", "ga.population=8",
                   "--set", "ga.generations=2", "--out", str(ref), "--quiet").returncode == 0
    assert read_history(out / "history.csv") == read_history(ref / "history.csv")
    assert '[evaluator]\nkind = "ray"' in (out / "config.toml").read_text()


class SlowOneMax(OneMax):
    """OneMax that takes 25 ms a row, so that a kill lands in the middle of a batch."""

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        time.sleep(0.025 * len(genomes))
        return super().evaluate(genomes, keys)


def test_a_worker_killed_mid_batch_loses_and_doubles_nothing(cluster):
    from evobots.evaluation.ray import RayEvaluator

    ENVIRONMENTS.register("slow-onemax", SlowOneMax)
    config, _ = build_config("onemax", ["onemax.noise=0.5", 'environment="slow-onemax"'],
                             seed=5)
    env = build_environment(config)
    genomes = env.space.sample(np.random.default_rng(1), 40)
    keys = eval_keys(5, 3, 40)
    expected = OneMax.evaluate(env, genomes, keys)
    evaluator = RayEvaluator(env, 2, address=cluster)
    try:
        victim = evaluator.worker_pids()[0]
        got: list[EvalResult] = []
        batch = threading.Thread(target=lambda: got.append(evaluator.evaluate(genomes, keys)))
        batch.start()  # 2 chunks of 20 rows, 0.5 s each
        time.sleep(0.25)
        os.kill(victim, signal.SIGKILL)
        batch.join(timeout=60)
        assert got, "the batch never finished"
        assert evaluator.replaced == 1
        assert victim not in evaluator.worker_pids()
        assert got[0].fitness.tolist() == expected.fitness.tolist()
        # The next batch, on the replacement, still matches.
        again = evaluator.evaluate(genomes[:7], keys[:7])
        assert again.fitness.tolist() == expected.fitness[:7].tolist()
    finally:
        evaluator.close()


def test_workers_waiting_for_cpus_are_said_and_start_once_freed(cluster, capsys,
                                                                 monkeypatch):
    from evobots.evaluation import ray as ray_evaluation

    monkeypatch.setattr(ray_evaluation, "READY_WAIT_S", 1.0)
    env = build_environment(build_config("onemax", [])[0])
    holder = ray_evaluation.RayEvaluator(env, 2, address=cluster)  # both CPUs
    made: list[ray_evaluation.RayEvaluator] = []
    later = threading.Thread(
        target=lambda: made.append(ray_evaluation.RayEvaluator(env, 1, address=cluster)))
    later.start()
    time.sleep(2.0)
    assert not made  # no CPU for it yet
    holder.close()
    later.join(timeout=60)
    assert made, "the waiting worker never started"
    try:
        assert "still waiting for 1 of 1 Ray workers after 1 s" in capsys.readouterr().err
        genomes = env.space.sample(np.random.default_rng(2), 5)
        keys = eval_keys(0, 1, 5)
        assert made[0].evaluate(genomes, keys).fitness.tolist() == env.evaluate(
            genomes, keys).fitness.tolist()
    finally:
        made[0].close()


@pytest.fixture
def only_here(tmp_path, monkeypatch):
    """The config of an environment whose module this process imports and no worker can."""
    (tmp_path / "only_here.py").write_text(
        "from evobots.environments.onemax import OneMax\n\n\nclass OnlyHere(OneMax):\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))  # this process's path, not the workers'
    from only_here import OnlyHere  # type: ignore[import-not-found]

    ENVIRONMENTS.register("only-here", OnlyHere)
    return build_config("onemax", ['environment="only-here"', "ga.generations=2"])[0]


def test_a_part_the_workers_cannot_import_is_one_line(cluster, only_here):
    from evobots.errors import UserError
    from evobots.evaluation.ray import RayEvaluator

    with pytest.raises(UserError) as err:
        RayEvaluator(build_environment(only_here), 2, address=cluster)
    assert str(err.value) == ("ray: the workers cannot build the environment: "
                              "ModuleNotFoundError: No module named 'only_here' (the code of "
                              "every part must be importable on every node: install it there)")


def test_a_sweep_run_the_workers_cannot_import_fails_in_one_line(cluster, only_here,
                                                                  tmp_path):
    from evobots.registry import parts_of
    from evobots.runs.executors import RunJob, RunOutcome
    from evobots.runs.ray_executor import RayExecutor

    job = RunJob(name="x", run_dir=str(tmp_path / "x"), config=only_here.model_dump(
        mode="json"), parts=parts_of(only_here.parts()), preset="onemax", workers=1,
        resume=False)
    outcomes: list[RunOutcome] = []
    executor = RayExecutor(address=cluster)
    executor.run([job], outcomes.append)
    executor.close()
    [outcome] = outcomes
    assert outcome.status == "failed" and outcome.name == "x"
    assert outcome.error is not None and "\n" not in outcome.error
    assert "No module named 'only_here'" in outcome.error, outcome.error


def test_an_unreachable_address_is_one_line(tmp_path):
    port = _free_port()  # nothing listens there
    proc = subprocess.run(
        [sys.executable, "-m", "evobots.cli", "run", "onemax", "--set", "ga.generations=2",
         "--executor", "ray", "--address", f"127.0.0.1:{port}", "--workers", "2",
         "--out", str(tmp_path / "x"), "--quiet"],
        capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"--address 127.0.0.1:{port}" in lines[0], proc.stderr
    assert "cannot reach a Ray cluster" in lines[0]
    assert not (tmp_path / "x" / "history.csv").exists()


def test_without_ray_installed_the_executor_is_one_line(tmp_path):
    # ``sys.modules["ray"] = None`` makes ``import ray`` fail as if it were not installed.
    script = ("import sys; sys.modules['ray'] = None\n"
              "from evobots.cli import main\n"
              f"sys.exit(main(['run', 'onemax', '--executor', 'ray', '--out', "
              f"{str(tmp_path / 'x')!r}, '--quiet']))\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "evobots: error: --executor ray: Ray is not installed (pip install evobots[ray])"]


def test_bad_executor_and_address_without_ray_are_one_line(run_cli, tmp_path):
    r = run_cli("run", "onemax", "--executor", "cloud", "--out", str(tmp_path / "a"))
    assert r.returncode == 2 and "--executor cloud: must be one of" in r.stderr
    assert "ray" in r.stderr
    r = run_cli("run", "onemax", "--address", "10.0.0.1:6379", "--out", str(tmp_path / "b"))
    assert r.returncode == 2 and "only for --executor ray" in r.stderr


SWEEP = """
description = "OneMax at two mutation rates"
base = "onemax"
seeds = 2
name = "{rate}Bits{seed:02d}"

[set]
"onemax.bits" = 24
"onemax.noise" = 0.5
"ga.population" = 10
"ga.generations" = 4

[axes.rate]
Low = { "ga.mutation_rate" = 0.01 }
High = { "ga.mutation_rate" = 0.2 }
"""


def _champions(out: Path) -> dict[str, float]:
    return {p.parent.name: json.loads(p.read_text())["fitness"]
            for p in sorted(out.glob("*/best.json"))}


def test_a_sweep_on_ray_finds_the_local_executors_champions(cluster, tmp_path, run_cli):
    spec = tmp_path / "rates.toml"
    spec.write_text(SWEEP)
    r = run_cli("sweep", str(spec), "--out", str(tmp_path / "ray"), "--executor", "ray",
                "--address", cluster)
    assert r.returncode == 0, r.stderr
    assert run_cli("sweep", str(spec), "--out", str(tmp_path / "local")).returncode == 0
    ray_best, local_best = _champions(tmp_path / "ray"), _champions(tmp_path / "local")
    assert len(ray_best) == 4 and ray_best == local_best
    assert (tmp_path / "ray" / "table.md").read_text() == (
        tmp_path / "local" / "table.md").read_text()


def test_a_job_where_the_drivers_disk_is_not_comes_back_zipped(tmp_path):
    from evobots.registry import parts_of
    from evobots.runs.executors import RunJob, unpack_run
    from evobots.runs.ray_executor import run_job

    config, _ = build_config("onemax", NOISY, seed=3)
    job = RunJob(name="r1", run_dir=str(tmp_path / "elsewhere" / "r1"),
                 config=config.model_dump(mode="json"), parts=parts_of(config.parts()),
                 preset="onemax", workers=1, resume=False)
    outcome = run_job(job)  # tmp_path/elsewhere is not there: as on another machine
    assert outcome.status == "finished" and outcome.files is not None
    assert not (tmp_path / "elsewhere").exists()
    unpack_run(outcome.files, tmp_path / "back")
    here = tmp_path / "here"
    RunLoop.create(config, here, preset="onemax").run()
    assert read_history(tmp_path / "back" / "history.csv") == read_history(here / "history.csv")
    assert (tmp_path / "back" / "best.json").exists()
    assert not (tmp_path / "back" / ".lock").exists()


def test_a_run_to_resume_travels_with_its_job(tmp_path):
    from evobots.registry import parts_of
    from evobots.runs.executors import RunJob, pack_run, unpack_run
    from evobots.runs.ray_executor import run_job

    config, _ = build_config("onemax", NOISY, seed=4)
    partial = tmp_path / "partial"
    runner = RunLoop.create(config, partial, preset="onemax")
    for _ in range(2):
        runner.step()
    runner.save()
    del runner  # as if its machine stopped: the lock goes with the process
    job = RunJob(name="r2", run_dir=str(tmp_path / "elsewhere" / "r2"),
                 config=config.model_dump(mode="json"), parts=parts_of(config.parts()),
                 preset="onemax", workers=1, resume=True)
    outcome = run_job(job, pack_run(partial))
    assert outcome.status == "finished" and outcome.files is not None, outcome.error
    unpack_run(outcome.files, tmp_path / "back")
    whole = tmp_path / "whole"
    RunLoop.create(config, whole, preset="onemax").run()
    assert read_history(tmp_path / "back" / "history.csv") == read_history(whole / "history.csv")


def test_chunks_cost_at_least_ten_ms_and_at_most_two_per_worker():
    from evobots.evaluation.ray import MIN_TASK_S, chunk_count

    assert chunk_count(50, 4, None) == 4  # unknown cost: one per worker, to time them
    assert chunk_count(3, 4, None) == 3
    assert chunk_count(100, 4, 1e-5) == 1  # 1 ms in all: one task
    assert chunk_count(100, 4, 3e-4) == 3  # 30 ms in all: 3 tasks of 10 ms
    assert chunk_count(100, 4, 0.06) == 8  # at most 2 per worker
    assert chunk_count(5, 4, 0.06) == 5  # no chunk is less than a row
    for n, w, row_s in [(100, 4, 3e-4), (37, 3, 1e-3), (1000, 16, 2e-5)]:
        if (c := chunk_count(n, w, row_s)) > 1:
            assert n * row_s / c >= MIN_TASK_S
