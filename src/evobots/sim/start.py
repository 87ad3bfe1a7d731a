"""Where a robot starts: one engine-neutral rule, so every backend drops a body from the
same place and a cross-engine check compares like with like.

The root goes above the terrain's start point (``Terrain.start``), either at the absolute
height ``Terrain.start_z`` (seed 001's framework drops its creatures from z = 2.5) or with the
robot's lowest point :data:`DROP` above the highest ground under its footprint, its joints
at :func:`start_angles`.
"""

from __future__ import annotations

import math

import numpy as np

from .plan import BodyPlan
from .terrain import Terrain

#: Start height: the robot's lowest point this far above the ground.
DROP = 0.005


def start_angles(plan: BodyPlan) -> dict[str, float]:
    """Each hinge's angle at the start: mid-range, what its servo holds while the robot
    settles, except an unlimited hinge without a position servo (free to turn, its range only
    scales targets), which starts at 0 as :meth:`BodyPlan.world_frames` poses it."""
    position = {a.joint for a in plan.actuators if a.mode == "position"}
    return {j.name: j.mid if j.limited or j.name in position else 0.0 for j in plan.hinges}


def start_height(plan: BodyPlan) -> float:
    """Root height that puts the robot's lowest point ``DROP`` above z = 0, joints at their
    :func:`start_angles`."""
    return -plan.lowest_point(start_angles(plan)) + DROP


def footprint_ground(plan: BodyPlan, terrain: Terrain) -> float:
    """The highest ground (m) under the robot at the terrain's start: the terrain's surface
    sampled over the disc of the plan's horizontal reach, at least as finely as the height
    field's cells, so a robot dropped on a slope starts clear of its uphill side."""
    x, y = terrain.start
    if not terrain.boxes and terrain.heightfield is None:
        return 0.0
    reach = plan.horizontal_reach(start_angles(plan))
    step = reach / 4
    hf = terrain.heightfield
    if hf is not None:
        step = min(step, 2 * hf.half[0] / (hf.cols - 1), 2 * hf.half[1] / (hf.rows - 1))
    n = int(math.ceil(reach / step)) if step > 0 else 0
    u = np.linspace(-reach, reach, 2 * n + 1)
    gx, gy = np.meshgrid(u, u)
    inside = gx * gx + gy * gy <= reach * reach
    ring = np.linspace(0.0, 2 * math.pi, 33)[:-1]
    px = np.concatenate([gx[inside], reach * np.cos(ring)]) + x
    py = np.concatenate([gy[inside], reach * np.sin(ring)]) + y
    return float(np.max(terrain.ground_height(px, py)))


def start_pos(plan: BodyPlan, terrain: Terrain) -> list[float]:
    """Where the root body starts: above ``terrain.start`` at ``terrain.start_z`` when set,
    else :func:`start_height` above the highest ground under the robot."""
    x, y = terrain.start
    if terrain.start_z is not None:
        return [float(x), float(y), float(terrain.start_z)]
    return [float(x), float(y), footprint_ground(plan, terrain) + start_height(plan)]
