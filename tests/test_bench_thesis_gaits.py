"""benchmarks/thesis_gaits.py measures a joint's swing as the replay shows it."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from evobots.robots.quadruped import quadruped_plan
from evobots.sim.replay import Poses, Replay
from evobots.sim.terrain import Terrain

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import thesis_gaits  # noqa: E402


def test_the_spine_swing_is_its_peak_to_peak_share_of_the_range(tmp_path):
    plan = quadruped_plan()
    names = [lk.name for lk in plan.links]
    frames = 60
    quat = np.zeros((frames, len(names), 4))
    quat[..., 0] = 1.0
    # The rear half twists about the body axis (x) between -12 and +12 degrees.
    half = np.radians(12.0) * np.sin(np.linspace(0, 4 * math.pi, frames)) / 2
    rear = names.index("rear")
    quat[:, rear] = np.stack([np.cos(half), np.sin(half), 0 * half, 0 * half], axis=1)
    for i, lk in enumerate(plan.links):  # its legs ride along with it
        if lk.parent == "rear" or (lk.parent and plan.links[names.index(lk.parent)].parent
                                   == "rear"):
            quat[:, i] = quat[:, rear]
    run = tmp_path / "Basic01"
    run.mkdir()
    Replay.of(plan, Terrain("flat"), Poses(np.zeros((frames, len(names), 3)), quat)).save(
        run / "replay.npz")
    (run / "best.json").write_text(json.dumps({"fitness": 1.5, "info": {"labels": []}}))
    rows = thesis_gaits.summarise(tmp_path)
    assert [r["run"] for r in rows] == ["Basic01"]
    spine = next(lk.joint for lk in plan.links if lk.joint and lk.joint.name == "spine")
    want = np.radians(24.0) / (spine.upper - spine.lower)
    assert abs(rows[0]["spine"] - want) < 0.01
    assert rows[0]["hips"] < 1e-9 and rows[0]["knees"] < 1e-9
