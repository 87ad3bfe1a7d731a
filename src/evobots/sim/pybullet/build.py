"""Body plan + terrain → PyBullet bodies in one physics client, built in memory (no files).

Mapping of the engine-neutral plan (:mod:`evobots.sim.plan`):

- the robot is one ``createMultiBody``: the root link is its base (free), every other link
  a ``JOINT_REVOLUTE`` (hinge) or ``JOINT_FIXED`` child, in plan order, its frame placed in
  its parent's link frame by ``link.pos``/``link.quat`` and its hinge axis in its own frame;
- a link's geoms are one compound collision shape (``createCollisionShapeArray``): boxes,
  spheres, capsules and cylinders along local z, each at its offset and orientation (a
  capsule's length is its straight part, twice the plan's half length, as in PyBullet);
- inertia is the plan's (:meth:`~evobots.sim.plan.Link.mass_properties`): the tensor is
  diagonalised, its principal axes become the inertial frame orientation and the principal
  moments are set with ``changeDynamics(localInertiaDiagonal=...)``, so PyBullet never uses
  its own estimate from the collision shapes;
- Bullet has one friction coefficient per collision object, not per shape, so the geoms of
  a link whose friction differs from its first geom's (the quadruped's rubber foot on a PLA
  shin) go on a massless helper link welded to it with that friction. Helpers are listed
  after the plan's links; contacts on a helper count as contacts of its plan link, and a
  helper never collides with its own link, that link's parent or its children (the pairs
  MuJoCo's parent filter excludes for a geom of that body);
- friction: Bullet multiplies the two bodies' coefficients, so the terrain carries 1 and a
  contact has the robot geom's coefficient, as in the MuJoCo backend (the floor carries
  none of its own); anisotropic ``friction_along`` is not modelled (the isotropic
  ``friction`` applies);
- limited hinges get ``jointLowerLimit``/``jointUpperLimit``; unlimited ones none (they may
  turn all the way round); joint damping from the plan. PyBullet has no armature: a
  joint's ``armature`` is not modelled, nor the friction loss of a joint with a servo
  (PyBullet's joint friction is a motor, and the servo is that joint's motor);
- linear and angular damping are the root link's ``velocity_damping`` (Bullet has one
  pair per multibody), so 0 unless a plan asks for it (PyBullet's default 0.04 would slow
  every body; MuJoCo has none; seed 001's compat plans ask for 0.04), and the joint speed
  clamp is raised from Bullet's 100 rad/s, so a diverging
  joint is seen and labelled ``unstable`` instead of being capped silently;
- self-collision only with ``physics.self_collision`` (``URDF_USE_SELF_COLLISION`` with
  ``..._EXCLUDE_PARENT``: a link never collides with its parent, where joined links overlap).

Terrain: the floor is a ``GEOM_PLANE`` at z = 0, boxes are static boxes turned by their yaw,
and a :class:`~evobots.sim.terrain.Heightfield` is a ``GEOM_HEIGHTFIELD``. PyBullet centres a
height field vertically at the midpoint of its lowest and highest sample, so the field's
body is raised by that midpoint and the surface heights come out absolute
(``tests/test_pybullet.py`` checks them against :meth:`Heightfield.height_at` by ray casts).
PyBullet's grid runs its first index along x, which is our column index: a grid of
``rows × cols`` (y by x) is ``numHeightfieldRows = cols``, ``numHeightfieldColumns = rows``.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib import import_module
from typing import Any, Literal

import numpy as np

from ...errors import missing_extra
from ..backend import PhysicsOptions
from ..plan import BodyPlan, Geom, Link
from ..start import start_angles
from ..start import start_pos as shared_start_pos
from ..terrain import Box, Heightfield, Terrain
from ..urdf import principal_inertia


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence the C library's stderr for a moment: importing pybullet prints its build time
    there, a line in the middle of every command's output. (A failed import still raises.)"""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no usable fd 2: nothing to protect
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


try:
    with _quiet_stderr():
        p: Any = import_module("pybullet")
except ModuleNotFoundError as e:
    if e.name != "pybullet":  # PyBullet is there but broken: its own error says more
        raise
    # Every path to PyBullet (backend, framework runs, cross-checks) imports this module,
    # so this is the one line for all of them.
    raise missing_extra("physics engine 'pybullet'", "pybullet") from None

#: Joint speed clamp (rad/s); Bullet's own default is 100.
MAX_JOINT_VELOCITY = 1000.0
#: Terrain friction: Bullet multiplies coefficients, so 1 leaves the robot geom's.
TERRAIN_FRICTION = 1.0


@dataclass
class Bodies:
    """What :func:`build` made in a client, and how plan names map to PyBullet indices."""

    robot: int
    terrain: tuple[int, ...]
    #: PyBullet link index of each plan link, in plan order (-1 for the root/base).
    link_index: list[int]
    #: Plan link index (into ``plan.links``) of every PyBullet link (helpers included),
    #: by PyBullet link index; the base (-1) is plan link 0.
    plan_link_of: list[int]
    #: PyBullet joint index of each hinge of the plan (``plan.hinges`` order).
    hinge_index: list[int]
    #: The base's inertial frame in the root link's frame: position and rotation matrix
    #: (PyBullet reports and sets a base's pose as the pose of that frame).
    base_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    base_rot: np.ndarray = field(default_factory=lambda: np.eye(3))


# --------------------------------------------------------------------------- rotations
def xyzw(q: tuple[float, ...] | np.ndarray) -> list[float]:
    """A plan quaternion (w, x, y, z) in PyBullet's order (x, y, z, w)."""
    return [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def mat_to_quat(r: np.ndarray) -> tuple[float, float, float, float]:
    """The (w, x, y, z) quaternion of a rotation matrix."""
    t = float(np.trace(r))
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = (0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = ((r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s)
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = ((r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = ((r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s)
    n = math.sqrt(sum(c * c for c in q))
    w, x, y, z = (float(c) / n for c in q)
    return (w, x, y, z)


# --------------------------------------------------------------------------- start pose
def start_pos(plan: BodyPlan, terrain: Terrain) -> list[float]:
    """Where the root link's frame starts (:func:`evobots.sim.start.start_pos`, the rule
    every backend shares), measured from the root's own frame: ``lowest_point`` places the
    root at its ``pos``, which the base here does not carry."""
    pos = shared_start_pos(plan, terrain)
    if terrain.start_z is None:
        pos[2] += plan.root.pos[2]
    return pos


# --------------------------------------------------------------------------- shapes
def _shape_args(geoms: list[Geom], frame: Literal["collision", "visual"]) -> dict[str, Any]:
    """The keyword arguments of ``createCollisionShapeArray`` (``frame="collision"``) or
    ``createVisualShapeArray`` (``frame="visual"``) for some geoms: the two take the same
    lists and differ only in the names of the frame offsets."""
    kinds = {"box": p.GEOM_BOX, "sphere": p.GEOM_SPHERE, "capsule": p.GEOM_CAPSULE,
             "cylinder": p.GEOM_CYLINDER}
    args: dict[str, list[Any]] = {"shapeTypes": [], "radii": [], "halfExtents": [],
                                  "lengths": []}
    pos: list[list[float]] = []
    orn: list[list[float]] = []
    for g in geoms:
        s = g.size
        args["shapeTypes"].append(kinds[g.kind])
        args["radii"].append(float(s[0]) if g.kind != "box" else 0.0)
        args["halfExtents"].append([float(v) for v in s] if g.kind == "box" else [0.0] * 3)
        args["lengths"].append(2.0 * float(s[1]) if g.kind in ("capsule", "cylinder") else 0.0)
        pos.append([float(v) for v in g.pos])
        orn.append(xyzw(g.quat))
    return {**args, f"{frame}FramePositions": pos, f"{frame}FrameOrientations": orn}


def _collision(client: int, geoms: list[Geom]) -> int:
    return int(p.createCollisionShapeArray(**_shape_args(geoms, "collision"),
                                           physicsClientId=client))


def _visual(client: int, geoms: list[Geom]) -> int:
    return int(p.createVisualShapeArray(**_shape_args(geoms, "visual"), physicsClientId=client))


def _friction_groups(link: Link) -> list[tuple[float, list[Geom]]]:
    """The link's geoms grouped by friction, the first geom's group first."""
    groups: dict[float, list[Geom]] = {}
    for g in link.geoms:
        groups.setdefault(float(g.friction), []).append(g)
    return list(groups.items())


# --------------------------------------------------------------------------- terrain
def _terrain(client: int, terrain: Terrain, visuals: bool) -> list[int]:
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    ids = [int(p.createMultiBody(0.0, plane, -1, [0.0, 0.0, 0.0], physicsClientId=client))]
    for b in terrain.boxes:
        ids.append(_box(client, b, visuals))
    if terrain.heightfield is not None:
        ids.append(_heightfield(client, terrain.heightfield, visuals))
    for i in ids:
        p.changeDynamics(i, -1, lateralFriction=TERRAIN_FRICTION, restitution=0.0,
                         physicsClientId=client)
    return ids


def _box(client: int, b: Box, visuals: bool) -> int:
    half = [float(v) for v in b.size]
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = (p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=list(b.rgba),
                               physicsClientId=client) if visuals else -1)
    orn = [0.0, 0.0, math.sin(b.yaw / 2), math.cos(b.yaw / 2)]
    return int(p.createMultiBody(0.0, col, vis, [float(v) for v in b.pos], orn,
                                 physicsClientId=client))


def _heightfield(client: int, hf: Heightfield, visuals: bool) -> int:
    grid = hf.grid()
    # PyBullet's first grid index runs along x: our columns. Its samples span
    # (n - 1) * scale, centred on the body's origin.
    scale = [2 * hf.half[0] / (hf.cols - 1), 2 * hf.half[1] / (hf.rows - 1), 1.0]
    col = p.createCollisionShape(
        p.GEOM_HEIGHTFIELD, meshScale=scale, heightfieldData=grid.ravel().tolist(),
        numHeightfieldRows=hf.cols, numHeightfieldColumns=hf.rows, physicsClientId=client)
    # Centred vertically at the midpoint of its lowest and highest sample: lift it by that.
    mid = 0.5 * (float(grid.min()) + float(grid.max()))
    body = int(p.createMultiBody(0.0, col, -1, [hf.pos[0], hf.pos[1], mid],
                                 physicsClientId=client))
    if visuals:
        p.changeVisualShape(body, -1, rgbaColor=list(hf.rgba), physicsClientId=client)
    return body


# --------------------------------------------------------------------------- robot
@dataclass
class _LinkSpec:
    """One PyBullet link (a plan link below the root, or a helper) for createMultiBody."""

    plan_link: int
    parent: int  # createMultiBody's parent index: 0 the base, k PyBullet link k - 1
    geoms: list[Geom]
    friction: float
    mass: float = 0.0
    pos: tuple[float, ...] = (0.0, 0.0, 0.0)
    quat: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    moments: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axes: np.ndarray = field(default_factory=lambda: np.eye(3))
    hinge: bool = False
    axis: tuple[float, ...] = (0.0, 0.0, 1.0)


def _link_specs(plan: BodyPlan) -> list[_LinkSpec]:
    """Every PyBullet link below the base in depth-first order: a plan link, its helpers,
    then its children's subtrees in plan order. createMultiBody renumbers links in this
    order whatever order they are given in, so listing them so keeps its indices ours."""
    names = [lk.name for lk in plan.links]
    children: dict[int, list[int]] = {k: [] for k in range(len(plan.links))}
    for k, lk in enumerate(plan.links[1:], start=1):
        assert lk.parent is not None
        children[names.index(lk.parent)].append(k)
    specs: list[_LinkSpec] = []
    # Where each plan link lands: createMultiBody's parent index (0 the base, i + 1 for
    # PyBullet link i).
    parent_index = {0: 0}

    def visit(k: int) -> None:
        lk = plan.links[k]
        (friction, geoms), *others = _friction_groups(lk)
        if k > 0:
            assert lk.parent is not None and lk.joint is not None
            com, moments, axes = principal_inertia(lk)
            hinge = lk.joint.kind == "hinge"
            specs.append(_LinkSpec(k, parent_index[names.index(lk.parent)], geoms, friction,
                                   lk.mass, lk.pos, lk.quat, com, moments, axes, hinge,
                                   lk.joint.axis if hinge else (0.0, 0.0, 1.0)))
            parent_index[k] = len(specs)
        specs.extend(_LinkSpec(k, parent_index[k], g, f) for f, g in others)
        for c in children[k]:
            visit(c)

    visit(0)
    return specs


def _robot(client: int, plan: BodyPlan, physics: PhysicsOptions,
           visuals: bool) -> tuple[int, list[int], np.ndarray, np.ndarray]:
    root = plan.root
    (root_friction, root_geoms), *_ = _friction_groups(root)
    com, moments, axes = principal_inertia(root)
    specs = _link_specs(plan)
    flags = 0
    if physics.self_collision:
        flags = p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
    robot = int(p.createMultiBody(
        baseMass=root.mass, baseCollisionShapeIndex=_collision(client, root_geoms),
        baseVisualShapeIndex=_visual(client, root_geoms) if visuals else -1,
        basePosition=[0.0, 0.0, 0.0], baseOrientation=xyzw(root.quat),
        baseInertialFramePosition=com.tolist(),
        baseInertialFrameOrientation=xyzw(mat_to_quat(axes)),
        linkMasses=[s.mass for s in specs],
        linkCollisionShapeIndices=[_collision(client, s.geoms) for s in specs],
        linkVisualShapeIndices=[_visual(client, s.geoms) if visuals else -1 for s in specs],
        linkPositions=[[float(v) for v in s.pos] for s in specs],
        linkOrientations=[xyzw(s.quat) for s in specs],
        linkInertialFramePositions=[s.com.tolist() for s in specs],
        linkInertialFrameOrientations=[xyzw(mat_to_quat(s.axes)) for s in specs],
        linkParentIndices=[s.parent for s in specs],
        linkJointTypes=[p.JOINT_REVOLUTE if s.hinge else p.JOINT_FIXED for s in specs],
        linkJointAxis=[[float(v) for v in s.axis] for s in specs],
        flags=flags, physicsClientId=client))
    # The plan's inertia, never PyBullet's estimate from the shapes; the plan's damping.
    # Damping and the speed clamp belong to the whole multibody: they are given with the
    # base only (given with a link, PyBullet applies that call's friction to the base).
    p.changeDynamics(robot, -1, localInertiaDiagonal=moments.tolist(),
                     linearDamping=root.velocity_damping,
                     angularDamping=root.velocity_damping, maxJointVelocity=MAX_JOINT_VELOCITY,
                     lateralFriction=root_friction, restitution=0.0, physicsClientId=client)
    for i, s in enumerate(specs):
        kw: dict[str, Any] = {}
        if s.mass > 0:
            kw["localInertiaDiagonal"] = s.moments.tolist()
        if s.hinge:
            j = plan.links[s.plan_link].joint
            assert j is not None
            kw["jointDamping"] = j.damping
            if j.limited:
                kw.update(jointLowerLimit=j.lower, jointUpperLimit=j.upper)
        p.changeDynamics(robot, i, lateralFriction=s.friction, restitution=0.0,
                         physicsClientId=client, **kw)
    for i in range(len(specs)):
        # createMultiBody names link i "link<i + 1>" after its place in our list: a check
        # that it kept our order.
        name = p.getJointInfo(robot, i, physicsClientId=client)[12].decode()
        if name != f"link{i + 1}":
            raise RuntimeError(f"PyBullet reordered the links of {plan.name} ({name} at {i})")
    plan_link_of = [s.plan_link for s in specs]
    if physics.self_collision:
        _filter_helpers(client, robot, plan, plan_link_of)
    return robot, plan_link_of, com, axes


def _filter_helpers(client: int, robot: int, plan: BodyPlan, plan_link_of: list[int]) -> None:
    """A helper link never touches its plan link, that link's parent or children, nor the
    link's other helpers: MuJoCo's parent filter excludes those pairs for a geom of that
    body."""
    names = [lk.name for lk in plan.links]
    # PyBullet links of each plan link: its own first (-1 for the root), then its helpers.
    of: dict[int, list[int]] = {0: [-1]}
    for i, k in enumerate(plan_link_of):
        of.setdefault(k, []).append(i)
    for k, (_, *helpers) in of.items():
        near = {k} | {c for c, lk in enumerate(plan.links) if lk.parent == names[k]}
        parent = plan.links[k].parent
        if parent is not None:
            near.add(names.index(parent))
        others = {i for c in near for i in of.get(c, [])}
        for h in helpers:
            for o in sorted(others - {h}):
                p.setCollisionFilterPair(robot, robot, h, o, 0, physicsClientId=client)


def build(client: int, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
          visuals: bool = False) -> Bodies:
    """Terrain and robot in ``client``, the robot at its start pose with joints at their
    start angles (not yet settled). Visual shapes (and colours) only with ``visuals``: the
    simulation never renders through PyBullet (replays are drawn by our own renderer from
    recorded poses), and physics never reads them, so by default they are not made."""
    terrain_ids = _terrain(client, terrain, visuals)
    # The ground's grip is the robot's (Bullet multiplies by the terrain's 1).
    robot, plan_link_of, com, rot = _robot(client, plan.with_friction(terrain.friction),
                                           physics, visuals)
    link_index = [-1] + [plan_link_of.index(k) for k in range(1, len(plan.links))]
    bodies = Bodies(robot, tuple(terrain_ids), link_index, plan_link_of,
                    [link_index[i] for i, lk in enumerate(plan.links)
                     if lk.joint is not None and lk.joint.kind == "hinge"], com, rot)
    # Place the root link's frame (PyBullet sets the base's inertial frame).
    root_rot = _rot(xyzw(plan.root.quat))
    pos = np.asarray(start_pos(plan, terrain)) + root_rot @ com
    p.resetBasePositionAndOrientation(robot, pos.tolist(),
                                      xyzw(mat_to_quat(root_rot @ rot)),
                                      physicsClientId=client)
    angles = start_angles(plan)
    for j, idx in zip(plan.hinges, bodies.hinge_index, strict=True):
        p.resetJointState(robot, idx, angles[j.name], 0.0, physicsClientId=client)
    return bodies


def _rot(q_xyzw: list[float]) -> np.ndarray:
    return np.asarray(p.getMatrixFromQuaternion(q_xyzw), dtype=np.float64).reshape(3, 3)
