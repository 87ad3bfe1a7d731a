"""A sweep cell's seeds stepped together give every run the run it gets alone.

The local sweep executor scores the seeds of a cell in one batch per generation where the
environment ignores the run's seed. Each run must still be exactly ``evobots run``'s: the
same history.csv (but for wall times), fitness log, checkpointed state and best.json, also
when a batch fails and the runs go on one at a time from their checkpoints.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from evobots.config import build_config
from evobots.environments.symbolic import Symbolic
from evobots.runs import RunLoop
from evobots.runs.executors import RunJob
from evobots.runs.lockstep import groups, lockstep_key
from evobots.runs.sweep import execute_sweep, load_sweep

SWEEP = """
description = "even-3 parity at two mutation rates"
base = "cgp-parity3"
seeds = 3
name = "{rate}{seed:02d}"

[set]
"controller.columns" = 60
"es.generations" = 800

[axes.rate]
Low = { "es.mutation_rate" = 0.03 }
High = { "es.mutation_rate" = 0.08 }
"""
#: One cell of it.
ONE_CELL = SWEEP.replace('High = { "es.mutation_rate" = 0.08 }\n', "")


def results(run_dir: Path) -> tuple[list[dict[str, str]], bytes, dict]:
    """What a run decides: history rows without their wall time, fitness log, best.json
    without its timing."""
    with (run_dir / "history.csv").open() as f:
        rows = [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]
    best = json.loads((run_dir / "best.json").read_text())
    best = {k: v for k, v in best.items() if k != "wall_s"}
    return rows, (run_dir / "fitness.f64").read_bytes(), best


def alone(tmp_path: Path, name: str, seed: int, rate: float) -> Path:
    config, _ = build_config("cgp-parity3", ["controller.columns=60", "es.generations=800",
                                             f"es.mutation_rate={rate}"], seed=seed)
    out = tmp_path / "alone" / name
    RunLoop.create(config, out, preset="cgp-parity3").run()
    return out


@pytest.fixture
def sweep(tmp_path):
    path = tmp_path / "parity.toml"
    path.write_text(SWEEP)
    return load_sweep(str(path))


@pytest.fixture
def cell(tmp_path):
    path = tmp_path / "low.toml"
    path.write_text(ONE_CELL)
    return load_sweep(str(path))


def test_seeds_stepped_together_are_the_runs_they_are_alone(sweep, tmp_path, monkeypatch):
    sizes: list[int] = []
    evaluate = Symbolic.evaluate

    def counting(self, genomes, keys):
        sizes.append(len(genomes))
        return evaluate(self, genomes, keys)

    monkeypatch.setattr(Symbolic, "evaluate", counting)
    out = tmp_path / "sweep"
    result = execute_sweep(sweep, out)
    assert not result.failed
    # Batches of several seeds were scored at once: more genomes than one (1+4)-ES asks.
    assert max(sizes) > 4 * 2
    for rate_name, rate in (("Low", 0.03), ("High", 0.08)):
        for seed in range(1, 4):
            name = f"{rate_name}{seed:02d}"
            assert results(out / name) == results(alone(tmp_path, name, seed, rate)), name
    # Runs that end at different generations (solved early, or not): not one run copied.
    ends = {len(results(out / n)[0]) for n in ("Low01", "Low02", "Low03", "High01", "High02",
                                                "High03")}
    assert len(ends) > 1


def test_a_failed_batch_goes_on_run_by_run_from_the_checkpoints(cell, tmp_path, monkeypatch):
    calls = {"n": 0, "raised": 0}
    evaluate = Symbolic.evaluate

    def fails_once(self, genomes, keys):
        calls["n"] += 1
        if calls["n"] == 25:
            assert len(genomes) > 4  # a batch of several seeds
            calls["raised"] += 1
            raise RuntimeError("a node fell over")
        return evaluate(self, genomes, keys)

    monkeypatch.setattr(Symbolic, "evaluate", fails_once)
    monkeypatch.setattr("evobots.runs.run_loop.CHECKPOINT_SECONDS", 0.0)  # a checkpoint a step
    out = tmp_path / "sweep"
    result = execute_sweep(cell, out)
    assert calls["raised"] == 1 and calls["n"] > 25 and not result.failed
    for seed in range(1, 4):
        name = f"Low{seed:02d}"
        assert results(out / name) == results(alone(tmp_path, name, seed, 0.03)), name


def test_a_run_that_fails_alone_fails_and_the_others_finish(cell, tmp_path, monkeypatch):
    evaluate = Symbolic.evaluate

    def fails_for_seed_3(self, genomes, keys):
        if (np.asarray(keys)[:, 0] == 3).any():
            raise RuntimeError("seed 3 cannot be scored")
        return evaluate(self, genomes, keys)

    monkeypatch.setattr(Symbolic, "evaluate", fails_for_seed_3)
    result = execute_sweep(cell, tmp_path / "sweep")
    assert list(result.failed) == ["Low03"] and "seed 3 cannot be scored" in result.failed["Low03"]
    assert all((tmp_path / "sweep" / f"Low0{s}" / "best.json").exists() for s in (1, 2))


def job(preset: str, seed: int, sets: list[str] | None = None) -> RunJob:
    from evobots.registry import parts_of

    config, name = build_config(preset, sets or [], seed=seed)
    return RunJob(name=f"{preset}-{seed}", run_dir=f"/tmp/{preset}-{seed}",
                  config=config.model_dump(mode="json"), parts=parts_of(config.parts()),
                  preset=name, workers=None, resume=False)


def test_only_seeds_of_one_cell_and_a_seedless_environment_are_grouped():
    a = [job("cgp-parity3", s) for s in (1, 2, 3)]
    other = job("cgp-parity3", 1, ["es.mutation_rate=0.1"])
    # A quadruped's world may depend on the seed (random boxes): never grouped.
    walkers = [job("quadruped-sine", s) for s in (1, 2)]
    got = groups([a[0], other, *walkers, a[1], a[2]])
    assert [[j.name for j in g] for g in got] == [
        ["cgp-parity3-1", "cgp-parity3-2", "cgp-parity3-3"], ["cgp-parity3-1"],
        ["quadruped-sine-1"], ["quadruped-sine-2"]]
    assert lockstep_key(walkers[0]) is None
    assert lockstep_key(a[0]) == lockstep_key(a[1]) != lockstep_key(other)
