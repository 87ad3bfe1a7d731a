"""Smoke tests of benchmarks/cgp_vs_halcgp.py and benchmarks/cgp_literature.py: they run and
their outputs have the promised shape. Speed is measured by the benchmarks, never here."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VS = ROOT / "benchmarks" / "cgp_vs_halcgp.py"
LITERATURE = ROOT / "benchmarks" / "cgp_literature.py"
PEER = ROOT / ".venv-peers" / "halcgp" / "bin" / "python"


def _run(script: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(script), *args], capture_output=True,
                          text=True, timeout=240)


def _rate(x: object) -> bool:
    return isinstance(x, int | float) and math.isfinite(x) and x > 0


def test_evobots_sides_run_in_lockstep_and_one_at_a_time():
    proc = _run(VS, "--quick", "--no-peer", "--json", "--settings", "1x100@0.05,1x300@0.02")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert set(doc["settings"]) == {"1x100@0.05", "1x300@0.02"}
    for setting in doc["settings"].values():
        sides = setting["sides"]
        assert set(sides) == {"evobots", "evobots_lockstep", "evobots_lockstep_rows"}
        # The benchmark checks that lockstep and single runs agree; so do their summaries.
        assert sides["evobots"]["to_success"] == sides["evobots_lockstep"]["to_success"] \
            == sides["evobots_lockstep_rows"]["to_success"]
        assert all(_rate(s["evals_per_s"]) and _rate(s["evals_per_cpu_s"])
                   for s in sides.values())
        assert len(sides["evobots"]["to_success"]) == setting["seeds"] == 2


@pytest.mark.skipif(not PEER.exists(), reason="no hal-cgp venv at .venv-peers/halcgp")
def test_the_peer_runs_and_the_table_has_ratios():
    proc = _run(VS, "--settings", "1x100@0.05", "--seeds", "1", "--cap", "60")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert any(line.startswith("1x100@0.05") and "hal-cgp" in line for line in lines)
    assert any("lockstep" in line and line.rstrip().endswith("x") for line in lines)
    assert "Mann-Whitney" in proc.stdout and "target" in proc.stdout


def test_literature_rows_report_success_and_quartiles():
    proc = _run(LITERATURE, "--quick", "--json", "--rows", "parity3,koza2", "--seeds", "2")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert set(doc["rows"]) == {"parity3", "koza2"}
    for row in doc["rows"].values():
        assert row["seeds"] == 2 and 0 <= row["solved"] <= 2
        assert row["success_rate"] == row["solved"] / 2
        assert len(row["evaluations"]) == 2
        if row["median"] is not None:
            assert row["q1"] <= row["median"] <= row["q3"]


def test_unknown_settings_are_one_line():
    proc = _run(VS, "--no-peer", "--settings", "1x7@0.5")
    assert proc.returncode == 2 and "unknown setting" in proc.stderr
