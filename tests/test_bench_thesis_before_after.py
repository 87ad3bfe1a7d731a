"""benchmarks/thesis_before_after.py pairs two sweeps' runs by name."""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import thesis_before_after  # noqa: E402


def _sweep(folder: Path, runs: dict[str, tuple[float, list[str]]]) -> Path:
    for name, (fitness, labels) in runs.items():
        (folder / name).mkdir(parents=True)
        (folder / name / "best.json").write_text(
            json.dumps({"fitness": fitness, "info": {"labels": labels}}))
    (folder / "Unfinished01").mkdir()  # no best.json: not a pair
    return folder


def test_pairs_by_name_count_identical_runs_and_labels(tmp_path):
    before = _sweep(tmp_path / "b", {"A01": (10.0, ["fell"]), "A02": (8.0, []),
                                     "B01": (12.0, ["airborne"]), "Only01": (1.0, [])})
    after = _sweep(tmp_path / "a", {"A01": (7.0, []), "A02": (8.0, []),
                                    "B01": (9.0, ["crawling"])})
    r = thesis_before_after.compare(before, after)
    assert [p["run"] for p in r["pairs"]] == ["A01", "A02", "B01"]
    assert r["identical"] == 1
    assert r["before"]["labelled"] == 2 and r["after"]["labelled"] == 1
    assert r["before"]["best"] == "B01" and r["after"]["mean"] == 8.0
    assert r["wilcoxon_p"] is not None and 0 < r["wilcoxon_p"] <= 1
