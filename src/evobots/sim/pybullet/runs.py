"""One individual's run on a PyBullet world from its saved state: its samples and replay frames.

Every run restores the settled state (``restoreState``, contact caches included, so the
order individuals run in never matters); the bodies are never rebuilt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...controllers.base import Controller
from ..backend import Trajectory
from ..replay import Poses
from .build import mat_to_quat, p
from .motors import apply_targets, step
from .readings import link_frames, read, root_frame
from .world import PybulletWorld, Reading


class Run:
    """One individual's samples, filled as it is simulated."""

    def __init__(self, world: PybulletWorld, nctrl: int) -> None:
        t = nctrl + 1
        sn = world.sensing
        self.world = world
        self.root_pos = np.empty((t, 3))
        self.up_z = np.empty(t)
        self.yaw = np.empty(t)
        self.root_speed = np.empty(t)
        self.joint_speed = np.empty(t)
        self.foot = np.zeros((t, len(sn.feet)), dtype=bool)
        self.body = np.zeros(t, dtype=bool)
        self.cheat = np.zeros(t, dtype=bool)
        self.raw = np.empty((t, sn.ncontrol))
        self.targets = np.zeros((nctrl, world.servos.n))
        self.diverged = world.unstable_start
        assert world.start is not None
        self.put(0, world.start)

    def put(self, s: int, r: Reading) -> None:
        self.root_pos[s], self.up_z[s], self.yaw[s] = r.root_pos, r.up_z, r.yaw
        self.root_speed[s], self.joint_speed[s] = r.root_speed, r.joint_speed
        self.foot[s], self.body[s], self.cheat[s] = r.foot, r.body, r.cheat
        self.raw[s] = r.sensors

    def hold(self, s: int) -> None:
        """After a divergence: samples from ``s`` on repeat the last good one."""
        for a in (self.root_pos, self.up_z, self.yaw, self.root_speed, self.joint_speed, self.foot,
                  self.body, self.cheat, self.raw):
            a[s:] = a[s - 1]

    def trajectory(self) -> Trajectory:
        w = self.world
        dt = w.physics.substeps * w.physics.timestep
        return Trajectory(
            time=np.arange(len(self.up_z)) * dt, root_pos=self.root_pos, up_z=self.up_z,
            foot_contact=self.foot, body_contact=self.body, cheat=self.cheat,
            targets=self.targets, joint_speed=self.joint_speed, root_speed=self.root_speed,
            sensors=w.layout.process(self.raw), diverged=self.diverged,
            yaw=np.unwrap(self.yaw))


@dataclass
class Frames:
    """Link poses collected at ``fps`` while an individual is simulated."""

    fps: int
    count: int
    pos: list[np.ndarray] = field(default_factory=list)
    quat: list[np.ndarray] = field(default_factory=list)

    def take(self, world: PybulletWorld) -> None:
        origin, rot, _ = root_frame(world)
        links = world.bodies.link_index
        fr = link_frames(world, links, (origin, rot))
        self.pos.append(np.array([fr[i][0] for i in links]))
        self.quat.append(np.array([mat_to_quat(fr[i][1]) for i in links]))

    def poses(self) -> Poses:
        """The frames; a run shorter than its frames (it diverged, or lasted less than a
        control step) holds its last pose."""
        pos, quat = self.pos[: self.count], self.quat[: self.count]
        pos += [pos[-1]] * (self.count - len(pos))
        quat += [quat[-1]] * (self.count - len(quat))
        return Poses(np.array(pos), np.array(quat))


def simulate_one(world: PybulletWorld, nctrl: int, targets: np.ndarray | None,
                 policy: Controller | None, frames: Frames | None = None) -> Run:
    """Run one individual from the settled state: open loop (``targets (nctrl, >= nu)``,
    the first nu columns used) or closed loop (a one-row ``policy``), collecting ``frames``
    on the way (the same physics either way)."""
    phys = world.physics
    k, dt = phys.substeps, phys.timestep
    run = Run(world, nctrl)
    p.restoreState(world.state, physicsClientId=world.client)
    nu = world.servos.n
    if frames is not None:
        frames.take(world)
    at = 0
    for c in range(nctrl):
        if targets is not None:
            u = targets[c, :nu]
        else:
            assert policy is not None
            inputs = world.layout.process(run.raw[c])[None]
            u = np.asarray(policy(c * k * dt, inputs), dtype=np.float64)[0, :nu]
        run.targets[c] = u
        apply_targets(world, u)
        if frames is None:
            step(world, k)
        else:
            for s in range(at + 1, at + k + 1):
                p.stepSimulation(physicsClientId=world.client)
                while (len(frames.pos) < frames.count
                       and len(frames.pos) / frames.fps <= s * dt + 1e-12):
                    frames.take(world)
        at += k
        r = read(world)
        if not r.finite():
            run.diverged = True
            run.targets[c + 1:] = u
            run.hold(c + 1)
            break
        run.put(c + 1, r)
    return run
