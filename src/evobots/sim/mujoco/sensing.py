"""The plan's sensors in an MjSpec, the labels' terrain-contact sensors, and their addresses.

Touch sensors are spheres of sites, rays are ``rangefinder`` sensors, joint angles
``jointpos`` and joint speeds ``jointvel`` sensors (a fixed joint's, always 0, a ``user``
sensor that nothing writes), tilt a ``framezaxis`` sensor of a site whose z axis is the
link axis (its third value, the world-vertical component, is the reading); for the
labels every link also gets an internal ``contact`` sensor that counts its
contacts with the terrain (the world body) only, so a foot resting on another leg is not
"standing" and a shin folded onto the body is not "body contact".
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..plan import JOINT_SENSORS, BodyPlan, Sensor, z_to

CONTACT_PREFIX = "_contact_"
#: The terrain-contact sensor of a whole body without feet (its root's subtree).
BODY_CONTACT = "_contact_body"


@dataclass(frozen=True)
class SensorIndex:
    """Where each group of readings sits in ``MjData.sensordata``."""

    control: np.ndarray  # addresses of the plan's control sensors, in plan order
    cheat: np.ndarray
    feet: np.ndarray  # internal terrain-contact sensors of the feet, in plan.feet order
    body: np.ndarray  # the same for every other link, in plan order


def _site_for(spec: mujoco.MjSpec, s: Sensor) -> str:
    body = spec.body(s.target)
    name = f"site_{s.name}"
    if s.kind == "tilt":
        body.add_site(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(s.pos),
                      size=[0.002, 0.0, 0.0], quat=list(z_to(s.direction)),
                      rgba=[0.2, 0.2, 0.9, 0.0])
    elif s.kind == "touch":
        body.add_site(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(s.pos),
                      size=[s.size, 0.0, 0.0], rgba=[0.2, 0.9, 0.3, 0.0])
    else:
        body.add_site(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=list(s.pos),
                      size=[0.004, 0.0, 0.0], quat=list(z_to(s.direction)),
                      rgba=[0.9, 0.2, 0.2, 0.6])
    return name


def add_sensors(spec: mujoco.MjSpec, plan: BodyPlan, drawing: bool = False) -> None:
    """The plan's control and cheat sensors, then (not for drawing) the contact sensors."""
    for s in plan.control_sensors() + plan.cheat_sensors():
        if s.kind in JOINT_SENSORS:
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
            kind = (mujoco.mjtSensor.mjSENS_JOINTPOS if s.kind == "joint_angle"
                    else mujoco.mjtSensor.mjSENS_JOINTVEL)
            spec.add_sensor(name=s.name, type=kind, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                            objname=s.target)
        elif s.kind == "tilt":
            if drawing:
                continue  # nothing to draw
            spec.add_sensor(name=s.name, type=mujoco.mjtSensor.mjSENS_FRAMEZAXIS,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=_site_for(spec, s))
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


def sensor_index(model: mujoco.MjModel, plan: BodyPlan) -> SensorIndex:
    """Where the compiled model keeps each group of the plan's readings."""
    def addr(name: str) -> int:
        return int(model.sensor_adr[model.sensor(name).id])

    def reading(s: Sensor) -> int:
        # A tilt sensor's axis is (x, y, z) in the world: its z is the reading.
        return addr(s.name) + (2 if s.kind == "tilt" else 0)

    return SensorIndex(
        control=np.array([reading(s) for s in plan.control_sensors()], dtype=np.int64),
        cheat=np.array([reading(s) for s in plan.cheat_sensors()], dtype=np.int64),
        feet=np.array([addr(f"{CONTACT_PREFIX}{f}") for f in plan.feet], dtype=np.int64),
        body=np.array([addr(f"{CONTACT_PREFIX}{lk.name}") for lk in plan.links
                       if lk.name not in plan.feet] if plan.feet else [addr(BODY_CONTACT)],
                      dtype=np.int64),
    )

