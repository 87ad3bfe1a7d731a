"""Engine-neutral body plans: the robot as plain data that any physics backend compiles.

A :class:`BodyPlan` is a tree of :class:`Link` s. Each link has a frame relative to its
parent, the :class:`Joint` that connects it (a hinge; the root link floats free), a mass and
primitive :class:`Geom` s (box, capsule, cylinder, sphere). The inertia of a link is computed
here from its geoms (uniform density over their volumes), or, where a plan must reproduce
another engine's numbers, given explicitly (``Link.inertia``), so every backend
(MJCF now, URDF later, which needs explicit inertia) sees the same numbers. Position servos
(:class:`Actuator`: gain, torque limit, speed limit) drive joints; :class:`Sensor` s say what
the robot can feel (joint angles, touch zones, distance rays) and whether the controller may
read them (``role="control"``) or only the fitness (``role="cheat"``, the thesis's anti-cheat
sensor). Plans serialise to and from JSON with :meth:`BodyPlan.to_json` and
:meth:`BodyPlan.from_json`, so an evolved body can be stored, diffed and rebuilt exactly.

Conventions: lengths in metres, masses in kg, angles in radians, quaternions ``(w, x, y, z)``.
A capsule or cylinder lies along its local z axis; ``size`` is ``(radius, half_length)`` (the
half length of the straight part), a box's ``size`` is its half extents, a sphere's its radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from .jsonable import JsonDataclass

GeomKind = Literal["box", "capsule", "cylinder", "sphere"]
SensorKind = Literal["joint_angle", "joint_speed", "touch", "range", "tilt"]
SensorRole = Literal["control", "cheat"]
#: The sensor kinds whose target is a joint (the others' is a link).
JOINT_SENSORS = ("joint_angle", "joint_speed")
#: rad/s that a ``joint_speed`` sensor reads as 1 on a joint without a servo.
DEFAULT_SPEED_SCALE = 10.0
JointKind = Literal["hinge", "fixed"]
ServoMode = Literal["position", "velocity"]

IDENTITY: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


# --------------------------------------------------------------------------- rotations
def quat_to_mat(q: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def axis_angle_quat(axis: tuple[float, float, float], angle: float
                    ) -> tuple[float, float, float, float]:
    """The quaternion rotating by ``angle`` about ``axis``."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), float(a[0] * s), float(a[1] * s), float(a[2] * s))


def z_to(direction: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """The quaternion turning the local z axis onto ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c > 1 - 1e-12:
        return IDENTITY
    if c < -1 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)
    axis = np.cross(z, d)
    return axis_angle_quat((float(axis[0]), float(axis[1]), float(axis[2])), math.acos(c))


# --------------------------------------------------------------------------- parts
@dataclass(frozen=True)
class Geom:
    """A primitive shape fixed to a link, in the link's frame.

    ``friction`` is the sliding friction coefficient against the terrain. When
    ``friction_along`` is set, friction is anisotropic: ``friction_along`` applies to sliding
    along the geom's long (local z) axis and ``friction`` across it (capsules and cylinders).
    """

    kind: GeomKind
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = IDENTITY
    rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    friction: float = 0.5
    friction_along: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        need = {"box": 3, "capsule": 2, "cylinder": 2, "sphere": 1}[self.kind]
        if len(self.size) != need or any(s <= 0 for s in self.size):
            raise ValueError(f"geom {self.name or self.kind}: {self.kind} needs {need} "
                             f"positive sizes, got {self.size}")
        if self.friction < 0 or (self.friction_along is not None and self.friction_along < 0):
            raise ValueError(f"geom {self.name or self.kind}: friction must be >= 0")

    @property
    def volume(self) -> float:
        s = self.size
        if self.kind == "box":
            return 8.0 * s[0] * s[1] * s[2]
        if self.kind == "sphere":
            return 4.0 / 3.0 * math.pi * s[0] ** 3
        if self.kind == "cylinder":
            return math.pi * s[0] ** 2 * 2.0 * s[1]
        r, h = s
        return math.pi * r * r * 2.0 * h + 4.0 / 3.0 * math.pi * r ** 3

    def inertia(self, mass: float) -> np.ndarray:
        """3×3 inertia tensor of a uniform solid of ``mass`` about its centre, local axes."""
        s = self.size
        if self.kind == "box":
            a, b, c = (2 * x for x in s)
            d = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12.0
        elif self.kind == "sphere":
            d = np.full(3, 0.4 * mass * s[0] ** 2)
        elif self.kind == "cylinder":
            r, h = s
            t = mass * (3 * r * r + 4 * h * h) / 12.0
            d = np.array([t, t, 0.5 * mass * r * r])
        else:
            # Capsule: a cylinder plus two hemispheres, each hemisphere shifted by the
            # parallel-axis theorem from its own centre of mass (3r/8 from its flat face).
            r, h = s
            vc, vs = math.pi * r * r * 2 * h, 4.0 / 3.0 * math.pi * r ** 3
            mc, ms = mass * vc / (vc + vs), mass * vs / (vc + vs)
            axial = 0.5 * mc * r * r + 0.4 * ms * r * r
            t = mc * (3 * r * r + 4 * h * h) / 12.0 + ms * (0.4 * r * r + h * h + 0.75 * h * r)
            d = np.array([t, t, axial])
        return np.diag(d)

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest sphere about the geom's centre that contains it."""
        s = self.size
        if self.kind == "box":
            return math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2)
        if self.kind == "sphere":
            return s[0]
        if self.kind == "capsule":
            return s[0] + s[1]
        return math.hypot(s[0], s[1])

    def lowest_point(self, rot: np.ndarray, origin: np.ndarray) -> float:
        """Lowest world z of this geom for a link at (``rot``, ``origin``)."""
        r = rot @ quat_to_mat(self.quat)
        c = origin + rot @ np.asarray(self.pos)
        if self.kind == "sphere":
            return float(c[2] - self.size[0])
        if self.kind == "box":
            return float(c[2] - np.abs(r[2, :]) @ np.asarray(self.size))
        rad, h = self.size
        axial = abs(r[2, 2]) * h
        if self.kind == "capsule":
            return float(c[2] - axial - rad)
        return float(c[2] - axial - rad * math.sqrt(max(0.0, 1 - r[2, 2] ** 2)))


@dataclass(frozen=True)
class Joint:
    """A hinge about ``axis`` (in the child link's frame, through its origin), or a weld.

    ``kind="fixed"`` welds the child to its parent (no degree of freedom; URDF's ``fixed``,
    seed 001's joint-type gene). ``limited=False`` leaves a hinge free to turn all the way
    round: ``lower``/``upper`` then only scale controller targets, the engine enforces no
    limit (the creature framework's revolute joints, whose swapped limits PyBullet ignores).
    """

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    damping: float = 0.0
    armature: float = 0.0
    frictionloss: float = 0.0
    kind: JointKind = "hinge"
    limited: bool = True

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(f"joint {self.name}: lower {self.lower} must be < upper {self.upper}")
        if not any(self.axis) or not all(math.isfinite(a) for a in self.axis):
            raise ValueError(f"joint {self.name}: axis {self.axis} must be finite and non-zero")

    @property
    def mid(self) -> float:
        return 0.5 * (self.lower + self.upper)

    @property
    def half_range(self) -> float:
        return 0.5 * (self.upper - self.lower)


@dataclass(frozen=True)
class Link:
    """A rigid part. ``pos``/``quat`` place its frame in its parent's; the root floats free.

    ``inertia``: an explicit diagonal inertia (kg·m², about the centre of mass, along the
    link frame's axes) instead of the one computed from the geoms (``None``, the default).
    ``velocity_damping``: Bullet's multibody link damping k (PyBullet's default 0.04; 0, the
    default, is none): every step the link feels ``-m k (1 + |v|) v`` at its centre of mass
    and ``-I k (1 + |ω|) ω`` (its own velocities, in its frame), as ``btMultiBody`` applies
    its linear and angular damping (seed 001's framework keeps PyBullet's default).
    """

    name: str
    mass: float
    geoms: tuple[Geom, ...]
    parent: str | None = None
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = IDENTITY
    joint: Joint | None = None
    inertia: tuple[float, float, float] | None = None
    velocity_damping: float = 0.0

    def __post_init__(self) -> None:
        if self.mass <= 0:
            raise ValueError(f"link {self.name}: mass must be > 0")
        if not self.geoms:
            raise ValueError(f"link {self.name}: needs at least one geom")
        if self.inertia is not None and (
                len(self.inertia) != 3
                or not all(math.isfinite(i) and i > 0 for i in self.inertia)):
            raise ValueError(f"link {self.name}: inertia must be three positive moments, "
                             f"got {self.inertia}")
        if not self.velocity_damping >= 0 or not math.isfinite(self.velocity_damping):
            raise ValueError(f"link {self.name}: velocity_damping must be >= 0")

    def mass_properties(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre of mass, 3×3 inertia about it) in the link frame.

        The link's mass is spread over its geoms in proportion to their volumes (a uniform
        density); each geom's tensor is rotated into the link frame and moved to the common
        centre of mass with the parallel-axis theorem. An explicit ``inertia`` replaces that
        tensor (the centre of mass is still the geoms').
        """
        vols = np.array([g.volume for g in self.geoms])
        masses = self.mass * vols / vols.sum()
        centres = np.array([g.pos for g in self.geoms], dtype=np.float64)
        com = (masses[:, None] * centres).sum(axis=0) / self.mass
        if self.inertia is not None:
            return com, np.diag(np.asarray(self.inertia, dtype=np.float64))
        total = np.zeros((3, 3))
        for g, m, c in zip(self.geoms, masses, centres, strict=True):
            r = quat_to_mat(g.quat)
            d = c - com
            total += r @ g.inertia(float(m)) @ r.T + m * (d @ d * np.eye(3) - np.outer(d, d))
        return com, total


@dataclass(frozen=True)
class Actuator:
    """A servo on ``joint``.

    - ``mode="position"``: torque = clip(kp · (target − angle), ±torque_limit), slowed by
      back-EMF so that it turns at most ``speed_limit`` rad/s with no load; a controller
      target in [-1, 1] is a fraction of the joint's range.
    - ``mode="velocity"``: a velocity motor (PyBullet's ``VELOCITY_CONTROL``, seed 001's
      motors): torque = clip(kp · (target speed − speed), ±torque_limit), the target speed
      being the controller's target in [-1, 1] times ``speed_limit`` rad/s.

    ``locked``: the servo is stuck at target 0 (mid-range; a velocity servo holds still)
    whatever the controller asks, a broken motor (:mod:`evobots.sim.damage`).
    """

    name: str
    joint: str
    kp: float
    torque_limit: float
    speed_limit: float
    mode: ServoMode = "position"
    locked: bool = False

    def __post_init__(self) -> None:
        if self.kp <= 0 or self.torque_limit <= 0 or self.speed_limit <= 0:
            raise ValueError(f"actuator {self.name}: kp, torque and speed limits must be > 0")

    @property
    def back_emf_damping(self) -> float:
        """N·m·s/rad: a DC motor's torque falls linearly from stall to 0 at no-load speed."""
        return self.torque_limit / self.speed_limit


@dataclass(frozen=True)
class Sensor:
    """What the robot feels.

    - ``joint_angle``: ``target`` is a joint; reads the angle scaled to [-1, 1] over its range.
    - ``joint_speed``: ``target`` is a joint; reads its angular speed as a fraction of its
      servo's speed limit (of :data:`DEFAULT_SPEED_SCALE` rad/s without one), clipped to
      [-1, 1].
    - ``touch``: ``target`` is a link; reads 1 while any contact of that link lies inside the
      sphere of radius ``size`` at ``pos`` (link frame), else 0.
    - ``range``: a ray from ``pos`` along ``direction`` (link frame) ignoring its own link;
      reads distance / ``max_range`` clipped to [0, 1] (1 = nothing within range).
    - ``tilt``: ``target`` is a link; reads the world-vertical component of its link-frame
      axis ``direction`` (-1 to 1): the link's ``x`` axis gives its pitch, ``y`` its roll,
      as an inclinometer (or an IMU's gravity vector) would.

    ``role="cheat"`` sensors are never shown to the controller; only the fitness reads them.
    """

    name: str
    kind: SensorKind
    target: str
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: float = 0.01
    direction: tuple[float, float, float] = (1.0, 0.0, 0.0)
    max_range: float = 5.0
    role: SensorRole = "control"


@dataclass(frozen=True)
class BodyPlan(JsonDataclass):
    """A whole robot: links (root first, parents before children), servos and sensors."""

    name: str
    links: tuple[Link, ...]
    actuators: tuple[Actuator, ...] = ()
    sensors: tuple[Sensor, ...] = ()
    #: Feet: links whose contact with the ground counts as standing (for labels).
    feet: tuple[str, ...] = ()
    #: Free-form notes carried with the plan (origin, parameters it was built from).
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [lk.name for lk in self.links]
        if len(set(names)) != len(names):
            raise ValueError(f"body plan {self.name}: duplicate link names")
        if not self.links or self.links[0].parent is not None:
            raise ValueError(f"body plan {self.name}: the first link must be the root")
        seen: set[str] = set()
        for lk in self.links:
            if lk.parent is not None and lk.parent not in seen:
                raise ValueError(f"link {lk.name}: parent {lk.parent!r} must come before it")
            if lk.parent is not None and lk.joint is None:
                raise ValueError(f"link {lk.name}: a child link needs a joint")
            seen.add(lk.name)
        joints = {j.name for j in self.joints}
        hinges = {j.name for j in self.joints if j.kind == "hinge"}
        for a in self.actuators:
            if a.joint not in joints:
                raise ValueError(f"actuator {a.name}: no joint {a.joint!r}")
            if a.joint not in hinges:
                raise ValueError(f"actuator {a.name}: joint {a.joint!r} is fixed")
        for s in self.sensors:
            on_joint = s.kind in JOINT_SENSORS
            pool = joints if on_joint else seen
            if s.target not in pool:
                what = "joint" if on_joint else "link"
                raise ValueError(f"sensor {s.name}: no {what} {s.target!r}")
        for f in self.feet:
            if f not in seen:
                raise ValueError(f"foot {f!r} is not a link")

    # ------------------------------------------------------------------ queries
    @property
    def root(self) -> Link:
        return self.links[0]

    @property
    def joints(self) -> list[Joint]:
        """Every joint, fixed ones included."""
        return [lk.joint for lk in self.links if lk.joint is not None]

    @property
    def hinges(self) -> list[Joint]:
        """The joints that move (degrees of freedom), in link order."""
        return [j for j in self.joints if j.kind == "hinge"]

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def link(self, name: str) -> Link:
        for lk in self.links:
            if lk.name == name:
                return lk
        raise KeyError(name)

    @property
    def total_mass(self) -> float:
        return sum(lk.mass for lk in self.links)

    def control_sensors(self) -> list[Sensor]:
        return [s for s in self.sensors if s.role == "control"]

    def cheat_sensors(self) -> list[Sensor]:
        return [s for s in self.sensors if s.role == "cheat"]

    def world_frames(self, angles: dict[str, float] | None = None
                     ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """(rotation, origin) of every link with the root at the origin and joints at
        ``angles`` (default: each joint's mid-range)."""
        angles = angles or {}
        frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for lk in self.links:
            rot, org = quat_to_mat(lk.quat), np.asarray(lk.pos, dtype=np.float64)
            if lk.parent is not None:
                prot, porg = frames[lk.parent]
                rot, org = prot @ rot, porg + prot @ org
            if lk.joint is not None and lk.joint.kind == "hinge":
                q = angles.get(lk.joint.name, lk.joint.mid if lk.joint.limited else 0.0)
                rot = rot @ quat_to_mat(axis_angle_quat(lk.joint.axis, q))
            frames[lk.name] = (rot, org)
        return frames

    def with_friction(self, factor: float) -> BodyPlan:
        """This robot on a ground ``factor`` times as grippy: every geom's friction scaled
        (both engines take a contact's friction from the robot's geoms, the ground carrying
        none of its own, so a slippery world is a robot with slippery parts)."""
        if factor == 1.0:
            return self
        links = tuple(
            replace(lk, geoms=tuple(replace(g, friction=g.friction * factor,
                                            friction_along=None if g.friction_along is None
                                            else g.friction_along * factor)
                                    for g in lk.geoms))
            for lk in self.links)
        return replace(self, links=links)

    def lowest_point(self, angles: dict[str, float] | None = None) -> float:
        """Lowest z of any geom, root at the origin, joints at ``angles`` (default mid)."""
        frames = self.world_frames(angles)
        return min(g.lowest_point(*frames[lk.name]) for lk in self.links for g in lk.geoms)

    def horizontal_reach(self, angles: dict[str, float] | None = None,
                         axis: int | None = None) -> float:
        """How far (m) any part of the robot reaches from the root's origin in the ground
        plane (or along world ``axis`` 0 = x, 1 = y), joints at ``angles`` (default mid),
        counting each geom as its bounding sphere: the ground it needs clear to start."""
        frames = self.world_frames(angles)
        reach = 0.0
        for lk in self.links:
            rot, org = frames[lk.name]
            for g in lk.geoms:
                c = org + rot @ np.asarray(g.pos)
                d = float(np.hypot(c[0], c[1])) if axis is None else abs(float(c[axis]))
                reach = max(reach, d + g.bounding_radius)
        return reach
