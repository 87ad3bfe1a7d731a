"""Shared test helpers: run the CLI in this process or in a subprocess, drive a GA loop
in-process."""

from __future__ import annotations

import os

# OpenBLAS picks its kernels by CPU: on an AVX-512 machine np.linalg.eigh (CMA-ES's
# covariance) rounds otherwise than on an AVX2 one, and a preset's recorded history
# (tests/fixtures/histories) parts from the second generation on. The AVX2 kernels run on
# every x86-64 CI machine; set before numpy loads OpenBLAS, and inherited by every process a
# test starts. The README says the same to users.
os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import csv
import gc
import subprocess
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from evobots.config import build_config
from evobots.runs.experiment import Experiment, build_environment

ROOT = Path(__file__).resolve().parents[1]
EVOBOTS = [sys.executable, "-m", "evobots.cli"]


def cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``evobots ARGS`` as a user would, capturing its output."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run([*EVOBOTS, *args], capture_output=True, text=True, cwd=cwd or ROOT,
                          timeout=timeout, env=env)


class CliResult(NamedTuple):
    """What :func:`cli` reports too: exit status and everything written to stdout/stderr."""

    returncode: int
    stdout: str
    stderr: str


def _exit_status(code: object) -> int:
    """The exit status ``sys.exit(code)`` gives a process (a message is status 1)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


@pytest.fixture
def run_cli(capfd: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    """``run_cli(*args) -> (returncode, stdout, stderr)``: ``evobots ARGS`` through
    ``evobots.cli.main`` in this process, from the same directory as :func:`cli`.

    It saves an interpreter start per call. Output is captured at the file descriptors, so
    what engines and worker processes write is there too, and Python warnings are added to
    stderr as an interpreter would print them. Use :func:`cli` where the process itself is
    under test: signals and kills, environment variables read at start-up, entry points.
    """
    from evobots.cli import main

    def run(*args: str, cwd: Path | None = None) -> CliResult:
        capfd.readouterr()  # what came before is not this command's
        here = os.getcwd()
        os.chdir(cwd or ROOT)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.resetwarnings()  # Python's defaults, not pytest's
                for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                                 ResourceWarning):
                    warnings.simplefilter("ignore", category)
                try:
                    code = main(list(args))
                except SystemExit as e:  # argparse: usage errors, --help, --version
                    code = _exit_status(e.code)
        finally:
            os.chdir(here)
            gc.collect()  # what a process's exit would close: a run's lock file, say
        sys.stdout.flush()
        sys.stderr.flush()
        out, err = capfd.readouterr()
        err += "".join(warnings.formatwarning(w.message, w.category, w.filename, w.lineno,
                                              w.line) for w in caught)
        return CliResult(code, out, err)

    return run


def make_task(preset: str, *sets: str, seed: int = 0):
    """The environment of a preset (or config file) with ``--set`` overrides, as a run
    builds it."""
    cfg, _ = build_config(preset, list(sets), seed)
    return build_environment(cfg)


def evolve(spec: str, sets: list[str] | None = None, seed: int = 0):
    """Run a whole evolution in-process (no run directory); returns the optimizer."""
    cfg, _ = build_config(spec, sets or [], seed)
    experiment = Experiment.assemble(cfg)
    experiment.evolve()
    return experiment.optimizer


def read_history(path: Path, drop_wall: bool = True) -> list[dict[str, str]]:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if drop_wall:
        for r in rows:
            r.pop("wall_s", None)
    return rows


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
