"""The faster ways the backends evaluate creatures give the numbers of the slower ones.

- MuJoCo with several threads rolls groups of differently sized worlds out side by side:
  every trajectory equals the one-thread backend's, bit for bit.
- MuJoCo with several threads rolls each world out as soon as it is compiled, while the
  next ones compile: the same trajectories again, a body that cannot be built left out, a
  world given to two individuals simulated for both.
- MuJoCo simulation models leave out textures, materials and the sun: a world built with
  them settles and steps exactly as one without.
- PyBullet sets a creature's velocity motors in one ``setJointMotorControlArray`` command:
  a body so driven moves exactly as one driven joint by joint with ``setJointMotorControl2``.
"""

from __future__ import annotations

import numpy as np
import pytest

from evobots.controllers.creature_motors import WaveMotors
from evobots.genomes.creature import CreatureSpace
from evobots.robots.creature import Motors, creature_plan
from evobots.sim.backend import PhysicsOptions, Trajectory
from evobots.sim.mujoco import MujocoBackend
from evobots.sim.mujoco.build import build_spec
from evobots.sim.mujoco.world import compile_world
from evobots.sim.plan import BodyPlan
from evobots.sim.terrain import Terrain

#: The creature environment's compat physics (240 Hz, motors every 24 steps, gravity 10).
COMPAT = PhysicsOptions(timestep=1 / 240, control_dt=0.1, settle=0.0, gravity=10.0)
SECONDS = 1.0
FIELDS = ("time", "root_pos", "up_z", "foot_contact", "body_contact", "targets",
          "joint_speed", "root_speed")


def creatures(n: int, seed: int = 4) -> list[tuple[BodyPlan, Motors]]:
    """(plan, motors) of ``n`` random 3-gene creatures in compat mode."""
    rng = np.random.default_rng(seed)
    space = CreatureSpace(max_genes=12)
    out = []
    for _ in range(n):
        plan, motors, _ = creature_plan(space.genes(space.from_genes(rng.random((3, 17)))),
                                        mode="compat")
        out.append((plan, motors))
    return out


def assert_identical(a: Trajectory, b: Trajectory, what: str) -> None:
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape and np.array_equal(x, y), f"{what}: {f} differs"
    assert a.diverged == b.diverged


def test_groups_rolled_out_side_by_side_match_one_thread():
    bodies = creatures(6)
    one, two = MujocoBackend(threads=1), MujocoBackend(threads=2)
    try:
        worlds = [one.compile(plan, Terrain("flat"), COMPAT) for plan, _ in bodies]
        # Bodies of several sizes: more than one group, the path under test.
        assert len({w.signature for w in worlds}) > 1
        motors = WaveMotors.batch([m for _, m in bodies], COMPAT.control_dt)
        serial = one.simulate(worlds, motors, SECONDS)
        side_by_side = two.simulate(worlds, motors, SECONDS)
    finally:
        one.close()
        two.close()
    for i, (a, b) in enumerate(zip(serial, side_by_side, strict=True)):
        assert_identical(a, b, f"creature {i}")
    # The creatures really differ, so equal trajectories are not one trajectory repeated.
    assert not np.array_equal(serial[0].root_pos, serial[1].root_pos)


def test_worlds_rolled_out_while_the_next_compile_match_one_thread():
    bodies = creatures(6, seed=5)
    one, two = MujocoBackend(threads=1), MujocoBackend(threads=2)
    calls: list[int] = []

    def builder(i: int):
        def build():
            calls.append(i)
            if i == 2:
                raise ValueError("no body")
            return two.compile(bodies[i % 6][0], Terrain("flat"), COMPAT)
        return build

    try:
        worlds = [one.compile(plan, Terrain("flat"), COMPAT) for plan, _ in bodies]
        motors = WaveMotors.batch([m for _, m in bodies], COMPAT.control_dt)
        serial = one.simulate(worlds, motors, SECONDS)
        # Rows 6 and 7 repeat body 0 (an elite and its clone): one compiled world given
        # twice, rolled out on two threads at once.
        shared = two.compile(bodies[0][0], Terrain("flat"), COMPAT)
        builders = [builder(i) for i in range(6)] + [lambda: shared, lambda: shared]
        wide = WaveMotors.batch([m for _, m in bodies] + [bodies[0][1], bodies[0][1]],
                                COMPAT.control_dt)
        streamed = two.build_and_simulate(builders, wide, SECONDS)
        # The one-thread backend's own (serial) path gives the same, row for row.
        plain = one.build_and_simulate(builders, wide, SECONDS)
    finally:
        one.close()
        two.close()
    assert calls == [0, 1, 2, 3, 4, 5] * 2  # built in order, on the calling thread
    assert isinstance(streamed[2], ValueError) and isinstance(plain[2], ValueError)
    body = [0, 1, 2, 3, 4, 5, 0, 0]
    for i, r in enumerate(streamed):
        if i == 2:
            continue
        assert not isinstance(r, ValueError) and not isinstance(plain[i], ValueError)
        assert_identical(r[1], serial[body[i]], f"row {i}")
        assert_identical(plain[i][1], serial[body[i]], f"row {i}, one thread")
    assert not np.array_equal(serial[0].root_pos, serial[1].root_pos)


def test_a_model_without_visuals_simulates_as_one_with_them():
    (plan, motors), = creatures(1, seed=9)
    drawn = compile_world(plan, Terrain("flat"), COMPAT,
                          build_spec(plan, Terrain("flat"), COMPAT))
    bare = compile_world(plan, Terrain("flat"), COMPAT)
    assert drawn.model.ntex > 0 and bare.model.ntex == 0 and bare.model.nlight == 0
    assert np.array_equal(drawn.init_state, bare.init_state)
    backend = MujocoBackend(threads=1)
    try:
        ctrl = WaveMotors.batch([motors], COMPAT.control_dt)
        (a,) = backend.simulate(drawn, ctrl, SECONDS)
        (b,) = backend.simulate(bare, ctrl, SECONDS)
    finally:
        backend.close()
    assert_identical(a, b, "the creature")
    assert np.ptp(a.root_pos[:, 2]) > 0  # it fell and moved: there was physics to compare


def test_velocity_motors_set_at_once_move_the_body_as_one_by_one():
    pb = pytest.importorskip("pybullet")
    from evobots.sim.pybullet import compile_world as pb_compile
    from evobots.sim.pybullet.motors import apply_targets as _apply

    (plan, motors), = creatures(1, seed=11)
    targets = WaveMotors.batch([motors], COMPAT.control_dt).open_loop(
        np.arange(10) * COMPAT.control_dt)[0]
    a = pb_compile(plan, Terrain("flat"), COMPAT)
    b = pb_compile(plan, Terrain("flat"), COMPAT)
    assert a.servos.velocities and not a.servos.positions
    try:
        for u in targets:
            _apply(a, u)
            for i, t in enumerate(u[: b.servos.n].tolist()):
                pb.setJointMotorControl2(
                    b.bodies.robot, b.bodies.hinge_index[b.servos.joint[i]],
                    pb.VELOCITY_CONTROL, targetVelocity=t * b.servos.speed[i],
                    force=b.servos.torque[i], physicsClientId=b.client)
            for _ in range(COMPAT.substeps):
                pb.stepSimulation(physicsClientId=a.client)
                pb.stepSimulation(physicsClientId=b.client)
        pose_a = pb.getBasePositionAndOrientation(a.bodies.robot, physicsClientId=a.client)
        pose_b = pb.getBasePositionAndOrientation(b.bodies.robot, physicsClientId=b.client)
    finally:
        a.close()
        b.close()
    assert pose_a == pose_b
    # It fell and moved: there was physics to compare.
    assert a.start is not None and not np.allclose(pose_a[0], a.start.root_pos, atol=1e-3)


def test_one_subtree_contact_sensor_says_whether_any_link_touches_the_ground():
    import mujoco

    from evobots.sim.mujoco.world import settled_data

    backend = MujocoBackend(threads=1)
    dropped = PhysicsOptions(timestep=1 / 240, control_dt=0.1, settle=0.0, gravity=10.0)
    seen = set()
    try:
        for plan, _ in creatures(4, seed=11):
            world = backend.compile(plan, Terrain("flat", start_z=0.6), dropped)
            m = world.model
            assert len(world.index.body) == 1  # no feet: the whole body in one sensor
            d = settled_data(world)
            for _ in range(480):
                mujoco.mj_step(m, d)
                touching = any(
                    (m.geom_bodyid[c.geom1] == 0) != (m.geom_bodyid[c.geom2] == 0)
                    for c in d.contact[: d.ncon])
                assert (d.sensordata[world.index.body[0]] > 0.5) == touching
                seen.add(touching)
    finally:
        backend.close()
    assert seen == {True, False}  # in the air after the drop, then on the ground
