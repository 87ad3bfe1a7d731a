"""benchmarks/damage_recovery.py and benchmarks/qd_throughput.py run end to end on tiny
maps: every answer to a damage is measured, re-evolution gets 100 times trial and error's
evaluations, a rerun takes its rows from the cache, and the overhead part times optimizer and
physics apart (their numbers are docs/qd.md's)."""

from __future__ import annotations

import json
import subprocess
import sys

from .conftest import ROOT


def test_damage_recovery_measures_all_four_answers_and_reuses_its_maps(tmp_path):
    args = [sys.executable, str(ROOT / "benchmarks" / "damage_recovery.py"), "--quick",
            "--maps", "2", "--damages", "missing:FL", "--trials", "2", "--workers", "1",
            "--work", str(tmp_path / "work"), "--json", str(tmp_path / "out.json")]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=280, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "out.json").read_text())
    assert len(doc["rows"]) == 2 and [e["damage"] for e in doc["table"]] == ["missing:FL"]
    for r in doc["rows"]:
        k = r["ite"]["evaluations"]
        assert 1 <= k <= 2 and r["random"]["evaluations"] == k
        assert r["reevolve"]["evaluations"] >= 100 * k
    assert "| missing:FL | 2 |" in proc.stdout and "median trials" in proc.stdout
    again = subprocess.run(args, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert again.returncode == 0
    assert json.loads((tmp_path / "out.json").read_text())["rows"] == doc["rows"]


def test_qd_throughput_times_the_optimizer_apart_from_the_physics(tmp_path):
    args = [sys.executable, str(ROOT / "benchmarks" / "qd_throughput.py"), "--quick",
            "--part", "overhead", "--json", str(tmp_path / "out.json")]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=280, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "out.json").read_text())
    o = doc["overhead"]
    assert o["evaluations"] == 40 and 0 < o["optimizer_s"] < o["environment_s"]
    assert "maps" not in doc  # --part overhead: the maps part is two plain runs
    assert "optimizer / physics" in proc.stdout
