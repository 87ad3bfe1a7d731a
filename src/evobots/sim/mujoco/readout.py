"""Each world's own reading of a shared batch: its target columns, sensor vector, trajectory.

Worlds whose models have the same array sizes share one rollout or batch even when their
bodies differ (evolved joint ranges, another sensor layout): each world keeps its own map
from targets to controls and its own sensor processing, so an individual's trajectory is the
one it gets simulated alone (``tests/test_mixed_bodies.py``, ``tests/test_mujoco_bodies.py``).
"""

from __future__ import annotations

import numpy as np

from ..backend import Trajectory
from ..sensors import TOUCH_THRESHOLD, SensorLayout
from .world import MujocoWorld


def own_columns(world: MujocoWorld, targets: np.ndarray) -> np.ndarray:
    """The first ``world.nu`` columns of targets ``(..., J)``: the ones that drive this
    world's servos when the batch's controllers are padded to a wider body's."""
    nu = world.nu
    if targets.shape[-1] < nu:
        raise ValueError(f"the controllers give {targets.shape[-1]} targets; body plan "
                         f"{world.plan.name} has {nu} servos")
    return targets if targets.shape[-1] == nu else targets[..., :nu]


def stacked_ctrl_maps(ws: list[MujocoWorld]) -> tuple[np.ndarray, np.ndarray]:
    """Every world's own target-to-angle map, stacked: ``mid (n, nu)``, ``half (n, nu)``."""
    return np.stack([w.ctrl_mid for w in ws]), np.stack([w.ctrl_half for w in ws])


#: Worlds that read their controller's sensors alike: (layout, control addresses, rows).
SensorGroup = tuple[SensorLayout, np.ndarray, np.ndarray | None]


def sensor_groups(ws: list[MujocoWorld]) -> list[SensorGroup]:
    """The batch's rows grouped by how their sensor vector is made (layout and sensordata
    addresses), so each group is processed in one vectorised call; one group of all rows
    (``rows`` None) when every world reads alike, the usual case."""
    w0 = ws[0]
    if all(w.layout is w0.layout and w.index is w0.index for w in ws):
        return [(w0.layout, w0.index.control, None)]
    keyed: dict[tuple[object, ...], list[int]] = {}
    first: dict[tuple[object, ...], MujocoWorld] = {}
    for i, w in enumerate(ws):
        lay = w.layout
        key = (lay.names, lay.kinds, lay.offset.tobytes(), lay.scale.tobytes(),
               w.index.control.tobytes())
        keyed.setdefault(key, []).append(i)
        first.setdefault(key, w)
    sizes = {w.layout.size for w in first.values()}
    if len(sizes) > 1:
        raise ValueError(f"one batch of worlds gives controllers {sorted(sizes)} sensors: "
                         "a policy needs one sensor vector size")
    if len(keyed) == 1:
        return [(w0.layout, w0.index.control, None)]
    return [(first[key].layout, first[key].index.control, np.asarray(rows))
            for key, rows in keyed.items()]


def controller_inputs(groups: list[SensorGroup], sensordata: np.ndarray) -> np.ndarray:
    """The controller's sensor vectors ``(n, S)`` from raw ``sensordata (n, nsensordata)``."""
    if len(groups) == 1:
        lay, control, _ = groups[0]
        return lay.process(sensordata[:, control])
    out = np.empty((len(sensordata), groups[0][0].size))
    for lay, control, rows in groups:
        out[rows] = lay.process(sensordata[rows][:, control])
    return out


def trajectory(world: MujocoWorld, states: np.ndarray, sensordata: np.ndarray,
               targets: np.ndarray, diverged: bool) -> Trajectory:
    """One individual's engine-neutral trajectory from its sampled full-physics states and
    sensordata (the settled start first, then one per control step)."""
    sl = world.slices
    qpos = states[:, sl["qpos"]]
    qvel = states[:, sl["qvel"]]
    w, x, y = qpos[:, 3], qpos[:, 4], qpos[:, 5]
    norm2 = w * w + x * x + y * y + qpos[:, 6] ** 2
    safe = np.where(norm2 > 0, norm2, 1.0)
    up_z = 1.0 - 2.0 * (x * x + y * y) / safe
    z = qpos[:, 6]
    yaw = np.unwrap(np.arctan2(2.0 * (w * z + x * y), safe - 2.0 * (y * y + z * z)))
    idx = world.index
    finite = bool(np.isfinite(states).all() and np.isfinite(sensordata).all())
    return Trajectory(
        time=states[:, sl["time"]][:, 0].copy(),
        root_pos=qpos[:, :3].copy(),
        up_z=up_z,
        foot_contact=sensordata[:, idx.feet] > 0.5,  # contacts found: 0, 1, ...
        body_contact=np.asarray((sensordata[:, idx.body] > 0.5).any(axis=1)) if len(idx.body)
        else np.zeros(len(states), dtype=bool),
        cheat=np.asarray((sensordata[:, idx.cheat] > TOUCH_THRESHOLD).any(axis=1))
        if len(idx.cheat)
        else np.zeros(len(states), dtype=bool),
        targets=np.asarray(targets, dtype=np.float64),
        joint_speed=np.abs(qvel[:, world.hinge_dofs]).max(axis=1) if len(world.hinge_dofs)
        else np.zeros(len(states)),
        root_speed=np.linalg.norm(qvel[:, :3], axis=1),
        sensors=world.layout.process(sensordata[:, idx.control]),
        diverged=diverged or not finite or world.unstable_start,
        yaw=yaw,
    )
