"""The public core: an experiment in memory (``evobots.make``), ``run`` of a config dict,
``sweep`` and ``report`` as functions, ``Run.export``, and the plugin of docs/api.md,
written from the docs alone, running on two workers."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

import evobots
from evobots.errors import UserError

from .conftest import ROOT


def test_make_steps_any_config_form_without_io(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = {"environment": {"kind": "onemax"}, "onemax": {"bits": 24},
            "optimizer": {"kind": "ga", "population": 20, "generations": 6}, "seed": 2}
    exp = evobots.make(data)
    genomes, keys = exp.ask()
    assert genomes.shape == (20, 24) and keys.shape == (20, 3)
    exp.tell(exp.environment.evaluate(genomes, keys).fitness, wall=0.0)
    rows = exp.evolve()
    assert exp.done and len(exp.history) == 6 == len(rows) + 1
    assert exp.best is not None and exp.best.fitness == exp.history[-1]["best_ever"]
    assert int(exp.best.genome.sum()) == exp.best.fitness
    # A validated config, or the dict it dumps to (today's form), is the same experiment;
    # a preset plus overrides the same as its own validated config.
    again = evobots.make(exp.config)
    dumped = evobots.make(exp.config.model_dump(mode="json"))
    preset = evobots.make("onemax", overrides={"optimizer.generations": 6}, seed=2)
    twin = evobots.make(preset.config)
    for e in (again, dumped, preset, twin):
        e.evolve()
    strip = [[{k: v for k, v in r.items() if k != "wall_s"} for r in e.history]
             for e in (exp, again, dumped, preset, twin)]
    assert strip[0] == strip[1] == strip[2] and strip[3] == strip[4] != strip[0]
    assert not list(tmp_path.iterdir())  # nothing written


def test_make_swaps_the_optimizer_and_names_bad_input_in_its_own_words():
    exp = evobots.make("quadruped-sine-ga", overrides={"optimizer.kind": "cma-es",
                                                    "optimizer.generations": 2,
                                                    "physics.seconds": 0.5})
    assert exp.optimizer.registered_name == "cma-es" and exp.optimizer.s.population == 50
    exp.evolve()
    assert exp.optimizer.evaluations == 100
    with pytest.raises(UserError, match=r"^make\(\): overrides: optimizer.population = 1: "):
        evobots.make("onemax", overrides={"optimizer.population": 1})
    with pytest.raises(UserError, match=r"^make\(\): config = 3: give a dict"):
        evobots.make(3)


def test_run_takes_a_dict_and_export_writes_the_champion(tmp_path):
    data = {"environment": {"kind": "light-field"}, "seed": 4,
            "optimizer": {"population": 8, "generations": 2}}
    run = evobots.run(data, out=tmp_path / "l")
    assert run.champion is not None and run.best is not None
    assert run.best.fitness == run.champion.fitness
    assert isinstance(run.champion, evobots.Champion)
    assert run.config.environment.kind == "light-field"
    path = run.export("lasm")
    assert path == tmp_path / "l" / "best.lasm" and "scout pbrick" in path.read_text().lower()
    with pytest.raises(UserError, match=r"^Run.export\(\): fmt = 'c': environment "
                                        r"light-field exports lasm"):
        run.export("c")


def test_sweep_and_report_are_functions(tmp_path):
    result = evobots.sweep("thesis-node-functions", quick=True, seeds=1,
                           out=tmp_path / "nf", workers=1)
    assert result.runs == 6 and not result.failed
    assert (tmp_path / "nf" / "table.md") in result.outputs
    files = evobots.report(tmp_path / "nf")
    assert files[0] == tmp_path / "nf" / "report.html" and files[0].stat().st_size > 1000


def _docs_plugin() -> str:
    body = (ROOT / "docs" / "api.md").read_text().split("## Parts of your own\n", 1)[1]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)[0]


def test_the_docs_plugin_is_short_and_runs_on_two_workers(tmp_path):
    code = _docs_plugin()
    assert len(code.strip().splitlines()) < 40 and "workers=2" in code
    # Written from docs/architecture.md and docs/api.md: nothing of runs/ is imported.
    assert "evobots.runs" not in code and "from evobots" not in code
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    fitness, generations = proc.stdout.split()
    run_dir = tmp_path / "runs" / "peak"
    best = json.loads((run_dir / "best.json").read_text())
    assert best["fitness"] == pytest.approx(float(fitness)) and float(fitness) <= 0
    # The base class stopped it: at the target, or after its 10 generations.
    assert 1 <= int(generations) <= 10
    history = evobots.open_run(run_dir).history
    assert np.all(np.diff(history["best_ever"]) >= 0)


def test_replay_of_a_finished_run_reads_best_json_and_matches_its_replay(tmp_path):
    """A finished run replays from best.json and its config alone (a checkpoint pickled by
    an earlier evobots need not be trusted to watch the champion), exactly as the run's
    own replay.npz recorded it."""
    from evobots.sim.replay import Replay

    run = evobots.run("quadruped-sine", out=tmp_path / "q", seed=2,
                      overrides={"optimizer.population": 4, "optimizer.generations": 1,
                                 "physics.seconds": 0.5, "run.video": False})
    saved = Replay.load(tmp_path / "q" / "replay.npz")
    (tmp_path / "q" / "checkpoint").write_bytes(b"not a checkpoint")
    again = evobots.open_run(tmp_path / "q").replay()
    assert np.array_equal(again.pos, saved.pos) and np.array_equal(again.quat, saved.quat)
    longer = run.replay(seconds=1.0)
    assert len(longer.pos) > len(saved.pos)
