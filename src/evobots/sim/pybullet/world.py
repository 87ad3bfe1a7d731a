"""A compiled PyBullet world as data: its client and bodies, servo settings and sensor specs.

:func:`~evobots.sim.pybullet.compile_world` builds one; :mod:`~evobots.sim.pybullet.motors`
drives its servos, :mod:`~evobots.sim.pybullet.readings` samples it and
:mod:`~evobots.sim.pybullet.runs` runs individuals on it from its saved state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..backend import PhysicsOptions, World
from ..plan import JOINT_SENSORS, BodyPlan
from ..sensors import SensorLayout
from ..terrain import Terrain
from .build import MAX_JOINT_VELOCITY, Bodies

#: Positions (m) or speeds (m/s) beyond this mean the engine has diverged.
HUGE = 1e3


@dataclass(frozen=True)
class Servos:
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
    #: Actuator indices of the locked servos (stuck at target 0, see Actuator.locked).
    locked: tuple[int, ...] = ()
    #: Actuator indices of the position servos and of the velocity servos.
    positions: tuple[int, ...] = ()
    velocities: tuple[int, ...] = ()

    @property
    def n(self) -> int:
        return len(self.joint)


@dataclass(frozen=True)
class Sensing:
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
class Reading:
    """One sample of a world: what a :class:`Trajectory` row holds, raw sensors included."""

    root_pos: np.ndarray
    up_z: float
    root_speed: float
    joint_speed: float
    foot: np.ndarray
    body: bool
    sensors: np.ndarray  # raw control sensor values
    cheat: bool
    #: The root's yaw (rad, about +z), wrapped to [-pi, pi].
    yaw: float = 0.0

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
    servos: Servos
    sensing: Sensing
    layout: SensorLayout
    state: int = -1
    start: Reading | None = None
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


def plan_servos(plan: BodyPlan, physics: PhysicsOptions) -> Servos:
    """The motor settings of the plan's actuators (see :mod:`~evobots.sim.pybullet.motors`
    for what they mean)."""
    hinges = [j.name for j in plan.hinges]
    joints = [plan.joint(a.joint) for a in plan.actuators]
    return Servos(
        joint=tuple(hinges.index(a.joint) for a in plan.actuators),
        position=tuple(a.mode == "position" for a in plan.actuators),
        mid=np.array([j.mid for j in joints]),
        # A locked servo is stuck at target 0 (see Actuator.locked).
        half=np.array([0.0 if a.locked else j.half_range
                       for a, j in zip(plan.actuators, joints, strict=True)]),
        lower=np.array([j.lower for j in joints]),
        upper=np.array([j.upper for j in joints]),
        torque=tuple(a.torque_limit for a in plan.actuators),
        speed=tuple(a.speed_limit for a in plan.actuators),
        # The DC motor's no-load speed for an error e is kp·e / damping: the motor's
        # velocity target is positionGain · e / dt (see sim/pybullet/motors.py's docstring).
        gain=tuple(a.kp * physics.timestep / a.back_emf_damping for a in plan.actuators),
        positions=tuple(i for i, a in enumerate(plan.actuators) if a.mode == "position"),
        velocities=tuple(i for i, a in enumerate(plan.actuators) if a.mode != "position"),
        locked=tuple(i for i, a in enumerate(plan.actuators) if a.locked),
    )


def plan_sensing(plan: BodyPlan, bodies: Bodies) -> Sensing:
    """Where each of the plan's sensors is read on the built bodies, and which links are
    feet."""
    names = [lk.name for lk in plan.links]
    hinges = [j.name for j in plan.hinges]
    specs: list[tuple[str, int, np.ndarray, float, np.ndarray]] = []
    frames: set[int] = set()
    for s in plan.control_sensors() + plan.cheat_sensors():
        if s.kind in JOINT_SENSORS:  # (-1: a fixed joint, whose angle is always 0)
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
    return Sensing(tuple(specs), len(plan.control_sensors()),
                   np.array([0, *bodies.plan_link_of], dtype=np.int64), feet, body,
                   tuple(sorted(frames)))
