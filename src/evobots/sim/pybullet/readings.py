"""Sampling a PyBullet world: root pose and speeds, terrain contacts, touch and range sensors.

**Readings** follow the MuJoCo backend: trajectories are sampled at the start (the settled
state) and after every control step; feet and body contacts are the robot's contacts with
the terrain bodies (closer than :data:`CONTACT_DISTANCE`), touch sensors sum the normal
force of contacts inside their sphere, range sensors cast rays (``rayTestBatch``) that pass
through their own link; link poses for replays are each link's URDF frame, as
``getLinkState`` gives it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..sensors import TOUCH_THRESHOLD
from .build import p
from .world import PybulletWorld, Reading

#: A contact closer than this (m) counts as touching. Bullet also reports points a little
#: apart (it keeps them for the next step), which MuJoCo would not call contacts.
CONTACT_DISTANCE = 1e-4
#: Rays that pass through their own link are cast on from just beyond the hit (m).
RAY_SKIP = 1e-4


def root_frame(world: PybulletWorld) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def link_frames(world: PybulletWorld, links: tuple[int, ...] | list[int],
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


def read(world: PybulletWorld) -> Reading:
    """The world's sample now: what one :class:`~evobots.sim.backend.Trajectory` row
    holds, the raw control sensor values included."""
    c, robot, sn = world.client, world.bodies.robot, world.sensing
    origin, rot, vel = root_frame(world)
    hinges = world.bodies.hinge_index
    js = p.getJointStates(robot, hinges, physicsClientId=c) if hinges else []
    contacts = p.getContactPoints(bodyA=robot, physicsClientId=c)
    terrain, plan_link = world.bodies.terrain, sn.plan_link
    touching = np.zeros(len(world.plan.links), dtype=bool)
    # A contact: (flag, A = robot, B, link A, link B, on A, on B, normal, distance, ...).
    touching[[plan_link[cp[3] + 1] for cp in contacts
              if cp[2] in terrain and cp[8] < CONTACT_DISTANCE]] = True
    frames = link_frames(world, sn.frame_links, (origin, rot)) if sn.frame_links else {}
    values = [0.0] * len(sn.specs)
    rays: list[tuple[int, np.ndarray, np.ndarray, float]] = []
    at_ray: list[int] = []
    for i, (kind, target, pos, size, direction) in enumerate(sn.specs):
        if kind == "joint_angle":
            values[i] = js[target][0] if target >= 0 else 0.0
            continue
        if kind == "joint_speed":
            values[i] = js[target][1] if target >= 0 else 0.0
            continue
        o, r = frames[world.bodies.link_index[target]]
        if kind == "tilt":  # the link axis's world-vertical component
            values[i] = float(r[2] @ direction)
            continue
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
    return Reading(
        root_pos=origin, up_z=float(rot[2, 2]), root_speed=math.hypot(*vel.tolist()),
        joint_speed=max([abs(s[1]) for s in js], default=0.0),
        foot=touching[sn.feet], body=bool(touching[sn.body].any()) if len(sn.body) else False,
        sensors=np.array(values[:n]), cheat=any(v > TOUCH_THRESHOLD for v in values[n:]),
        yaw=math.atan2(float(rot[1, 0]), float(rot[0, 0])))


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
