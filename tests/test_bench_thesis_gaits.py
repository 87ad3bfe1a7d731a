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


def _hips_replay(tmp_path, phases: dict[str, float], amp: dict[str, float]):
    """A replay whose hips swing about +y, leg by leg, with the given phase and amplitude
    (the shins ride along with their thighs)."""
    plan = quadruped_plan()
    names = [lk.name for lk in plan.links]
    frames = 90
    t = np.linspace(0, 6 * math.pi, frames)
    quat = np.zeros((frames, len(names), 4))
    quat[..., 0] = 1.0
    for leg, phase in phases.items():
        half = np.radians(20.0) * amp.get(leg, 1.0) * np.sin(t + phase) / 2
        q = np.stack([np.cos(half), 0 * half, np.sin(half), 0 * half], axis=1)
        quat[:, names.index(f"{leg}_thigh")] = q
        quat[:, names.index(f"{leg}_shin")] = q
    run = tmp_path / "Trot01"
    run.mkdir()
    Replay.of(plan, Terrain("flat"), Poses(np.zeros((frames, len(names), 3)), quat)).save(
        run / "replay.npz")
    (run / "best.json").write_text(json.dumps({"fitness": 1.0, "info": {"labels": []}}))
    return thesis_gaits.summarise(tmp_path)[0]


def test_a_trot_couples_the_diagonals_and_opposes_left_and_right(tmp_path):
    row = _hips_replay(tmp_path, {"FL": 0.0, "RR": 0.0, "FR": math.pi, "RL": math.pi}, {})
    assert row["diag"] > 0.99 and row["lr"] < -0.99 and row["legs"] == 4


def test_a_gait_pulled_by_two_legs_counts_two(tmp_path):
    row = _hips_replay(tmp_path, {"FL": 0.0, "FR": 0.5, "RL": 1.0, "RR": 2.0},
                       {"FL": 1.0, "FR": 0.9, "RL": 0.2, "RR": 0.1})
    assert row["legs"] == 2
    assert row["leg_FL"] > row["leg_RL"] and row["rise_cm"] == 0.0
