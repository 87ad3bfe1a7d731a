"""An install without the optional extras: MuJoCo runs work, and a part whose extra is missing
is one line naming it.

PyBullet is an extra (``pip install 'evobots[pybullet]'``). Each test runs the CLI in a
subprocess whose ``sitecustomize`` sets ``sys.modules["pybullet"] = None``, so that every
``import pybullet`` fails as on an install without it, in that process and in any worker it
starts (they inherit PYTHONPATH). A MuJoCo run that finishes there proves that nothing on its
path imports PyBullet.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import EVOBOTS, ROOT

PYBULLET_LINE = ("evobots: error: {what} needs the pybullet extra: "
                 "pip install 'evobots[pybullet]'")
SMALL_QUADRUPED = ["--set", "ga.population=6", "--set", "ga.generations=2",
                   "--set", "physics.seconds=0.5"]
SMALL_CREATURE = ["--set", "ga.population=4", "--set", "ga.generations=1",
                  "--set", "physics.seconds=0.5"]


@pytest.fixture(scope="module")
def blocked(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder whose sitecustomize makes PyBullet unimportable."""
    folder = tmp_path_factory.mktemp("no-pybullet")
    (folder / "sitecustomize.py").write_text(
        '"""PyBullet not installed: None in sys.modules makes its import fail."""\n'
        "import sys\n\n"
        "sys.modules['pybullet'] = None\n"
        "sys.modules['pybullet_data'] = None\n")
    return folder


def without_pybullet(blocked: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``evobots ARGS`` where PyBullet cannot be imported."""
    path = os.pathsep.join(p for p in (str(blocked), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"}
    return subprocess.run([*EVOBOTS, *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=120)


def test_the_block_works(blocked):
    # Else every test below would pass for the wrong reason.
    env = {**os.environ, "PYTHONPATH": str(blocked)}
    proc = subprocess.run([sys.executable, "-c", "import pybullet"], capture_output=True,
                          text=True, env=env, timeout=60)
    assert proc.returncode == 1 and "ModuleNotFoundError" in proc.stderr


def test_a_quadruped_run_needs_no_pybullet(blocked, tmp_path):
    out = tmp_path / "q"
    proc = without_pybullet(blocked, "run", "quadruped-cgp", *SMALL_QUADRUPED, "--seed", "1",
                            "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert (out / "best.json").is_file() and (out / "champion.mp4").is_file()


def test_a_creature_on_mujoco_needs_no_pybullet_and_crosscheck_names_the_extra(
        blocked, tmp_path):
    out = tmp_path / "c"
    proc = without_pybullet(blocked, "run", "creature-walk", *SMALL_CREATURE,
                            "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert (out / "best.json").is_file()
    proc = without_pybullet(blocked, "crosscheck", str(out))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [PYBULLET_LINE.format(what="crosscheck on pybullet")]
    assert proc.stdout == "" and not (out / "crosscheck.json").exists()


@pytest.mark.parametrize("args", [
    ["creature-walk", "--set", "physics.engine=pybullet", "--workers", "2"],
    ["creature-climb-compat"],  # PyBullet is that preset's engine
    ["quadruped-cgp", "--set", "physics.engine=pybullet"],
], ids=["physics.engine", "compat-preset", "quadruped"])
def test_a_pybullet_run_is_one_line_before_any_file(blocked, tmp_path, args):
    out = tmp_path / "p"
    proc = without_pybullet(blocked, "run", *args, *SMALL_CREATURE, "--out", str(out))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [PYBULLET_LINE.format(what="physics.engine = 'pybullet'")]
    assert not out.exists()


@pytest.mark.parametrize("mode", ["default", "compat"])
def test_evaluating_a_dna_file_on_pybullet_is_one_line(blocked, mode):
    # compat runs the framework's own calls (sim/pybullet/framework.py), default the backend.
    proc = without_pybullet(blocked, "evaluate", str(ROOT / "tests" / "fixtures" /
                                                     "elite_3genes.csv"),
                            "--engine", "pybullet", "--mode", mode, "--terrain", "flat")
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [PYBULLET_LINE.format(what="physics.engine = 'pybullet'")]



def test_a_sweep_on_pybullet_without_the_extra_is_refused_before_any_run(blocked, tmp_path):
    sweep = tmp_path / "pb.toml"
    sweep.write_text('base = "quadruped-sine"\nseeds = 1\nname = "{engine}{seed:02d}"\n'
                     '[axes.engine]\nmj = { "physics.engine" = "mujoco" }\n'
                     'pb = { "physics.engine" = "pybullet" }\n'
                     '[quick]\n"optimizer.population" = 4\n"optimizer.generations" = 1\n')
    out = tmp_path / "out"
    proc = without_pybullet(blocked, "sweep", str(sweep), "--quick", "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    want = PYBULLET_LINE.format(what=f"{sweep}: run pb01: physics.engine = 'pybullet'")
    assert proc.stderr.strip() == want
    assert not out.exists()  # nothing written, no run recorded failed
