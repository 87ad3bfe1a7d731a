"""The Python API: the README's examples as written, and runs shared with the CLI."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import evobots
from evobots.errors import UserError

from . import gl
from .conftest import ROOT, read_history

README = (ROOT / "README.md").read_text()


def _python_blocks(section: str) -> list[str]:
    body = README.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)


def _script(tmp_path, code: str) -> subprocess.CompletedProcess:
    script = tmp_path / "example.py"
    script.write_text(code)
    return subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def test_readme_evolve_example_runs_as_written_and_the_cli_reads_its_run(run_cli, tmp_path):
    """Unguarded script, a function in __main__, two workers: as a user would write it."""
    first = _python_blocks("Python API")[0]
    assert "workers=2" in first and "__name__" not in first
    proc = _script(tmp_path, first)
    assert proc.returncode == 0, proc.stderr
    fitness = float(proc.stdout.split()[0])
    run_dir = tmp_path / "runs" / "sphere"
    best = json.loads((run_dir / "best.json").read_text())
    assert best["fitness"] == pytest.approx(fitness) and fitness > -0.5  # near the optimum 0
    for args in (["show", str(run_dir)], ["plot", str(run_dir)]):
        r = run_cli(*args)
        assert r.returncode == 0, r.stderr
    before = read_history(run_dir / "history.csv")
    # The function is kept by reference (__main__:sphere), never by value: the command line
    # cannot import a script's __main__, and says so in one line, changing nothing.
    function = tomllib.loads((run_dir / "config.toml").read_text())["function"]
    assert function["name"] == "__main__:sphere" and function["pickle"] == ""
    assert len(function["source_sha256"]) == 64
    for args in (["resume", str(run_dir), "--quiet"],
                 ["run", str(run_dir / "config.toml"), "--out", str(tmp_path / "again"),
                  "--quiet", "--workers", "1"]):
        r = run_cli(*args)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and "function.name = '__main__:sphere'" in r.stderr
        assert "store_function='value'" in r.stderr
    assert read_history(run_dir / "history.csv") == before


def test_readme_preset_example_runs_as_written(tmp_path):
    gl.require()
    second = _python_blocks("Python API")[1]
    proc = _script(tmp_path, "import evobots\n" + second)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "runs" / "q" / "again.mp4").stat().st_size > 1000
    run = evobots.open_run(tmp_path / "runs" / "q")
    assert len(run.history["best"]) == 3 and run.best is not None
    assert (tmp_path / "runs" / "q" / "cgp.svg").exists()


def _onemax_bits(x):
    return x.sum(axis=1)


def test_evolve_kills_resume_and_workers_give_one_history(tmp_path):
    space = evobots.BitSpace(40)
    kw = {"population": 30, "generations": 12, "seed": 4, "mutation_rate": 0.02}
    one = evobots.evolve(_onemax_bits, space, out=tmp_path / "one", **kw)
    two = evobots.evolve(_onemax_bits, space, out=tmp_path / "two", workers=2, **kw)
    h1, h2 = one.history, two.history
    assert all(np.array_equal(h1[c], h2[c]) for c in h1 if c != "wall_s")
    assert len(h1["best"]) == 12 and h1["evaluations"][-1] > 30
    assert one.best.fitness == h1["best_ever"][-1] and one.best.genome.dtype == np.uint8
    assert int(one.best.genome.sum()) == one.best.fitness
    # An importable function is kept by name, not by value.
    function = tomllib.loads((tmp_path / "one" / "config.toml").read_text())["function"]
    assert function["name"] == "tests.test_api:_onemax_bits" and function["pickle"] == ""
    # A second evolve into the same folder refuses; resume=True continues, force restarts.
    with pytest.raises(UserError, match="already holds a run"):
        evobots.evolve(_onemax_bits, space, out=tmp_path / "one", **kw)
    again = evobots.evolve(_onemax_bits, space, out=tmp_path / "one", resume=True, **kw)
    assert np.array_equal(again.history["best"], h1["best"])
    assert [len(g) for g in again.individuals] == [30] * 12


def test_evolve_says_in_one_line_what_a_bad_function_returned(tmp_path):
    with pytest.raises(UserError, match="returned 1 fitness values for a batch of 10"):
        evobots.evolve(lambda x: x.sum(), evobots.RealSpace.box(0, 1, 3), population=10,
                       generations=2, out=tmp_path / "bad")


def test_run_preset_with_overrides_and_open_run(tmp_path):
    run = evobots.run("x-squared", overrides={"ga.population": 12, "ga.generations": 4},
                      seed=3, out=tmp_path / "x")
    assert run.config.optimizer.population == 12
    assert run.best.phenotype["x_squared"] == run.best.fitness
    assert evobots.open_run(tmp_path / "x").history["generation"].tolist() == list(
        range(len(run)))
    with pytest.raises(UserError, match="optimizer.population = 1: must be in"):
        evobots.run("x-squared", overrides={"ga.population": 1}, out=tmp_path / "y")
    with pytest.raises(UserError, match="no such run directory"):
        evobots.open_run(tmp_path / "nope")


IMPORT_CHECK = ("import os, json; e=dict(os.environ); import evobots, matplotlib; "
                "assert dict(os.environ)==e; import sys; "
                "print(matplotlib.get_backend(), 'mujoco' in sys.modules)")


@pytest.mark.parametrize("backend", ["svg", "pdf"])
def test_import_changes_no_environment_and_no_matplotlib_backend(backend):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["MPLBACKEND"] = backend
    proc = subprocess.run([sys.executable, "-c", IMPORT_CHECK], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [backend, "False"]  # the user's backend; MuJoCo not loaded
