"""Smoke test of benchmarks/ga_vs_deap.py: it runs and its outputs have the promised shape.

Speed is measured by the benchmark itself, never asserted here.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("deap")  # the `bench` extra

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "ga_vs_deap.py"
SETTINGS = ("100x300", "1000x1000")


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True,
                          text=True, timeout=240)


def _positive(x: object) -> bool:
    return isinstance(x, int | float) and math.isfinite(x) and x > 0


def test_quick_json_is_one_object_with_ratios_per_setting():
    proc = _run("--quick", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # the whole of stdout is one JSON object
    assert isinstance(doc, dict)
    assert set(doc["speedup"]) == set(SETTINGS)
    for name in SETTINGS:
        assert _positive(doc["speedup"][name])
        ms = doc["ms_per_gen"][name]
        assert {"evobots", "deap", "evobots_runner"} <= set(ms)
        assert all(_positive(v) for v in ms.values())
        # The ratio is DEAP time over evobots time.
        assert doc["speedup"][name] == pytest.approx(ms["deap"] / ms["evobots"])
        setting = doc["settings"][name]
        seeds = setting["seeds"]
        for side in ("evobots", "deap"):
            gens = doc["generations_to_optimum"][name][side]
            assert len(gens) == seeds
            assert all(g is None or (isinstance(g, int) and g >= 0) for g in gens)
            q = setting["quality"][side]
            # Best fitness per generation: generation 0 up to the cap, within [0, bits].
            curve = q["mean_best_per_generation"]
            assert len(curve) == setting["generation_cap"] + 1
            assert all(0 <= b <= setting["bits"] for b in curve)
        assert 0 <= setting["quality"]["best_at_cap"]["p"] <= 1


def test_default_output_is_a_ratio_table():
    proc = _run("--quick", "--no-io", "--generations", "2")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "speedup" in out and "DEAP ms" in out and "evobots ms" in out
    for name in SETTINGS:
        assert any(line.startswith(name) and line.rstrip().endswith("x")
                   for line in out.splitlines())
    with pytest.raises(json.JSONDecodeError):
        json.loads(out)
