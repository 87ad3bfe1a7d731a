"""Body plan + terrain → ``mujoco.MjSpec``, with MuJoCo's own model building (no XML, no files).

Mapping of the engine-neutral plan:

- the root link gets a free joint, its body placed at the terrain's start (:func:`start_pos`);
  every other link a hinge with the plan's range (limited, or free to turn all the way round
  for ``limited=False``), damping (plus a position servo's back-EMF damping, see
  :class:`~evobots.sim.plan.Actuator`), armature and friction loss, or no joint at all for a
  ``fixed`` joint (the child body is welded to its parent);
- inertia is explicit (mass, centre of mass, full tensor) from
  :meth:`~evobots.sim.plan.Link.mass_properties` (the plan's explicit ``Link.inertia``
  where it has one), so MuJoCo and any other backend agree;
- a link's ``velocity_damping`` is carried by MuJoCo's ellipsoid fluid model
  (:mod:`evobots.sim.mujoco.fluid`);
- a position servo is a ``position`` actuator with gain ``kp``, force range ±torque limit and
  control range = the joint range (not clamped on an unlimited hinge); a velocity servo a
  ``velocity`` actuator with gain ``kv = kp``, control range ±speed limit and force range
  ±torque limit (the world maps each one's [-1, 1] targets, see :func:`ctrl_maps`);
- the terrain (floor, boxes, a height field filled in memory) is
  :mod:`evobots.sim.mujoco.ground`, the picture's look :mod:`evobots.sim.mujoco.looks`;
- robot geoms have ``priority`` 1, so their friction is the contact's (the floor and boxes
  carry none of their own); a geom with anisotropic friction gets explicit contact pairs with
  every terrain geom, whose tangent frame on a plane is aligned with the capsule's axis;
- sensors, and the internal terrain-contact sensors the labels read, are
  :mod:`evobots.sim.mujoco.sensing`.

For drawing (``drawing=True``: videos and the viewer, whichever engine recorded the replay)
every link is instead a mocap body of the world, posed frame by frame from the replay; it
keeps the geoms, the sun and the rays' sites and sensors (the picture's look) but has no
joints, servos or collisions.

Collision bits: terrain (type 1, affinity 2) never collides with itself; robot geoms (type 2,
affinity 1) hit the terrain only, or with ``physics.self_collision`` (affinity 3) each other
too (parent and child bodies, and bodies welded together, never: MuJoCo filters those);
anisotropic feet (type 4, affinity 0, or 2 with self-collision) reach the terrain only
through their pairs.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..backend import PhysicsOptions
from ..plan import BodyPlan, Geom, Link
from ..start import start_pos
from ..terrain import Terrain
from .fluid import add_fluid_damping
from .ground import HFIELD, TERRAIN_AFFINITY, TERRAIN_TYPE, add_terrain
from .looks import add_sun, add_visuals
from .sensing import SensorIndex, add_sensors, sensor_index

# HFIELD, TERRAIN_TYPE, TERRAIN_AFFINITY, SensorIndex and sensor_index are imported from here
# by world.py and the tests, as they were before the terrain and sensors moved out.
__all__ = ["HFIELD", "TERRAIN_AFFINITY", "TERRAIN_TYPE", "SensorIndex", "build_spec",
           "ctrl_maps", "sensor_index"]

GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}
INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}

ROBOT_TYPE, ROBOT_AFFINITY, ROBOT_SELF_AFFINITY = 2, 1, 3
PAIRED_TYPE, PAIRED_AFFINITY, PAIRED_SELF_AFFINITY = 4, 0, 2
#: Torsional and rolling friction of robot contacts (MuJoCo's defaults).
SPIN_FRICTION, ROLL_FRICTION = 0.005, 0.0001


def build_spec(plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions, *,
               drawing: bool = False, visuals: bool = True) -> mujoco.MjSpec:
    """The whole world as an MjSpec: options, visuals, terrain, robot, actuators, sensors.

    ``drawing``: a model only to draw recorded poses in (see the module docstring); body
    ``i + 1`` is the plan's link ``i``, mocap body ``i``. ``visuals=False`` leaves out
    what only a picture uses (textures, materials, the sun, the headlight's colour): the
    model simulates exactly as with them, and compiles faster (the checker textures are
    generated at every compile). Videos never draw a simulated model (they build their
    own drawing model from the replay), so simulation models are built without them.
    """
    # The ground's grip is the robot's (its geoms carry every contact's friction).
    plan = plan.with_friction(terrain.friction)
    spec = mujoco.MjSpec()
    # A simulation model's name is left the same for every body: names are part of the
    # model's buffer size, which decides which worlds may share per-thread data, and two
    # bodies of equal arrays must not be kept apart by their names' lengths.
    spec.modelname = f"{plan.name}-{terrain.name}" if visuals or drawing else "evobots"
    _options(spec, physics)
    if visuals or drawing:
        visuals = True
        add_visuals(spec)
    terrain_geoms = add_terrain(spec, terrain, visuals)
    start = start_pos(plan, terrain)
    if drawing:
        _mocap_robot(spec, plan, terrain_geoms, start)
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    else:
        _robot(spec, plan, terrain_geoms, start, physics.self_collision)
        add_fluid_damping(spec, plan)
    if visuals:
        add_sun(spec, plan, start, drawing)
    if not drawing:
        _actuators(spec, plan)
    add_sensors(spec, plan, drawing)
    return spec


def _options(spec: mujoco.MjSpec, physics: PhysicsOptions) -> None:
    o = spec.option
    o.timestep = physics.timestep
    o.integrator = INTEGRATORS[physics.integrator]
    o.cone = CONES[physics.cone]
    o.iterations = physics.iterations
    o.gravity = [0.0, 0.0, -physics.gravity]
    if not physics.clamp_ctrl:
        o.disableflags |= mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
    spec.compiler.autolimits = True
    spec.compiler.degree = False  # the plan's angles are radians (MJCF's default is degrees)


def _robot(spec: mujoco.MjSpec, plan: BodyPlan, terrain_geoms: list[str], start: list[float],
           self_collision: bool) -> None:
    bodies: dict[str, mujoco.MjsBody] = {}
    servo = {a.joint: a for a in plan.actuators}
    for link in plan.links:
        if link.parent is None:
            body = spec.worldbody.add_body(name=link.name, pos=start, quat=list(link.quat))
            body.add_freejoint(name=f"{link.name}_free")
        else:
            body = bodies[link.parent].add_body(name=link.name, pos=list(link.pos),
                                                quat=list(link.quat))
        _inertial(body, link)
        if link.joint is not None and link.joint.kind == "hinge":
            j = link.joint
            a = servo.get(j.name)
            # Back-EMF slows a position servo to its speed limit; a velocity servo is a speed
            # controller already (PyBullet's VELOCITY_CONTROL has no such term either).
            emf = a.back_emf_damping if a is not None and a.mode == "position" else 0.0
            joint = body.add_joint(name=j.name, type=mujoco.mjtJoint.mjJNT_HINGE,
                                   axis=list(j.axis), range=[j.lower, j.upper],
                                   armature=j.armature, frictionloss=j.frictionloss)
            joint.limited = (mujoco.mjtLimited.mjLIMITED_TRUE if j.limited
                             else mujoco.mjtLimited.mjLIMITED_FALSE)
            joint.damping[0] = j.damping + emf
        for k, g in enumerate(link.geoms):
            _geom(spec, body, g, f"{link.name}_g{k}" if not g.name else g.name, terrain_geoms,
                  self_collision)
        bodies[link.name] = body


def _inertial(body: mujoco.MjsBody, link: Link) -> None:
    com, inertia = link.mass_properties()
    body.explicitinertial = True
    body.mass = link.mass
    body.ipos = com.tolist()
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2],
                        inertia[0, 1], inertia[0, 2], inertia[1, 2]]


def _mocap_robot(spec: mujoco.MjSpec, plan: BodyPlan, terrain_geoms: list[str],
                 start: list[float]) -> None:
    """Every link a mocap body of the world, at its place in the physics model's ``qpos0``
    (joints at 0, the root at the start), with the same geoms and inertia."""
    frames = plan.world_frames({j.name: 0.0 for j in plan.hinges})
    lift = np.array(start) - np.asarray(plan.root.pos)
    for link in plan.links:
        rot, org = frames[link.name]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        body = spec.worldbody.add_body(name=link.name, pos=(org + lift).tolist(),
                                       quat=quat.tolist(), mocap=True)
        _inertial(body, link)
        for k, g in enumerate(link.geoms):
            _geom(spec, body, g, f"{link.name}_g{k}" if not g.name else g.name, terrain_geoms)


def _geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, g: Geom, name: str,
          terrain_geoms: list[str], self_collision: bool = False) -> None:
    size = list(g.size) + [0.0] * (3 - len(g.size))
    paired = g.friction_along is not None
    if paired:
        affinity = PAIRED_SELF_AFFINITY if self_collision else PAIRED_AFFINITY
    else:
        affinity = ROBOT_SELF_AFFINITY if self_collision else ROBOT_AFFINITY
    mg = body.add_geom(name=name, type=GEOM_TYPES[g.kind], size=size, pos=list(g.pos),
                       quat=list(g.quat), rgba=list(g.rgba),
                       friction=[g.friction, SPIN_FRICTION, ROLL_FRICTION], priority=1,
                       contype=PAIRED_TYPE if paired else ROBOT_TYPE, conaffinity=affinity)
    mg.mass = 0.0  # the body's inertia is explicit; geoms only collide and show
    if paired:
        assert g.friction_along is not None
        for t in terrain_geoms:
            spec.add_pair(name=f"{name}~{t}", geomname1=name, geomname2=t, condim=3,
                          friction=[g.friction_along, g.friction, SPIN_FRICTION,
                                    ROLL_FRICTION, ROLL_FRICTION])


def _actuators(spec: mujoco.MjSpec, plan: BodyPlan) -> None:
    for a in plan.actuators:
        j = plan.joint(a.joint)
        act = spec.add_actuator(name=a.name, target=a.joint,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if a.mode == "velocity":
            act.set_to_velocity(kv=a.kp)
            act.ctrlrange = [-a.speed_limit, a.speed_limit]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            act.set_to_position(kp=a.kp)
            act.ctrlrange = [j.lower, j.upper]
            # An unlimited hinge's range only scales targets: the engine clamps nothing.
            act.ctrllimited = (mujoco.mjtLimited.mjLIMITED_TRUE if j.limited
                               else mujoco.mjtLimited.mjLIMITED_FALSE)
        act.forcerange = [-a.torque_limit, a.torque_limit]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE


def ctrl_maps(plan: BodyPlan) -> tuple[np.ndarray, np.ndarray]:
    """Per actuator, ``mid`` and ``half`` so that ``ctrl = mid + target · half`` maps a
    controller's target in [-1, 1] onto the actuator's control: a fraction of the joint's
    range for a position servo (mid-range ± half the range), a speed for a velocity servo
    (mid 0, half its speed limit)."""
    mid, half = np.zeros(len(plan.actuators)), np.zeros(len(plan.actuators))
    for i, a in enumerate(plan.actuators):
        if a.locked:  # stuck at target 0 (mid-range, or standing still)
            mid[i] = 0.0 if a.mode == "velocity" else plan.joint(a.joint).mid
        elif a.mode == "velocity":
            half[i] = a.speed_limit
        else:
            j = plan.joint(a.joint)
            mid[i], half[i] = j.mid, j.half_range
    return mid, half

