"""Seed 001's creatures run the way the coursework framework runs them in PyBullet, call for
call: ``compat`` mode on PyBullet.

The framework's ``Simulation.run_creature`` (seed 001, ``001_e0ca6cfaada6d886.txt``, 4.1-4.2)
does, for every creature, on one DIRECT client it keeps:

1. ``resetSimulation``; ``setPhysicsEngineParameter(enableFileCaching=0)``;
   ``setGravity(0, 0, -10)``; a ``GEOM_PLANE`` collision shape and a multibody of it;
2. writes ``Creature.to_xml()`` to a file and loads it with ``loadURDF`` and no flags, so PyBullet
   turns each cylinder into a convex mesh (no ``URDF_USE_IMPLICIT_CYLINDER``), computes every
   link's inertia from that shape's bounding box (no ``URDF_USE_INERTIA_FROM_FILE``), and
   gives links its default friction (0.5, times the plane's 0.5) and damping (0.04);
3. ``resetBasePositionAndOrientation`` to (0, 0, 2.5), upright;
4. 2400 times: ``stepSimulation``; on steps 0, 24, 48, ... one
   ``setJointMotorControl2(VELOCITY_CONTROL, targetVelocity=motor.get_output(), force=5)``
   per joint, in joint order; then ``getBasePositionAndOrientation`` into
   ``Creature.update_position``, which keeps the first position and the last;
5. its distance travelled: the 3-D norm between those two positions (so, dropped from
   2.5 m, about 2 m of it is the fall).

:func:`run_framework` does exactly that, with the URDF of
:func:`evobots.robots.framework.framework_urdf` written to a private temporary directory
(removed when the runner closes). It records the root position after every step, so a
trajectory can be compared with the framework's position for position, and samples the
readings the creature labels need (contacts, uprightness, speeds) every motor update;
reading them does not change the simulation.

The framework's mountain (``ground = "mountain"``) is the coursework's ``cw-envt.py``
arena: a floor box ``arena`` m square and 0.5 m thick with its top at z = 0, four walls
1 m high and 0.5 m thick on its edges, and ``gaussian_pyramid.urdf`` loaded with a fixed
base at (0, 0, -1) (its mesh: :mod:`evobots.sim.framework_mountain`), then the creature.
"""

from __future__ import annotations

import atexit
import math
import os
import shutil
import tempfile
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..backend import PhysicsOptions, Trajectory, World
from ..framework_mountain import FrameworkMountain
from ..plan import BodyPlan
from ..replay import Poses
from ..terrain import Terrain
from . import _drop_renderer
from .build import p

Ground = Literal["plane", "mountain"]
#: The framework's constants: 2400 steps of 1/240 s, motors every 24 steps, force 5.
STEPS = 2400
UPDATE_EVERY = 24
FORCE = 5.0
GRAVITY = 10.0
#: Where ``run_creature`` puts the creature, and where the mountain runs start it.
PLANE_START = (0.0, 0.0, 2.5)
MOUNTAIN_START = (5.0, -4.0, 1.0)
#: A contact closer than this (m) counts as touching (as the PyBullet backend's).
CONTACT_DISTANCE = 1e-4


@dataclass(frozen=True)
class FrameworkRun:
    """One creature's run: the root position after every step (``(steps, 3)``, what
    ``update_position`` is given), and every ``UPDATE_EVERY`` steps plus the last, the
    samples for labels: the step index, any link touching the ground, the root's up-axis z,
    its speed, the fastest joint and the motor targets set at that step."""

    positions: np.ndarray
    sample_steps: np.ndarray
    contact: np.ndarray
    up_z: np.ndarray
    root_speed: np.ndarray
    joint_speed: np.ndarray
    targets: np.ndarray
    diverged: bool
    poses: Poses | None = None

    @property
    def distance(self) -> float:
        """The framework's ``get_distance_travelled``: 3-D, first to last position."""
        if len(self.positions) < 2:
            return 0.0
        return float(np.linalg.norm(np.asarray(self.positions[0]) -
                                    np.asarray(self.positions[-1])))

    def trajectory(self, timestep: float = 1 / 240) -> Trajectory:
        """The run as an engine-neutral trajectory: sampled at every motor update and the
        last step (times are those of the steps' ends), every step's position kept."""
        s = self.sample_steps
        n = len(s)
        return Trajectory(
            time=(s + 1) * timestep, root_pos=self.positions[s].copy(), up_z=self.up_z,
            foot_contact=np.zeros((n, 0), bool), body_contact=self.contact,
            cheat=np.zeros(n, bool), targets=self.targets[1:], joint_speed=self.joint_speed,
            root_speed=self.root_speed, sensors=np.zeros((n, 0)), diverged=self.diverged,
            positions=self.positions)


@dataclass
class FrameworkWorld(World):
    """A creature to be run by :class:`FrameworkRunner`: its framework URDF and motors,
    with the compat body plan and the terrain that describe it to the rest of evobots
    (link counts, replays, the ground under it)."""

    plan: BodyPlan
    terrain: Terrain
    physics: PhysicsOptions
    urdf: str
    pulse: tuple[bool, ...]
    freq: tuple[float, ...]
    ground: Ground
    start: tuple[float, float, float]
    arena: float = 20.0
    unstable_start: bool = False
    duplicate_names: bool = False

    def run(self, seconds: float, fps: int | None = None) -> FrameworkRun:
        steps = max(1, round(seconds / self.physics.timestep))
        return runner().run(self.urdf, self.pulse, self.freq, ground=self.ground,
                            start=self.start, steps=steps,
                            update_every=self.physics.substeps, arena=self.arena,
                            gravity=self.physics.gravity, fps=fps)


class FrameworkRunner:
    """A DIRECT client and a private folder of files, used as the framework uses its
    ``Simulation``: one creature at a time, the world rebuilt for each."""

    def __init__(self) -> None:
        self.pid = os.getpid()
        self.client = int(p.connect(p.DIRECT))
        _drop_renderer(self.client)
        self.dir = Path(tempfile.mkdtemp(prefix="evobots-framework-"))
        self._mountains: dict[FrameworkMountain, Path] = {}
        self._finalizer = weakref.finalize(self, _cleanup, self.client, self.dir, self.pid)

    def close(self) -> None:
        self._finalizer()

    def mountain_urdf(self, mountain: FrameworkMountain) -> Path:
        """The mountain's URDF and OBJ, written once into the private folder."""
        path = self._mountains.get(mountain)
        if path is None:
            sub = self.dir / f"mountain{len(self._mountains)}"
            sub.mkdir()
            (sub / "gaussian_pyramid.obj").write_text(mountain.obj())
            path = sub / "gaussian_pyramid.urdf"
            path.write_text(mountain.urdf())
            self._mountains[mountain] = path
        return path

    def _world(self, ground: Ground, arena: float, mountain: FrameworkMountain,
               gravity: float) -> list[int]:
        """The world before the creature; the ids of the bodies it may touch."""
        pid = self.client
        p.resetSimulation(physicsClientId=pid)
        p.setPhysicsEngineParameter(enableFileCaching=0, physicsClientId=pid)
        p.setGravity(0, 0, -gravity, physicsClientId=pid)
        if ground == "plane":
            plane_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=pid)
            # The framework's call: createMultiBody(plane_shape, plane_shape), i.e. a base
            # mass equal to the shape's id (0) and that shape as the collision shape.
            return [int(p.createMultiBody(plane_shape, plane_shape, physicsClientId=pid))]
        thick, wall_h = 0.5, 1.0
        ids = []
        floor = p.createCollisionShape(shapeType=p.GEOM_BOX,
                                       halfExtents=[arena / 2, arena / 2, thick],
                                       physicsClientId=pid)
        ids.append(p.createMultiBody(baseMass=0, baseCollisionShapeIndex=floor,
                                     basePosition=[0, 0, -thick], physicsClientId=pid))
        wall = p.createCollisionShape(shapeType=p.GEOM_BOX,
                                      halfExtents=[arena / 2, thick / 2, wall_h / 2],
                                      physicsClientId=pid)
        for y in (arena / 2, -arena / 2):
            ids.append(p.createMultiBody(baseMass=0, baseCollisionShapeIndex=wall,
                                         basePosition=[0, y, wall_h / 2], physicsClientId=pid))
        wall = p.createCollisionShape(shapeType=p.GEOM_BOX,
                                      halfExtents=[thick / 2, arena / 2, wall_h / 2],
                                      physicsClientId=pid)
        for x in (arena / 2, -arena / 2):
            ids.append(p.createMultiBody(baseMass=0, baseCollisionShapeIndex=wall,
                                         basePosition=[x, 0, wall_h / 2], physicsClientId=pid))
        orn = p.getQuaternionFromEuler((0, 0, 0))
        ids.append(p.loadURDF(str(self.mountain_urdf(mountain)),
                              (0, 0, mountain.base_z), orn, useFixedBase=1,
                              physicsClientId=pid))
        return [int(i) for i in ids]

    def run(self, urdf: str, pulse: Sequence[bool], freq: Sequence[float], *,
            ground: Ground = "plane", start: Sequence[float] | None = None,
            steps: int = STEPS, update_every: int = UPDATE_EVERY, arena: float = 20.0,
            mountain: FrameworkMountain | None = None, gravity: float = GRAVITY,
            fps: int | None = None) -> FrameworkRun:
        """Run one creature (its framework URDF and motors) as ``run_creature`` does;
        with ``fps``, also record every link's URDF frame at ``fps`` frames a second from
        time 0 (in the framework's link order, the root first)."""
        from ..framework_motors import FrameworkMotors

        pid = self.client
        mountain = mountain or FrameworkMountain()
        ground_ids = self._world(ground, arena, mountain, gravity)
        xml_file = self.dir / "temp0.urdf"
        xml_file.write_text(urdf)
        cid = p.loadURDF(str(xml_file), physicsClientId=pid)
        pos0 = list(start or (PLANE_START if ground == "plane" else MOUNTAIN_START))
        p.resetBasePositionAndOrientation(cid, pos0, [0, 0, 0, 1], physicsClientId=pid)
        motors = FrameworkMotors(tuple(pulse), tuple(freq))
        nj = p.getNumJoints(cid, physicsClientId=pid)
        if nj != len(motors.freq):
            raise ValueError(f"the URDF has {nj} joints but {len(motors.freq)} motors")
        positions = np.empty((steps, 3))
        samples: list[int] = []
        contact: list[bool] = []
        up_z: list[float] = []
        root_speed: list[float] = []
        joint_speed: list[float] = []
        targets: list[list[float]] = []
        last_targets = [0.0] * nj
        diverged = False
        frames = None if fps is None else _Frames(cid, pid, nj, max(1, round(steps / 240 * fps)))
        if frames is not None:
            frames.take()
        for step in range(steps):
            p.stepSimulation(physicsClientId=pid)
            while frames is not None and frames.due(fps, (step + 1) / 240):  # type: ignore[arg-type]
                frames.take()
            if step % update_every == 0:
                last_targets = motors.output()
                for jid in range(nj):
                    p.setJointMotorControl2(cid, jid, controlMode=p.VELOCITY_CONTROL,
                                            targetVelocity=last_targets[jid], force=FORCE,
                                            physicsClientId=pid)
            pos, orn = p.getBasePositionAndOrientation(cid, physicsClientId=pid)
            positions[step] = pos
            if step % update_every == 0 or step == steps - 1:
                samples.append(step)
                targets.append(last_targets)
                touching = False
                for gid in ground_ids:
                    pts = p.getContactPoints(bodyA=cid, bodyB=gid, physicsClientId=pid)
                    if any(c[8] < CONTACT_DISTANCE for c in pts):
                        touching = True
                        break
                contact.append(touching)
                x, y, z, w = orn
                up_z.append(1.0 - 2.0 * (x * x + y * y))
                lin, _ = p.getBaseVelocity(cid, physicsClientId=pid)
                root_speed.append(math.sqrt(sum(v * v for v in lin)))
                if nj:
                    states = p.getJointStates(cid, range(nj), physicsClientId=pid)
                    joint_speed.append(max(abs(s[1]) for s in states))
                else:
                    joint_speed.append(0.0)
                if not all(math.isfinite(v) and abs(v) < 1e3 for v in pos):
                    diverged = True
        return FrameworkRun(positions=positions, sample_steps=np.array(samples),
                            contact=np.array(contact, bool), up_z=np.array(up_z),
                            root_speed=np.array(root_speed), joint_speed=np.array(joint_speed),
                            targets=np.array(targets, dtype=np.float64).reshape(len(samples),
                                                                                 nj),
                            diverged=diverged,
                            poses=None if frames is None else frames.poses())


class _Frames:
    """Link frames collected while a creature runs (the root's, then joint j's child)."""

    def __init__(self, cid: int, pid: int, nj: int, count: int) -> None:
        self.cid, self.pid, self.nj, self.count = cid, pid, nj, count
        self.pos: list[np.ndarray] = []
        self.quat: list[np.ndarray] = []

    def due(self, fps: int, t: float) -> bool:
        return len(self.pos) < self.count and len(self.pos) / fps <= t + 1e-12

    def take(self) -> None:
        # A framework link has no inertial origin, so its inertial frame is its URDF frame.
        pos, orn = p.getBasePositionAndOrientation(self.cid, physicsClientId=self.pid)
        ps, qs = [pos], [orn]
        if self.nj:
            for st in p.getLinkStates(self.cid, range(self.nj), computeForwardKinematics=1,
                                      physicsClientId=self.pid):
                ps.append(st[4])
                qs.append(st[5])
        self.pos.append(np.array(ps, dtype=np.float64))
        self.quat.append(np.array([(q[3], q[0], q[1], q[2]) for q in qs], dtype=np.float64))

    def poses(self) -> Poses:
        pos, quat = self.pos[: self.count], self.quat[: self.count]
        pos += [pos[-1]] * (self.count - len(pos))
        quat += [quat[-1]] * (self.count - len(quat))
        return Poses(np.array(pos), np.array(quat))


def _cleanup(client: int, folder: Path, pid: int) -> None:
    if os.getpid() != pid:  # a forked worker's copy: the folder is its parent's
        return
    try:
        if p.isConnected(physicsClientId=client):
            p.disconnect(physicsClientId=client)
    except Exception:  # at interpreter shutdown
        pass
    shutil.rmtree(folder, ignore_errors=True)


_RUNNER: FrameworkRunner | None = None


def runner() -> FrameworkRunner:
    """This process's runner (made on first use, closed at exit)."""
    global _RUNNER
    if _RUNNER is None or _RUNNER.pid != os.getpid():  # a forked worker makes its own
        _RUNNER = FrameworkRunner()
        atexit.register(_RUNNER.close)
    return _RUNNER
