"""Smoke test of benchmarks/scaling.py: it runs serial, pool and Ray side by side and its
JSON has the promised shape.

Speed is measured by the benchmark itself, never asserted here.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

if os.environ.get("CI") != "true":
    pytest.importorskip("ray", reason="Ray is not installed (pip install evobots[ray])")

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "scaling.py"


def _positive(x: object) -> bool:
    return isinstance(x, int | float) and math.isfinite(x) and x > 0


def test_quick_json_has_every_evaluator_and_the_driver_costs():
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--json"],
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # the whole of stdout is one JSON object
    t = doc["throughput"]
    assert set(t["evals_per_s"]) == set(t["ms_per_eval"]) == {"serial", "pool", "ray"}
    assert all(_positive(v) for v in t["evals_per_s"].values())
    for name in ("pool", "ray"):
        # Speed-ups are rates over the serial rate.
        assert t["speedup"][name] == pytest.approx(
            t["evals_per_s"][name] / t["evals_per_s"]["serial"], rel=0.01)
    assert t["ray_overhead_ms_per_eval"] == pytest.approx(
        t["ms_per_eval"]["ray"] - t["ms_per_eval"]["pool"], abs=0.01)
    assert t["ray_vs_pool"] == pytest.approx(
        t["evals_per_s"]["ray"] / t["evals_per_s"]["pool"], rel=0.01)
    # Ray's speed-up is the one measured beside serial in round 2.
    r2 = t["round2_ms_per_eval"]
    assert t["speedup"]["ray"] == pytest.approx(r2["serial"] / r2["ray"], rel=0.01)
    assert 1 <= t["ray_chunks"] <= t["individuals"]
    d = doc["driver"]
    assert d["generations"] == 3
    assert _positive(d["ms_per_generation"]) and _positive(d["db_write_ms_per_run"])
    assert _positive(t["ray_task_ms"])
    speedup = doc["model"]["speedup_at_cpus"]
    # More CPUs never predict less than one, nor more than one individual per CPU allows.
    assert all(0 < x <= int(p) for p, x in speedup.items())
    assert doc["load_average"]["before"]
