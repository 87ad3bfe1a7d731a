"""Worker counts: capped at the population, a warning above the machine's cores."""

from __future__ import annotations

import pytest

from evobots import cli
from evobots.runs.run_loop import worker_count
from evobots.sim.backend import available_cores

from .conftest import read_history


def test_workers_are_capped_at_the_population_and_too_many_are_said(capsys):
    cores = available_cores()
    assert worker_count(1000, 60, warn=False) == 60
    assert worker_count(3, 60, warn=False) == 3
    assert worker_count(cores, 60) == min(cores, 60)
    assert capsys.readouterr().err == ""  # no more than the cores: nothing to say
    worker_count(cores + 1, 60)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{cores + 1} workers on {cores} CPU cores" in err[0]


@pytest.mark.parametrize("cores", [2, 8])
def test_a_thousand_workers_run_as_few_as_the_population_needs(tmp_path, capfd, monkeypatch,
                                                                cores):
    """The pool is made with 4 workers, the population; the warning compares those 4 (not
    the 1000 asked for) with the cores, whatever this machine has."""
    from evobots.evaluation.pool import ProcessPool
    from evobots.runs import run_loop

    monkeypatch.setattr(run_loop, "available_cores", lambda: cores)
    pools: list[int] = []
    made = ProcessPool.__init__

    def counted(self, environment, workers, *args, **kwargs):
        pools.append(workers)
        made(self, environment, workers, *args, **kwargs)

    monkeypatch.setattr(ProcessPool, "__init__", counted)
    out, ref = tmp_path / "many", tmp_path / "one"
    sets = ["--set", "ga.population=4", "--set", "ga.generations=3", "--set", "onemax.bits=20"]
    assert cli.main(["run", "onemax", *sets, "--workers", "1000", "--out", str(out),
                     "--quiet"]) == 0
    err = capfd.readouterr().err.strip().splitlines()
    warning = (f"evobots: warning: 4 workers on {cores} CPU cores; more workers than cores "
               "slows the run down")
    assert err == ([warning] if cores < 4 else [])
    assert pools == [4]
    assert cli.main(["run", "onemax", *sets, "--out", str(ref), "--quiet"]) == 0
    assert pools == [4]  # one worker: no pool
    assert read_history(out / "history.csv") == read_history(ref / "history.csv")
