"""Recording one individual on a MuJoCo world: its trajectory and every link's pose per frame.

One ``MjData``, stepped in C by ``mj_step`` up to each frame due, recording every link's
world pose at the frame rate (engine-neutral :class:`~evobots.sim.replay.Poses`); it starts
from the same settled state as a rollout or batch and is bit-identical to them.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ...controllers.base import Controller
from ..backend import Trajectory
from ..replay import Poses
from .readout import own_columns, trajectory
from .world import MujocoWorld


def record_one(world: MujocoWorld, policy: Controller, seconds: float,
               fps: int) -> tuple[Poses, Trajectory]:
    """The poses of every plan link at ``fps`` from 0 up to but excluding ``seconds``, and
    the trajectory, of a one-row ``policy`` on ``world``."""
    if policy.n != 1:
        raise ValueError("record replays one individual")
    m = world.model
    phys = world.physics
    k = phys.substeps
    nctrl = phys.control_steps(seconds)
    times = np.arange(nctrl) * phys.control_dt
    policy.reset()
    seq = None if policy.reads_sensors else policy.open_loop(times)
    d = mujoco.MjData(m)
    world.load_start(d)
    nstate = len(world.init_state)
    states = np.empty((nctrl + 1, nstate))
    sens = np.empty((nctrl + 1, m.nsensordata))
    states[0], sens[0] = world.init_state, world.init_sensordata
    targets = np.empty((nctrl, world.nu))
    dt = m.opt.timestep
    # Frames at 0, 1/fps, ... up to but excluding ``seconds``: ``seconds · fps`` frames
    # make a video exactly ``seconds`` long.
    nframes = max(1, round(seconds * fps))
    # Link poses come from a second MjData's kinematics (after mj_step, d.xpos lags
    # d.qpos by a step), so the simulated data is never touched.
    links = np.array([m.body(lk.name).id for lk in world.plan.links])
    kin = mujoco.MjData(m)
    pos = np.empty((nframes, len(links), 3))
    quat = np.empty((nframes, len(links), 4))

    def frame(f: int) -> None:
        kin.qpos[:] = d.qpos
        mujoco.mj_kinematics(m, kin)
        pos[f], quat[f] = kin.xpos[links], kin.xquat[links]

    frame(0)
    next_frame = 1
    diverged = False
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
    for c in range(nctrl):
        if seq is not None:
            u = own_columns(world, seq[0, c])
        else:
            inputs = world.layout.process(sens[c][world.index.control])[None]
            u = own_columns(world, np.asarray(policy(c * phys.control_dt, inputs))[0])
        targets[c] = u
        d.ctrl[:] = world.targets_to_ctrl(u)
        step, end = c * k, (c + 1) * k
        while step < end:
            # Step in C up to the next frame due (or the next control update); equal to
            # stepping one by one, so replays stay identical to evaluations.
            due = (math.ceil((next_frame / fps - 1e-12) / dt) if next_frame < nframes
                   else end)
            n = min(end, max(step + 1, due)) - step
            mujoco.mj_step(m, d, nstep=n)
            step += n
            while next_frame < nframes and next_frame / fps <= step * dt + 1e-12:
                frame(next_frame)
                next_frame += 1
        mujoco.mj_getState(m, d, states[c + 1], full)
        sens[c + 1] = d.sensordata
        if not diverged and any(w.number for w in d.warning):
            diverged = True
    if next_frame < nframes:  # seconds shorter than a control step: hold the pose
        pos[next_frame:], quat[next_frame:] = pos[next_frame - 1], quat[next_frame - 1]
    return Poses(pos, quat), trajectory(world, states, sens, targets, diverged)
