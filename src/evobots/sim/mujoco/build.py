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
- a link's ``velocity_damping`` k (Bullet's multibody damping: ``-m k (1 + |v|) v`` and
  ``-I k (1 + |ω|) ω`` per link) is carried by MuJoCo's ellipsoid fluid model, the only
  per-body velocity-dependent force MuJoCo has (see :func:`fluid_damping_interaction`):
  the linear half of the force is Bullet's exactly, of the torque the same order, the
  quadratic half is left out; the world then has a fluid (``option.viscosity``), which no
  plan without damping gets;
- a position servo is a ``position`` actuator with gain ``kp``, force range ±torque limit and
  control range = the joint range (not clamped on an unlimited hinge); a velocity servo a
  ``velocity`` actuator with gain ``kv = kp``, control range ±speed limit and force range
  ±torque limit (the world maps each one's [-1, 1] targets, see :func:`ctrl_maps`);
- a height field becomes an ``hfield`` asset filled in memory and a geom of the terrain;
- robot geoms have ``priority`` 1, so their friction is the contact's (the floor and boxes
  carry none of their own); a geom with anisotropic friction gets explicit contact pairs with
  every terrain geom, whose tangent frame on a plane is aligned with the capsule's axis;
- touch sensors are spheres of sites, rays are ``rangefinder`` sensors, joint angles
  ``jointpos`` sensors (a fixed joint's angle, always 0, a ``user`` sensor that nothing
  writes); for the labels every link also gets an internal ``contact`` sensor
  that counts its contacts with the terrain (the world body) only, so a foot resting on
  another leg is not "standing" and a shin folded onto the body is not "body contact".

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

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..backend import PhysicsOptions
from ..plan import BodyPlan, Geom, Link, Sensor, z_to
from ..start import start_pos
from ..terrain import Heightfield, Terrain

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

TERRAIN_TYPE, TERRAIN_AFFINITY = 1, 2
ROBOT_TYPE, ROBOT_AFFINITY, ROBOT_SELF_AFFINITY = 2, 1, 3
PAIRED_TYPE, PAIRED_AFFINITY, PAIRED_SELF_AFFINITY = 4, 0, 2
#: Torsional and rolling friction of robot contacts (MuJoCo's defaults).
SPIN_FRICTION, ROLL_FRICTION = 0.005, 0.0001
CONTACT_PREFIX = "_contact_"
#: The terrain-contact sensor of a whole body without feet (its root's subtree).
BODY_CONTACT = "_contact_body"
HFIELD = "terrain_hfield"
#: Depth (m) of a height field's base below its lowest sample when that lies on the floor.
HFIELD_BASE = 0.05


@dataclass(frozen=True)
class SensorIndex:
    """Where each group of readings sits in ``MjData.sensordata``."""

    control: np.ndarray  # addresses of the plan's control sensors, in plan order
    cheat: np.ndarray
    feet: np.ndarray  # internal terrain-contact sensors of the feet, in plan.feet order
    body: np.ndarray  # the same for every other link, in plan order


def yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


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
    spec = mujoco.MjSpec()
    # A simulation model's name is left the same for every body: names are part of the
    # model's buffer size, which decides which worlds may share per-thread data, and two
    # bodies of equal arrays must not be kept apart by their names' lengths.
    spec.modelname = f"{plan.name}-{terrain.name}" if visuals or drawing else "evobots"
    _options(spec, physics)
    if visuals or drawing:
        visuals = True
        _visuals(spec)
    terrain_geoms = _terrain(spec, terrain, visuals)
    start = start_pos(plan, terrain)
    if drawing:
        _mocap_robot(spec, plan, terrain_geoms, start)
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    else:
        _robot(spec, plan, terrain_geoms, start, physics.self_collision)
        _fluid_damping(spec, plan)
    if visuals:
        _sun(spec, plan, start, drawing)
    if not drawing:
        _actuators(spec, plan)
    _sensors(spec, plan, drawing)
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


def _visuals(spec: mujoco.MjSpec) -> None:
    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.32, 0.36, 0.4], rgb2=[0.26, 0.3, 0.34],
                           mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.5, 0.55, 0.6])
    # texrepeat is per metre and a checker tile holds 2 × 2 squares: 10 cm squares, edge lines
    # every 20 cm, so the distance a robot travels can be read off a video.
    mat = spec.add_material(name="floor", texrepeat=[5, 5], texuniform=True, reflectance=0.05)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=64, height=64,
                     rgb1=[0.55, 0.7, 0.85], rgb2=[0.95, 0.97, 1.0])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]


#: The sun shines along this direction, from this height above the robot.
SUN_DIR = (0.3, 0.2, -1.0)
SUN_HEIGHT = 4.0


def _sun(spec: mujoco.MjSpec, plan: BodyPlan, start: list[float],
         drawing: bool = False) -> None:
    """A directional light that follows the robot's centre of mass (its direction fixed).

    Directional, not spot: a spot light's shadow map spreads over its whole cone and, on big
    (stairs) floors, left the software renderer's shadows speckled; a directional one renders
    cleanly. Its shadow map covers a square around the light's axis, so the axis is
    aimed at the robot and follows it: away from that square the floor shadows itself in
    speckles (shadow acne), and a robot that walked out of it would lose its shadow. A light
    never touches the physics.

    A drawing model's links are all children of the world, so there the light hangs on the
    world body, whose subtree centre of mass is the robot's: it lies where the physics
    model's does (same offset from the centre of mass at ``qpos0``).
    """
    root = next(link for link in plan.links if link.parent is None)
    d = np.array(SUN_DIR)
    offset = d * (SUN_HEIGHT / d[2])  # from the robot up the beam to SUN_HEIGHT
    if drawing:
        spec.worldbody.add_light(name="sun", pos=(offset + start).tolist(), dir=d.tolist(),
                                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                                 mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, castshadow=True)
        return
    # The root body's frame may be turned (link.quat): give pos and dir in that frame.
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.array(root.quat, dtype=float))
    pos, direction = np.zeros(3), np.zeros(3)
    mujoco.mju_rotVecQuat(pos, offset, inv)
    mujoco.mju_rotVecQuat(direction, d, inv)
    spec.body(root.name).add_light(name="sun", pos=pos.tolist(), dir=direction.tolist(),
                                   type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                                   mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, castshadow=True)


def _terrain(spec: mujoco.MjSpec, terrain: Terrain, visuals: bool = True) -> list[str]:
    wb = spec.worldbody
    half = terrain.floor_size / 2
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[half, half, 0.05],
                material="floor" if visuals else "", contype=TERRAIN_TYPE,
                conaffinity=TERRAIN_AFFINITY, friction=[0.0, 0.0, 0.0])
    names = ["floor"]
    for i, b in enumerate(terrain.boxes):
        name = f"terrain_{b.name or i}"
        wb.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(b.pos), size=list(b.size),
                    quat=yaw_quat(b.yaw), rgba=list(b.rgba), contype=TERRAIN_TYPE,
                    conaffinity=TERRAIN_AFFINITY, friction=[0.0, 0.0, 0.0])
        names.append(name)
    if terrain.heightfield is not None:
        _heightfield(spec, terrain.heightfield, visuals)
        names.append(HFIELD)
    return names


def _heightfield(spec: mujoco.MjSpec, hf: Heightfield, visuals: bool = True) -> None:
    """The height field as an ``hfield`` asset filled in memory (no file) and its geom.

    MuJoCo rescales elevation data to [0, 1] by its own minimum and maximum (then times
    ``size[2]``, above the geom's z), so the data is given already normalised over
    [lowest, highest] sample and the geom sits at the lowest sample's height: the surface is
    then the plan's heights in metres. The base reaches down to the floor (or a little below
    it when the field touches the floor somewhere), so nothing slips under the field's edge.
    """
    g = hf.grid()
    lo, hi = float(g.min()), float(g.max())
    span = hi - lo
    data = (g - lo) / span if span > 0 else np.zeros_like(g)
    spec.add_hfield(name=HFIELD, size=[hf.half[0], hf.half[1], max(span, 1e-6),
                                       lo if lo > 0 else HFIELD_BASE],
                    nrow=hf.rows, ncol=hf.cols, userdata=data.ravel().tolist())
    if visuals:
        _hfield_material(spec, hf)
    spec.worldbody.add_geom(name=HFIELD, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=HFIELD,
                            pos=[hf.pos[0], hf.pos[1], lo], material="hfield" if visuals else "",
                            contype=TERRAIN_TYPE, conaffinity=TERRAIN_AFFINITY,
                            friction=[0.0, 0.0, 0.0])


def _hfield_material(spec: mujoco.MjSpec, hf: Heightfield) -> None:
    # A checkerboard in the field's colour, 10 cm squares like the floor's: a plain colour
    # shows neither slope nor distance in a video. (On a height field a texrepeat of 10 gives
    # 10 cm squares, where the floor plane needs 5: checked on a rendered still.)
    rgb = np.asarray(hf.rgba[:3])
    tex = spec.add_texture(name="hfield_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=(rgb * 1.08).clip(0, 1).tolist(),
                           rgb2=(rgb * 0.92).clip(0, 1).tolist(),
                           mark=mujoco.mjtMark.mjMARK_EDGE,
                           markrgb=(rgb * 0.75).clip(0, 1).tolist())
    mat = spec.add_material(name="hfield", texrepeat=[10, 10], texuniform=True,
                            rgba=[1.0, 1.0, 1.0, hf.rgba[3]])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name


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


#: The fluid that carries links' velocity damping: a viscosity of 1 (the per-geom
#: interaction coefficient then scales each geom's force to its link's mass) and no
#: density, so no quadratic drag and no added mass.
DAMPING_VISCOSITY = 1.0
#: The interaction coefficient of an undamped geom in a damped world: it must be > 0
#: (0 would hand its body to the inertia-box model, which no coefficient scales).
UNDAMPED_INTERACTION = 1e-300


def geom_semiaxes(g: Geom) -> tuple[float, float, float]:
    """The semi-axes of the ellipsoid MuJoCo's fluid model gives a geom
    (``mju_geomSemiAxes``)."""
    s = g.size
    if g.kind == "sphere":
        return (s[0], s[0], s[0])
    if g.kind == "capsule":
        return (s[0], s[0], s[1] + s[0])
    if g.kind == "cylinder":
        return (s[0], s[0], s[1])
    return (s[0], s[1], s[2])


def fluid_damping_interaction(g: Geom, mass: float, k: float) -> float:
    """The ellipsoid-model interaction coefficient of one geom carrying ``mass`` of a link
    with velocity damping ``k``.

    MuJoCo's ellipsoid model in a fluid of viscosity μ and no density pushes a geom moving
    at ``v`` (its centre, its frame) with ``-c μ 3π D v`` and turns it with
    ``-c μ π D³ ω`` (``c`` the interaction coefficient, ``D`` = 2/3 of the semi-axes' sum).
    ``c μ 3π D = m k`` gives the linear half of Bullet's ``-m k (1 + |v|) v`` exactly; the
    torque is then ``-m k D² / 3 · ω``, isotropic, where Bullet's is ``-k I ω`` per
    principal axis (the same order for the framework's links). Bullet's quadratic half
    (``k |v| v``, ``k |ω| ω``) is left out: as the model's quadratic drag (density and
    drag coefficients) it made MuJoCo blow up on bodies whose tiny links spin fast
    (benchmarks/creature_mujoco_compat.py, docs/creatures.md).
    """
    if k <= 0:
        return UNDAMPED_INTERACTION
    d_eq = 2.0 / 3.0 * sum(geom_semiaxes(g))
    return mass * k / (DAMPING_VISCOSITY * 3.0 * math.pi * d_eq)


def _fluid_damping(spec: mujoco.MjSpec, plan: BodyPlan) -> None:
    """Every link's ``velocity_damping`` as MuJoCo fluid forces on its geoms (the link's
    mass shared among them by volume, as :meth:`Link.mass_properties` shares it). A plan
    without damping leaves the world without a fluid."""
    if not any(lk.velocity_damping > 0 for lk in plan.links):
        return
    spec.option.viscosity = DAMPING_VISCOSITY
    for link in plan.links:
        vols = np.array([g.volume for g in link.geoms])
        for k, (g, share) in enumerate(zip(link.geoms, vols / vols.sum(), strict=True)):
            mg = spec.geom(f"{link.name}_g{k}" if not g.name else g.name)
            mg.fluid_ellipsoid = fluid_damping_interaction(g, link.mass * float(share),
                                                           link.velocity_damping)
            mg.fluid_coefs = [0.0] * 5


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


def _site_for(spec: mujoco.MjSpec, s: Sensor) -> str:
    body = spec.body(s.target)
    name = f"site_{s.name}"
    if s.kind == "touch":
        body.add_site(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(s.pos),
                      size=[s.size, 0.0, 0.0], rgba=[0.2, 0.9, 0.3, 0.0])
    else:
        body.add_site(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(s.pos),
                      size=[0.004, 0.0, 0.0], quat=list(z_to(s.direction)),
                      rgba=[0.9, 0.2, 0.2, 0.6])
    return name


def _sensors(spec: mujoco.MjSpec, plan: BodyPlan, drawing: bool = False) -> None:
    for s in plan.control_sensors() + plan.cheat_sensors():
        if s.kind == "joint_angle":
            if drawing:
                continue  # a drawing model has no joints
            if plan.joint(s.target).kind == "fixed":
                # A weld has no joint to read; its angle is 0 (as world_frames poses it): a
                # user sensor that no callback writes reads 0.
                spec.add_sensor(name=s.name, type=mujoco.mjtSensor.mjSENS_USER,
                                objtype=mujoco.mjtObj.mjOBJ_UNKNOWN, dim=1,
                                needstage=mujoco.mjtStage.mjSTAGE_POS,
                                datatype=mujoco.mjtDataType.mjDATATYPE_REAL)
                continue
            spec.add_sensor(name=s.name, type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                            objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=s.target)
        elif s.kind == "touch":
            spec.add_sensor(name=s.name, type=mujoco.mjtSensor.mjSENS_TOUCH,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=_site_for(spec, s))
        else:
            ray = spec.add_sensor(name=s.name, type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                                  objtype=mujoco.mjtObj.mjOBJ_SITE, objname=_site_for(spec, s))
            ray.intprm[0] = 1 << mujoco.mjtRayDataField.mjRAYDATA_DIST.value  # distance only
    if drawing:
        return  # the rays are drawn; contacts are not
    # Contacts with the world body's geoms (the terrain's): "found" is their number, so > 0
    # means touching the ground or an obstacle. Feet get one sensor each; the other links
    # are read only together (does any touch?), so a body without feet has one sensor for
    # its whole subtree: a sensor per link cost 6 % of every physics step.
    if plan.feet:
        for link in plan.links:
            _contact_sensor(spec, f"{CONTACT_PREFIX}{link.name}", mujoco.mjtObj.mjOBJ_BODY,
                            link.name)
    else:
        _contact_sensor(spec, BODY_CONTACT, mujoco.mjtObj.mjOBJ_XBODY, plan.root.name)


def _contact_sensor(spec: mujoco.MjSpec, name: str, objtype: mujoco.mjtObj,
                    objname: str) -> None:
    c = spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=objtype,
                        objname=objname, reftype=mujoco.mjtObj.mjOBJ_BODY, refname="world")
    c.intprm[0] = 1 << mujoco.mjtConDataField.mjCONDATA_FOUND.value
    c.intprm[1] = 0  # no reduction: any matching contact
    c.intprm[2] = 1  # one contact is enough to say "touching"


def ctrl_maps(plan: BodyPlan) -> tuple[np.ndarray, np.ndarray]:
    """Per actuator, ``mid`` and ``half`` so that ``ctrl = mid + target · half`` maps a
    controller's target in [-1, 1] onto the actuator's control: a fraction of the joint's
    range for a position servo (mid-range ± half the range), a speed for a velocity servo
    (mid 0, half its speed limit)."""
    mid, half = np.zeros(len(plan.actuators)), np.zeros(len(plan.actuators))
    for i, a in enumerate(plan.actuators):
        if a.mode == "velocity":
            half[i] = a.speed_limit
        else:
            j = plan.joint(a.joint)
            mid[i], half[i] = j.mid, j.half_range
    return mid, half


def sensor_index(model: mujoco.MjModel, plan: BodyPlan) -> SensorIndex:
    def addr(name: str) -> int:
        return int(model.sensor_adr[model.sensor(name).id])

    return SensorIndex(
        control=np.array([addr(s.name) for s in plan.control_sensors()], dtype=np.int64),
        cheat=np.array([addr(s.name) for s in plan.cheat_sensors()], dtype=np.int64),
        feet=np.array([addr(f"{CONTACT_PREFIX}{f}") for f in plan.feet], dtype=np.int64),
        body=np.array([addr(f"{CONTACT_PREFIX}{lk.name}") for lk in plan.links
                       if lk.name not in plan.feet] if plan.feet else [addr(BODY_CONTACT)],
                      dtype=np.int64),
    )
