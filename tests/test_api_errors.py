"""Mistakes made through the Python API: each is a row with its exact one-line
``evobots.UserError``, in the API's own argument names (``out=``, ``force=True``,
``resume=True``, never ``--out``, ``--force``, ``--seed``), and the sha256 of every file that
was there before, unchanged."""

from __future__ import annotations

import hashlib
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import evobots
from evobots.errors import UserError


def hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file below ``folder`` (lock files aside: taking one writes a pid)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != ".lock"}


def total(x: np.ndarray) -> np.ndarray:
    return x.sum(axis=1)


def _locked() -> Callable[[np.ndarray], np.ndarray]:
    """A fitness function that closes over a lock, which cannot be pickled."""
    lock = threading.Lock()

    def locked(x: np.ndarray) -> np.ndarray:
        with lock:
            return x.sum(axis=1)
    return locked


SMALL: dict[str, Any] = {"population": 6, "generations": 2}


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = Path(os.path.realpath(tmp_path_factory.mktemp("api")))
    evobots.evolve(total, evobots.RealSpace.box(-1, 1, 3), out=root / "done", **SMALL)
    (root / "mine").mkdir()
    (root / "mine" / "notes.txt").write_text("the user's own file\n")
    return root


@pytest.fixture
def root(base: Path, tmp_path: Path) -> Path:
    import shutil

    copy = Path(os.path.realpath(tmp_path)) / "r"
    shutil.copytree(base, copy)
    return copy


def _space(call: Callable[[], Any]) -> Callable[[Path], Any]:
    return lambda root: call()


#: (id, the call with the folder of files, the message with {root}).
ROWS: list[tuple[str, Callable[[Path], Any], str]] = [
    ("uniform-list", _space(lambda: evobots.IntSpace.uniform([1, 2], 3)),  # type: ignore[arg-type]
     "IntSpace.uniform(values=[1, 2], n=3): values is how many symbols each gene has (an int "
     ">= 1; the genes are 0..values-1), not the symbols themselves; map the genes to yours in "
     "the fitness function"),
    ("uniform-zero", _space(lambda: evobots.IntSpace.uniform(0, 3)),
     "IntSpace.uniform(values=0, n=3): values must be an int >= 1"),
    ("uniform-float", _space(lambda: evobots.IntSpace.uniform(2.5, 3)),  # type: ignore[arg-type]
     "IntSpace.uniform(values=2.5, n=3): values must be an int >= 1"),
    ("uniform-no-genes", _space(lambda: evobots.IntSpace.uniform(4, 0)),
     "IntSpace.uniform(values=4, n=0): n must be an int >= 1"),
    ("box-reversed", _space(lambda: evobots.RealSpace.box(5, -5, 3)),
     "RealSpace.box(low=5, high=-5, n=3): high must be >= low (the genes lie in [low, high])"),
    ("box-no-genes", _space(lambda: evobots.RealSpace.box(-5, 5, 0)),
     "RealSpace.box(low=-5, high=5, n=0): n must be an int >= 1 (how many genes)"),
    ("box-nan", _space(lambda: evobots.RealSpace.box(float("nan"), 5, 2)),
     "RealSpace.box(low=nan, high=5, n=2): low = nan: must be a finite number"),
    ("box-sigma", _space(lambda: evobots.RealSpace.box(0, 1, 2, sigma=0)),
     "RealSpace.box(low=0, high=1, n=2): sigma = 0: must be > 0 (a fraction of the range)"),
    ("run-none", lambda root: evobots.run(None, out=root / "x"),  # type: ignore[arg-type]
     "run(): preset = None: give a preset name (`evobots presets` lists them), the path of "
     "a config .toml or a config dict"),
    ("run-overrides-list",
     lambda root: evobots.run("onemax", overrides=["ga.population=5"],  # type: ignore[arg-type]
                              out=root / "x"),
     "run(): overrides = ['ga.population=5']: must be a dict of dotted keys to values, e.g. "
     "{'optimizer.population': 50}"),
    ("run-seed", lambda root: evobots.run("onemax", seed=-1, out=root / "x"),
     "run(): seed = -1: must be an int >= 0 (or None: the preset's seed)"),
    ("run-workers", lambda root: evobots.run("onemax", workers=0, out=root / "x"),
     "run(): workers = 0: must be in [1, 1024]"),
    ("evolve-population",
     lambda root: evobots.evolve(total, evobots.RealSpace.box(-1, 1, 3), out=root / "x",
                                 population=0),
     "evolve(): population = 0: must be in [2, 10000000]"),
    ("evolve-ga-key",
     lambda root: evobots.evolve(total, evobots.RealSpace.box(-1, 1, 3), out=root / "x",
                                 mutation_rate=2.0),
     "evolve(): mutation_rate = 2.0: must be in [0, 1]"),
    ("evolve-workers",
     lambda root: evobots.evolve(total, evobots.RealSpace.box(-1, 1, 3), out=root / "x",
                                 workers=0),
     "evolve(): workers = 0: must be in [1, 1024]"),
    ("run-into-a-run", lambda root: evobots.run("onemax", out=root / "done"),
     "{root}/done: already holds a run; resume it with evobots.open_run('{root}/done')"
     ".resume(), or pass force=True to start over"),
    ("evolve-into-a-run",
     lambda root: evobots.evolve(total, evobots.RealSpace.box(-1, 1, 3), out=root / "done",
                                 **SMALL),
     "{root}/done: already holds a run; resume it with evolve(..., resume=True), or pass "
     "force=True to start over"),
    ("evolve-into-users-folder",
     lambda root: evobots.evolve(total, evobots.RealSpace.box(-1, 1, 3), out=root / "mine",
                                 force=True, **SMALL),
     "evolve(): out='{root}/mine': the folder holds files and no evobots run (notes.txt); "
     "give a new or empty folder (force=True starts over only in a run's folder)"),
    ("lock-with-workers",
     lambda root: evobots.evolve(_locked(), evobots.RealSpace.box(-1, 1, 3),
                                 out=root / "x", workers=2, **SMALL),
     "evolve(workers=2): the fitness function _locked.<locals>.locked cannot be sent to "
     "worker processes (TypeError: cannot pickle '_thread.lock' object); use workers=1, or "
     "make what it holds at module level"),
    ("plot-history", lambda root: evobots.open_run(root / "done").plot(root / "done" /
                                                                       "history.csv"),
     "Run.plot(out='{root}/done/history.csv'): cannot write '.csv' pictures; use .png (or "
     ".svg, .pdf, .jpg)"),
    ("plot-folder", lambda root: evobots.open_run(root / "done").plot(root / "mine"),
     "Run.plot(out='{root}/mine'): is a folder; give a file name, such as "
     "'{root}/mine/fitness.png'"),
    ("plot-no-suffix", lambda root: evobots.open_run(root / "done").plot(root / "plot"),
     "Run.plot(out='{root}/plot'): no file suffix; use .png (or .svg, .pdf, .jpg)"),
    ("plot-over-runs-file",
     lambda root: evobots.open_run(root / "done").plot(root / "done" / "champion.png"),
     "Run.plot(out='{root}/done/champion.png'): belongs to the run {root}/done; give another "
     "file name"),
]


@pytest.mark.parametrize(("call", "message"), [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_one_line_in_the_apis_words_and_nothing_changes(root, call, message):
    before = hashes(root)
    with pytest.raises(UserError) as caught:
        call(root)
    assert str(caught.value) == message.replace("{root}", str(root))
    assert "\n" not in str(caught.value) and " --" not in str(caught.value)
    assert hashes(root) == before
    assert sorted(p.name for p in root.iterdir()) == ["done", "mine"]


def test_a_fitness_function_holding_a_lock_runs_with_one_worker(tmp_path):
    run = evobots.evolve(_locked(), evobots.RealSpace.box(-1, 1, 3), out=tmp_path / "l",
                         **SMALL)
    assert run.finished and len(run) == 2


def test_plot_returns_the_file_it_wrote(root):
    run = evobots.open_run(root / "done")
    out = root / "elsewhere" / "f.svg"
    assert run.plot(out) == out and out.read_bytes().lstrip().startswith(b"<?xml")
    assert run.plot() == root / "done" / "fitness.png"


def test_int_space_uniform_is_values_then_genes():
    space = evobots.IntSpace.uniform(values=3, n=5)
    assert space.alphabet == (3,) * 5
    assert evobots.IntSpace.uniform(np.int64(2), 4).alphabet == (2,) * 4
