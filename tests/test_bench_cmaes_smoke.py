"""benchmarks/cmaes_vs_ga.py runs end to end on the function problems and gives every side the
GA's evaluation budget (the speed and quality numbers are docs/benchmarks.md's)."""

from __future__ import annotations

import json
import subprocess
import sys

from .conftest import ROOT

SCRIPT = ROOT / "benchmarks" / "cmaes_vs_ga.py"


def test_the_budget_is_the_ga_s_and_a_rerun_takes_its_runs_from_the_cache(tmp_path):
    args = [sys.executable, str(SCRIPT), "--problems", "sphere", "--seeds", "3",
            "--workers", "1", "--cache", str(tmp_path / "runs.jsonl"),
            "--json", str(tmp_path / "out.json")]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "out.json").read_text())
    runs = doc["runs"]
    assert {(r["side"], r["seed"]) for r in runs} == {(s, i) for s in ("ga", "cma-es", "ipop")
                                                      for i in range(3)}
    budget = runs[0]["budget"]
    assert all(r["evaluations"] <= r["budget"] == budget for r in runs)
    assert all(r["evaluations"] == budget for r in runs if r["side"] == "ga")
    assert doc["table"][0]["winner"] == "cma-es"  # the sphere is CMA-ES's problem
    again = subprocess.run(args, capture_output=True, text=True, timeout=240)
    assert again.returncode == 0 and json.loads((tmp_path / "out.json").read_text())["runs"] == runs
    assert len((tmp_path / "runs.jsonl").read_text().splitlines()) == 9
