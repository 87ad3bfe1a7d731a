"""Driving a PyBullet world's servos with controller targets, and stepping its physics.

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
"""

from __future__ import annotations

import numpy as np

from .build import p
from .world import PybulletWorld


def apply_targets(world: PybulletWorld, targets: np.ndarray) -> None:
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
            targetVelocities=[0.0 if i in sv.locked else ut[i] * sv.speed[i]
                              for i in sv.velocities],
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


def free_unactuated(world: PybulletWorld) -> None:
    """Switch off PyBullet's default motor on hinges without a servo (a joint's friction
    loss becomes a zero-speed motor of that force: PyBullet's joint friction)."""
    actuated = {a.joint for a in world.plan.actuators}
    for j, idx in zip(world.plan.hinges, world.bodies.hinge_index, strict=True):
        if j.name not in actuated:
            p.setJointMotorControl2(world.bodies.robot, idx, p.VELOCITY_CONTROL,
                                    targetVelocity=0.0, force=j.frictionloss,
                                    physicsClientId=world.client)


def step(world: PybulletWorld, n: int) -> None:
    """``n`` physics steps of the world's client."""
    c = world.client
    for _ in range(n):
        p.stepSimulation(physicsClientId=c)
