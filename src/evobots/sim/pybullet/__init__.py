"""The PyBullet backend: the same body plans, terrains, controllers and trajectories in Bullet.

``get_backend("pybullet")`` (or ``physics.engine = "pybullet"``) gives a
:class:`PybulletBackend`. Each compiled :class:`PybulletWorld` owns one PyBullet physics
client in ``DIRECT`` mode (no GUI, no renderer, no visual shapes, no files: bodies are built
in memory by :mod:`evobots.sim.pybullet.build`; a closed world's client is reset and reused
by the next compile), settles the robot once and keeps that state
(``saveState``); every individual then starts from it (``restoreState``, contact caches
included, so the order individuals run in never matters) and the bodies are never rebuilt.
Individuals of a batch run one after another; a closed-loop controller batch is split into
one-row batches (``policy.take``), each stepped with its own individual.

**Servos.** PyBullet has no armature, and everything it applies as a torque
(``TORQUE_CONTROL``, joint damping) is integrated explicitly. The plan's servo,
``clip(kp·e, ±stall) − (stall / no-load)·ω``, applied as a torque every physics step, is
unstable on light links: the quadruped's shin has about 1e-4 kg·m² about its knee against
back-EMF damping of 0.25 N·m·s/rad, so damping · dt / inertia ≈ 5 at 2 ms (stable needs < 2),
and the servo chatters between ± stall torque at 16 rad/s, far past its 6 rad/s no-load
speed. So a position servo is PyBullet's ``POSITION_CONTROL`` motor, a velocity constraint
that the solver meets implicitly: with ``positionGain = kp · dt / damping`` and
``velocityGain = 1`` it commands the joint speed ``kp · e / damping`` clipped to
``maxVelocity`` = the speed limit, which is exactly the speed the plan's DC motor reaches with
no load for the same error (``clip(kp·e, ±stall) / damping``), using at most
``force`` = the stall torque. What differs from the plan's (and MuJoCo's) servo: a load
below the stall torque is held without the ``load / kp`` deflection, and the speed at
which a load above it back-drives the joint is Bullet's, not the DC motor's line.
A velocity servo is ``VELOCITY_CONTROL`` with ``targetVelocity`` = target · speed limit and
``force`` = torque limit, set every control step: the creature framework of seed 001
(``001_e0ca6cfaada6d886.txt``, 4.1–4.2: URDF creatures driven by motors in PyBullet) drives
its motors exactly so (``force=5``, speeds in rad/s: a speed limit of 1). Hinges without a
servo get PyBullet's default motor switched off (a ``VELOCITY_CONTROL`` of force 0, or of
the joint's friction loss, which is how PyBullet models joint friction).

**Readings** follow the MuJoCo backend: trajectories are sampled at the start (the settled
state) and after every control step; feet and body contacts are the robot's contacts with
the terrain bodies (closer than :data:`CONTACT_DISTANCE`), touch sensors sum the normal
force of contacts inside their sphere, range sensors cast rays (``rayTestBatch``) that pass
through their own link; link poses for replays are each link's URDF frame, as
``getLinkState`` gives it. ``physics.integrator``, ``cone`` and ``clamp_ctrl = False`` for
velocity servos have no PyBullet counterpart beyond what is said here.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ...controllers.base import Controller
from ..backend import Backend, PhysicsOptions, Trajectory, World
from ..plan import BodyPlan
from ..replay import Poses
from ..sensors import TOUCH_THRESHOLD, SensorLayout
from ..terrain import Terrain
from ..urdf import plan_to_urdf
from .build import MAX_JOINT_VELOCITY, Bodies, build, mat_to_quat, p

#: A contact closer than this (m) counts as touching. Bullet also reports points a little
#: apart (it keeps them for the next step), which MuJoCo would not call contacts.
CONTACT_DISTANCE = 1e-4
#: Positions (m) or speeds (m/s) beyond this mean the engine has diverged.
HUGE = 1e3
#: Rays that pass through their own link are cast on from just beyond the hit (m).
RAY_SKIP = 1e-4


@dataclass(frozen=True)
class _Servos:
    """The plan's actuators as PyBullet joints and motor settings, in actuator order."""

    joint: tuple[int, ...]  # index into plan.hinges
    position: tuple[bool, ...]
    mid: np.ndarray
    half: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    torque: tuple[float, ...]
    speed: tuple[float, ...]
    gain: tuple[float, ...]  # POSITION_CONTROL positionGain
    #: Actuator indices of the position servos and of the velocity servos.
    positions: tuple[int, ...] = ()
    velocities: tuple[int, ...] = ()

    @property
    def n(self) -> int:
        return len(self.joint)


@dataclass(frozen=True)
class _Sensors:
    """How to read each sensor of the plan from PyBullet, and which links are feet."""

    #: (kind, hinge index | plan link, pos, size or max range, direction), control first.
    specs: tuple[tuple[str, int, np.ndarray, float, np.ndarray], ...]
    ncontrol: int
    #: Plan link index of every PyBullet link (helpers too), the base's first.
    plan_link: np.ndarray
    #: Plan link indices of the feet, in ``plan.feet`` order, and which plan links are not
    #: feet (all of them for a plan without feet).
    feet: np.ndarray
    body: np.ndarray
    #: PyBullet links whose world frames a sample needs (touch and range sensors).
    frame_links: tuple[int, ...]


@dataclass
class _Reading:
    """One sample of a world: what a :class:`Trajectory` row holds, raw sensors included."""

    root_pos: np.ndarray
    up_z: float
    root_speed: float
    joint_speed: float
    foot: np.ndarray
    body: bool
    sensors: np.ndarray  # raw control sensor values
    cheat: bool

    def finite(self) -> bool:
        """No NaN or infinity, and nothing beyond :data:`HUGE` (a NaN fails every test)."""
        x, y, z = self.root_pos.tolist()
        return bool(max(abs(x), abs(y), abs(z), self.root_speed) < HUGE
                    and self.joint_speed <= MAX_JOINT_VELOCITY
                    and np.isfinite(self.sensors).all())


@dataclass(eq=False)
class PybulletWorld(World):
    """A plan and terrain built in their own PyBullet client, settled, the state saved."""

    plan: BodyPlan
    terrain: Terrain
    physics: PhysicsOptions
    client: int
    bodies: Bodies
    servos: _Servos
    sensing: _Sensors
    layout: SensorLayout
    state: int = -1
    start: _Reading | None = None
    #: The settle period itself blew up: every run from this start counts as unstable.
    unstable_start: bool = False
    _finalizer: Any = field(default=None, repr=False)

    @property
    def ctrl_mid(self) -> np.ndarray:
        return self.servos.mid

    @property
    def ctrl_half(self) -> np.ndarray:
        return self.servos.half

    def close(self) -> None:
        """Hand the client back (also done when the world is garbage collected): it is reset
        and kept for the next compiled world, so a closed world must not be used again."""
        if self._finalizer is not None:
            self._finalizer()


#: Clients of closed worlds, emptied by ``resetSimulation`` and waiting for the next
#: :func:`compile_world`: evolution builds a world per individual, and opening a DIRECT
#: client costs more than building the creature in it.
_IDLE: list[int] = []
#: Idle clients kept at most (each holds about 25 MB); beyond that a closed world's client
#: is disconnected. A generation of the creature presets (20 bodies) fits, so a run (or a
#: sweep's next run) that closes a generation's worlds builds the next one in their clients
#: instead of connecting anew (about 20 ms each, more than building a creature).
POOL_SIZE = 24


def _connect() -> int:
    """An empty DIRECT client: an idle one if there is one, else a new one."""
    while _IDLE:
        client = _IDLE.pop()
        if p.isConnected(physicsClientId=client):
            return client
    client = int(p.connect(p.DIRECT))
    _drop_renderer(client)
    return client


def _drop_renderer(client: int) -> None:
    """Unload the TinyRenderer plugin a DIRECT client starts with. It turns the shapes of
    every new body into render meshes (the ground plane's textured mesh alone costs more
    than a whole creature) for camera images this backend never takes; physics never reads
    it. Best effort: a PyBullet without the plugin just keeps what it has."""
    try:
        uid = int(p.loadPlugin("tinyRendererPlugin", physicsClientId=client))
        if uid >= 0:
            p.unloadPlugin(uid, physicsClientId=client)
    except Exception:
        pass


def _release(client: int) -> None:
    """A world's client back to the pool, emptied (or disconnected when the pool is full).
    ``resetSimulation`` rebuilds Bullet's dynamics world from scratch (bodies, shapes,
    saved states and body ids all go), and :func:`compile_world` sets every engine
    parameter it relies on again, so a pooled client steps exactly as a new one does."""
    try:
        if not p.isConnected(physicsClientId=client):
            return
        if len(_IDLE) < POOL_SIZE:
            p.resetSimulation(physicsClientId=client)
            _IDLE.append(client)
        else:
            p.disconnect(physicsClientId=client)
    except Exception:  # at interpreter shutdown: nothing left to release
        pass


def compile_world(plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions) -> PybulletWorld:
    """Build ``plan`` on ``terrain`` in an empty DIRECT client of its own (a pooled one
    when a closed world left one), settle it and save the state."""
    physics.substeps  # noqa: B018 - a control period that is no whole number of steps raises
    client = _connect()
    try:
        p.setPhysicsEngineParameter(fixedTimeStep=physics.timestep,
                                    numSolverIterations=physics.iterations, numSubSteps=0,
                                    deterministicOverlappingPairs=1, physicsClientId=client)
        p.setGravity(0.0, 0.0, -physics.gravity, physicsClientId=client)
        bodies = build(client, plan, terrain, physics)
        world = PybulletWorld(plan, terrain, physics, client, bodies, _servos(plan, physics),
                              _sensing(plan, bodies), SensorLayout.from_plan(plan))
    except BaseException:
        _release(client)
        raise
    world._finalizer = weakref.finalize(world, _release, client)
    _settle(world)
    return world


def _servos(plan: BodyPlan, physics: PhysicsOptions) -> _Servos:
    hinges = [j.name for j in plan.hinges]
    joints = [plan.joint(a.joint) for a in plan.actuators]
    return _Servos(
        joint=tuple(hinges.index(a.joint) for a in plan.actuators),
        position=tuple(a.mode == "position" for a in plan.actuators),
        mid=np.array([j.mid for j in joints]),
        half=np.array([j.half_range for j in joints]),
        lower=np.array([j.lower for j in joints]),
        upper=np.array([j.upper for j in joints]),
        torque=tuple(a.torque_limit for a in plan.actuators),
        speed=tuple(a.speed_limit for a in plan.actuators),
        # The DC motor's no-load speed for an error e is kp·e / damping: the motor's
        # velocity target is positionGain · e / dt (see the module docstring).
        gain=tuple(a.kp * physics.timestep / a.back_emf_damping for a in plan.actuators),
        positions=tuple(i for i, a in enumerate(plan.actuators) if a.mode == "position"),
        velocities=tuple(i for i, a in enumerate(plan.actuators) if a.mode != "position"),
    )


def _sensing(plan: BodyPlan, bodies: Bodies) -> _Sensors:
    names = [lk.name for lk in plan.links]
    hinges = [j.name for j in plan.hinges]
    specs: list[tuple[str, int, np.ndarray, float, np.ndarray]] = []
    frames: set[int] = set()
    for s in plan.control_sensors() + plan.cheat_sensors():
        if s.kind == "joint_angle":  # (-1: a fixed joint, whose angle is always 0)
            target = hinges.index(s.target) if s.target in hinges else -1
            specs.append((s.kind, target, np.zeros(3), 0.0, np.zeros(3)))
            continue
        k = names.index(s.target)
        frames.add(bodies.link_index[k])
        d = np.asarray(s.direction, dtype=np.float64)
        specs.append((s.kind, k, np.asarray(s.pos, dtype=np.float64),
                      s.size if s.kind == "touch" else s.max_range, d / np.linalg.norm(d)))
    feet = np.array([names.index(f) for f in plan.feet], dtype=np.int64)
    body = np.array([k for k in range(len(names)) if names[k] not in plan.feet],
                    dtype=np.int64)
    return _Sensors(tuple(specs), len(plan.control_sensors()),
                    np.array([0, *bodies.plan_link_of], dtype=np.int64), feet, body,
                    tuple(sorted(frames)))


# --------------------------------------------------------------------------- stepping
def _apply(world: PybulletWorld, targets: np.ndarray) -> None:
    """Set every servo's motor for targets in [-1, 1] (actuator order)."""
    sv, c, robot = world.servos, world.client, world.bodies.robot
    u = np.asarray(targets, dtype=np.float64)[: sv.n]
    if world.physics.clamp_ctrl:
        u = np.minimum(np.maximum(u, -1.0), 1.0)  # np.clip's values, at a fraction of its cost
    hinge_index = world.bodies.hinge_index
    ut = u.tolist()
    if sv.velocities:
        # One command for all velocity motors: the same target, gain (1) and force per joint
        # as one setJointMotorControl2 each, so the same motors when the step runs.
        p.setJointMotorControlArray(
            robot, [hinge_index[sv.joint[i]] for i in sv.velocities], p.VELOCITY_CONTROL,
            targetVelocities=[ut[i] * sv.speed[i] for i in sv.velocities],
            forces=[sv.torque[i] for i in sv.velocities], physicsClientId=c)
    if not sv.positions:
        return
    angles = sv.mid + u * sv.half
    if world.physics.clamp_ctrl:  # as MuJoCo's control range: never beyond the joint's
        angles = np.clip(angles, sv.lower, sv.upper)
    at = angles.tolist()
    for i in sv.positions:
        # setJointMotorControlArray has no maxVelocity: a position motor is set one by one.
        p.setJointMotorControl2(robot, hinge_index[sv.joint[i]], p.POSITION_CONTROL,
                                targetPosition=at[i], targetVelocity=0.0, force=sv.torque[i],
                                maxVelocity=sv.speed[i], positionGain=sv.gain[i],
                                velocityGain=1.0, physicsClientId=c)


def _free_unactuated(world: PybulletWorld) -> None:
    """Switch off PyBullet's default motor on hinges without a servo (a joint's friction
    loss becomes a zero-speed motor of that force: PyBullet's joint friction)."""
    actuated = {a.joint for a in world.plan.actuators}
    for j, idx in zip(world.plan.hinges, world.bodies.hinge_index, strict=True):
        if j.name not in actuated:
            p.setJointMotorControl2(world.bodies.robot, idx, p.VELOCITY_CONTROL,
                                    targetVelocity=0.0, force=j.frictionloss,
                                    physicsClientId=world.client)


def _step(world: PybulletWorld, n: int) -> None:
    c = world.client
    for _ in range(n):
        p.stepSimulation(physicsClientId=c)


def _settle(world: PybulletWorld) -> None:
    """Hold position servos at mid-range and velocity servos still while the robot comes to
    rest; save the state and its first reading."""
    _free_unactuated(world)
    _apply(world, np.zeros(world.servos.n))
    _step(world, round(world.physics.settle / world.physics.timestep))
    world.start = _read(world)
    world.unstable_start = not world.start.finite()
    world.state = int(p.saveState(physicsClientId=world.client))


# --------------------------------------------------------------------------- readings
def _root_frame(world: PybulletWorld) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The root link frame's world position and rotation, and its origin's velocity.
    (PyBullet's base pose and velocity are those of the base's inertial frame.)"""
    c, b = world.client, world.bodies
    pc, qc = p.getBasePositionAndOrientation(b.robot, physicsClientId=c)
    v, w = p.getBaseVelocity(b.robot, physicsClientId=c)
    rot = np.array(p.getMatrixFromQuaternion(qc)).reshape(3, 3) @ b.base_rot.T
    ax, ay, az = (-(rot @ b.base_com)).tolist()  # from the inertial frame to the link's
    origin = np.array([pc[0] + ax, pc[1] + ay, pc[2] + az])
    # Few-element vectors in plain floats: numpy's per-call cost would dominate here.
    vel = np.array([v[0] + w[1] * az - w[2] * ay, v[1] + w[2] * ax - w[0] * az,
                    v[2] + w[0] * ay - w[1] * ax])
    return origin, rot, vel


def _link_frames(world: PybulletWorld, links: tuple[int, ...] | list[int],
                 root: tuple[np.ndarray, np.ndarray]
                 ) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """World (position, rotation) of PyBullet links' URDF frames (-1: the root's)."""
    out = {-1: root}
    rest = [i for i in links if i >= 0]
    if rest:
        states = p.getLinkStates(world.bodies.robot, rest, computeForwardKinematics=1,
                                 physicsClientId=world.client)
        pos = np.array([st[4] for st in states])
        rot = np.array([p.getMatrixFromQuaternion(st[5]) for st in states]).reshape(-1, 3, 3)
        for k, i in enumerate(rest):
            out[i] = (pos[k], rot[k])
    return out


def _read(world: PybulletWorld) -> _Reading:
    c, robot, sn = world.client, world.bodies.robot, world.sensing
    origin, rot, vel = _root_frame(world)
    hinges = world.bodies.hinge_index
    js = p.getJointStates(robot, hinges, physicsClientId=c) if hinges else []
    contacts = p.getContactPoints(bodyA=robot, physicsClientId=c)
    terrain, plan_link = world.bodies.terrain, sn.plan_link
    touching = np.zeros(len(world.plan.links), dtype=bool)
    # A contact: (flag, A = robot, B, link A, link B, on A, on B, normal, distance, ...).
    touching[[plan_link[cp[3] + 1] for cp in contacts
              if cp[2] in terrain and cp[8] < CONTACT_DISTANCE]] = True
    frames = _link_frames(world, sn.frame_links, (origin, rot)) if sn.frame_links else {}
    values = [0.0] * len(sn.specs)
    rays: list[tuple[int, np.ndarray, np.ndarray, float]] = []
    at_ray: list[int] = []
    for i, (kind, target, pos, size, direction) in enumerate(sn.specs):
        if kind == "joint_angle":
            values[i] = js[target][0] if target >= 0 else 0.0
            continue
        o, r = frames[world.bodies.link_index[target]]
        at = o + r @ pos
        if kind == "touch":
            values[i] = _touch(world, contacts, target, at.tolist(), size)
        else:
            rays.append((target, at, r @ direction, size))
            at_ray.append(i)
    if rays:
        for i, d in zip(at_ray, _cast(world, rays).tolist(), strict=True):
            values[i] = d
    n = sn.ncontrol
    return _Reading(
        root_pos=origin, up_z=float(rot[2, 2]), root_speed=math.hypot(*vel.tolist()),
        joint_speed=max([abs(s[1]) for s in js], default=0.0),
        foot=touching[sn.feet], body=bool(touching[sn.body].any()) if len(sn.body) else False,
        sensors=np.array(values[:n]), cheat=any(v > TOUCH_THRESHOLD for v in values[n:]))


def _touch(world: PybulletWorld, contacts: Any, link: int, at: list[float],
           radius: float) -> float:
    """Summed normal force (N) of plan link ``link``'s contacts inside the sphere at ``at``
    (with the terrain or, with self-collision, with the robot's other links)."""
    plan_link, robot = world.sensing.plan_link, world.bodies.robot
    total = 0.0
    r2 = radius * radius
    x, y, z = at
    for cp in contacts:
        if plan_link[cp[3] + 1] == link:
            q = cp[5]
        elif cp[2] == robot and plan_link[cp[4] + 1] == link:
            q = cp[6]
        else:
            continue
        if (q[0] - x) ** 2 + (q[1] - y) ** 2 + (q[2] - z) ** 2 <= r2:
            total += cp[9]
    return total


def _cast(world: PybulletWorld, rays: list[tuple[int, np.ndarray, np.ndarray, float]]
          ) -> np.ndarray:
    """Distances (m, -1 for no hit) of rays (plan link, origin, direction, range) that
    ignore their own link, as MuJoCo's rangefinder does: a ray that hits it is cast on from
    just beyond the hit."""
    plan_link, robot = world.sensing.plan_link, world.bodies.robot
    out = np.full(len(rays), -1.0)
    todo = list(range(len(rays)))
    travelled = [0.0] * len(rays)
    for _ in range(8):  # a ray leaves its own link after a hit or two
        if not todo:
            break
        froms = [(rays[k][1] + rays[k][2] * travelled[k]).tolist() for k in todo]
        tos = [(rays[k][1] + rays[k][2] * rays[k][3]).tolist() for k in todo]
        hits = p.rayTestBatch(froms, tos, physicsClientId=world.client)
        again = []
        for k, hit in zip(todo, hits, strict=True):
            if hit[0] < 0:
                continue
            dist = travelled[k] + hit[2] * (rays[k][3] - travelled[k])
            if hit[0] == robot and plan_link[hit[1] + 1] == rays[k][0]:
                travelled[k] = dist + RAY_SKIP
                if travelled[k] < rays[k][3]:
                    again.append(k)
            else:
                out[k] = dist
        todo = again
    return out


# --------------------------------------------------------------------------- runs
class _Run:
    """One individual's samples, filled as it is simulated."""

    def __init__(self, world: PybulletWorld, nctrl: int) -> None:
        t = nctrl + 1
        sn = world.sensing
        self.world = world
        self.root_pos = np.empty((t, 3))
        self.up_z = np.empty(t)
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

    def put(self, s: int, r: _Reading) -> None:
        self.root_pos[s], self.up_z[s] = r.root_pos, r.up_z
        self.root_speed[s], self.joint_speed[s] = r.root_speed, r.joint_speed
        self.foot[s], self.body[s], self.cheat[s] = r.foot, r.body, r.cheat
        self.raw[s] = r.sensors

    def hold(self, s: int) -> None:
        """After a divergence: samples from ``s`` on repeat the last good one."""
        for a in (self.root_pos, self.up_z, self.root_speed, self.joint_speed, self.foot,
                  self.body, self.cheat, self.raw):
            a[s:] = a[s - 1]

    def trajectory(self) -> Trajectory:
        w = self.world
        dt = w.physics.substeps * w.physics.timestep
        return Trajectory(
            time=np.arange(len(self.up_z)) * dt, root_pos=self.root_pos, up_z=self.up_z,
            foot_contact=self.foot, body_contact=self.body, cheat=self.cheat,
            targets=self.targets, joint_speed=self.joint_speed, root_speed=self.root_speed,
            sensors=w.layout.process(self.raw), diverged=self.diverged)


@dataclass
class _Frames:
    """Link poses collected at ``fps`` while an individual is simulated."""

    fps: int
    count: int
    pos: list[np.ndarray] = field(default_factory=list)
    quat: list[np.ndarray] = field(default_factory=list)

    def take(self, world: PybulletWorld) -> None:
        origin, rot, _ = _root_frame(world)
        links = world.bodies.link_index
        fr = _link_frames(world, links, (origin, rot))
        self.pos.append(np.array([fr[i][0] for i in links]))
        self.quat.append(np.array([mat_to_quat(fr[i][1]) for i in links]))

    def poses(self) -> Poses:
        """The frames; a run shorter than its frames (it diverged, or lasted less than a
        control step) holds its last pose."""
        pos, quat = self.pos[: self.count], self.quat[: self.count]
        pos += [pos[-1]] * (self.count - len(pos))
        quat += [quat[-1]] * (self.count - len(quat))
        return Poses(np.array(pos), np.array(quat))


def _simulate_one(world: PybulletWorld, nctrl: int, targets: np.ndarray | None,
                  policy: Controller | None, frames: _Frames | None = None) -> _Run:
    """Run one individual from the settled state: open loop (``targets (nctrl, >= nu)``,
    the first nu columns used) or closed loop (a one-row ``policy``), collecting ``frames``
    on the way (the same physics either way)."""
    phys = world.physics
    k, dt = phys.substeps, phys.timestep
    run = _Run(world, nctrl)
    p.restoreState(world.state, physicsClientId=world.client)
    nu = world.servos.n
    if frames is not None:
        frames.take(world)
    step = 0
    for c in range(nctrl):
        if targets is not None:
            u = targets[c, :nu]
        else:
            assert policy is not None
            inputs = world.layout.process(run.raw[c])[None]
            u = np.asarray(policy(c * k * dt, inputs), dtype=np.float64)[0, :nu]
        run.targets[c] = u
        _apply(world, u)
        if frames is None:
            _step(world, k)
        else:
            for s in range(step + 1, step + k + 1):
                p.stepSimulation(physicsClientId=world.client)
                while (len(frames.pos) < frames.count
                       and len(frames.pos) / frames.fps <= s * dt + 1e-12):
                    frames.take(world)
        step += k
        r = _read(world)
        if not r.finite():
            run.diverged = True
            run.targets[c + 1:] = u
            run.hold(c + 1)
            break
        run.put(c + 1, r)
    return run


def _pybullet(world: World) -> PybulletWorld:
    if not isinstance(world, PybulletWorld):
        raise TypeError(f"the PyBullet backend cannot simulate a {type(world).__name__}")
    return world


class PybulletBackend(Backend):
    """Simulates plans in PyBullet; ``get_backend("pybullet")``."""

    name = "pybullet"
    formats: ClassVar[tuple[str, ...]] = ("urdf",)

    def __init__(self, threads: int | None = None) -> None:
        # Individuals run one after another in their world's client: ``threads`` is
        # accepted for the common interface and unused.
        self.threads = threads

    def compile(self, plan: BodyPlan, terrain: Terrain,
                physics: PhysicsOptions) -> PybulletWorld:
        return compile_world(plan, terrain, physics)

    def export(self, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
               fmt: str) -> str:
        """The robot as URDF text (a URDF holds no terrain or physics settings)."""
        if fmt not in self.formats:
            raise ValueError(f"format {fmt!r}: the PyBullet backend writes "
                             f"{', '.join(self.formats)}")
        return plan_to_urdf(plan)

    def simulate(self, worlds: World | list[World], policy: Controller,
                 seconds: float) -> list[Trajectory]:
        n = policy.n
        ws = [_pybullet(w) for w in (worlds if isinstance(worlds, list) else [worlds] * n)]
        if len(ws) != n:
            raise ValueError(f"{len(ws)} worlds for {n} individuals")
        if not ws:
            return []
        phys = ws[0].physics
        nctrl = phys.control_steps(seconds)
        policy.reset()
        targets = (None if policy.reads_sensors
                   else policy.open_loop(np.arange(nctrl) * phys.substeps * phys.timestep))
        out = []
        for i, w in enumerate(ws):
            if targets is not None:
                run = _simulate_one(w, nctrl, np.asarray(targets[i], dtype=np.float64), None)
            else:
                run = _simulate_one(w, nctrl, None, policy.take(np.array([i])))
            out.append(run.trajectory())
        return out

    def record(self, world: World, policy: Controller, seconds: float,
               fps: int) -> tuple[Poses, Trajectory]:
        if policy.n != 1:
            raise ValueError("record replays one individual")
        w = _pybullet(world)
        nctrl = w.physics.control_steps(seconds)
        policy.reset()
        seq = (None if policy.reads_sensors
               else policy.open_loop(np.arange(nctrl) * w.physics.substeps * w.physics.timestep))
        # Frames at 0, 1/fps, ... up to but excluding ``seconds``.
        frames = _Frames(fps, max(1, round(seconds * fps)))
        run = _simulate_one(w, nctrl, None if seq is None else np.asarray(seq[0]),
                            policy if seq is None else None, frames)
        return frames.poses(), run.trajectory()

    def close(self) -> None:
        """Nothing to release here: each world's client is handed back when the world is
        garbage collected (or by :meth:`PybulletWorld.close`), so worlds compiled by this
        backend stay usable after it is closed, as MuJoCo worlds do."""


__all__ = ["PybulletBackend", "PybulletWorld", "compile_world"]
