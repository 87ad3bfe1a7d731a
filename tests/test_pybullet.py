"""The PyBullet backend: the plan's bodies, servos, terrains and readings, and URDF export.

Each test simulates at most a couple of seconds. The quadruped (seed 002's robot) must stand,
repeat itself exactly, and settle where MuJoCo settles it; the evolved-body features (seed
001's creatures: velocity servos on unlimited hinges, fixed joints, the mountain arena) each
get a small body of their own.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pb = pytest.importorskip("pybullet", reason="needs the pybullet extra")

import evobots.sim.pybullet.clients as pbmod  # noqa: E402
from evobots.controllers.base import Constant, Controller, Schedule  # noqa: E402
from evobots.robots.quadruped import QuadrupedOptions, quadruped_plan  # noqa: E402
from evobots.sim.backend import PhysicsOptions, Trajectory, get_backend  # noqa: E402
from evobots.sim.plan import (  # noqa: E402
    Actuator,
    BodyPlan,
    Geom,
    Joint,
    Link,
    Sensor,
    quat_to_mat,
)
from evobots.sim.pybullet import PybulletBackend, PybulletWorld  # noqa: E402
from evobots.sim.terrain import Box, Terrain, TerrainSpec  # noqa: E402
from evobots.sim.urdf import plan_to_urdf  # noqa: E402

FIELDS = ("time", "root_pos", "up_z", "foot_contact", "body_contact", "cheat", "targets",
          "joint_speed", "root_speed", "sensors")


@pytest.fixture(scope="module")
def backend() -> PybulletBackend:
    b = get_backend("pybullet")
    assert isinstance(b, PybulletBackend)
    return b


@pytest.fixture(scope="module")
def quadruped(backend: PybulletBackend) -> PybulletWorld:
    return backend.compile(quadruped_plan(), Terrain("flat"), PhysicsOptions())


def gait(n: int = 1) -> Schedule:
    """A trot-like sine on every servo of the quadruped."""
    phase = np.linspace(0, 1, 9, endpoint=False)
    return Schedule(lambda t: 0.7 * np.sin(2 * np.pi * (1.2 * t + phase)), 9, n)


def assert_same(a: Trajectory, b: Trajectory) -> None:
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        assert x.shape == y.shape, f
        assert np.array_equal(x, y), f"{f} differs"
    assert a.diverged == b.diverged


def wheel_plan(mode: str = "velocity", kp: float = 1.0) -> BodyPlan:
    """A heavy box with a wheel on an unlimited hinge (a velocity servo) and an arm welded
    on at an angle: seed 001's joint kinds."""
    base = Link("base", 5.0, (Geom("box", (0.2, 0.15, 0.05)),))
    wheel = Link("wheel", 0.2, (Geom("cylinder", (0.05, 0.01)),), parent="base",
                 pos=(0.0, 0.22, 0.05), quat=(math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0),
                 joint=Joint("spin", (0.0, 0.0, 1.0), -math.pi, math.pi, limited=False))
    arm = Link("arm", 0.3, (Geom("capsule", (0.02, 0.1), (0.0, 0.0, 0.1)),), parent="base",
               pos=(0.15, 0.0, 0.05), quat=(math.cos(0.3), 0.0, math.sin(0.3), 0.0),
               joint=Joint("weld", (1.0, 0.0, 0.0), -1.0, 1.0, kind="fixed"))
    return BodyPlan("wheel", (base, wheel, arm),
                    (Actuator("motor", "spin", kp=kp, torque_limit=5.0, speed_limit=2.0,
                              mode=mode),),  # type: ignore[arg-type]
                    (Sensor("spin_angle", "joint_angle", "spin"),
                     Sensor("weld_angle", "joint_angle", "weld")))



def _drain_pool() -> None:
    """Disconnect every idle pooled client, so the next compile opens a new one."""
    while pbmod._IDLE:
        pb.disconnect(physicsClientId=pbmod._IDLE.pop())


def test_a_reused_client_steps_exactly_as_a_new_one(backend):
    """A closed world's client goes back to the pool; a world compiled in it, even after a
    different world (other terrain, time step, iterations, self-collision) used it, gives
    the trajectory and replay poses a new client gives, bit for bit."""
    _drain_pool()
    plan, terrain, physics = quadruped_plan(), Terrain("flat"), PhysicsOptions(settle=0.2)
    fresh = backend.compile(plan, terrain, physics)
    (a,) = backend.simulate(fresh, gait(), 0.5)
    poses_a, _ = backend.record(fresh, gait(), 0.5, fps=20)
    client = fresh.client
    fresh.close()
    assert pbmod._IDLE == [client]
    mountain = TerrainSpec(kind="mountain", rocks=3).build(np.random.default_rng(0))
    other = backend.compile(wheel_plan(), mountain,
                            PhysicsOptions(timestep=0.001, iterations=20, settle=0.1,
                                           self_collision=True, gravity=5.0))
    assert other.client == client and not pbmod._IDLE
    backend.simulate(other, Constant(np.ones((1, 1))), 0.3)
    del other  # garbage collected: its client goes back to the pool too
    assert pbmod._IDLE == [client]
    reused = backend.compile(plan, terrain, physics)
    assert reused.client == client
    (b,) = backend.simulate(reused, gait(), 0.5)
    poses_b, _ = backend.record(reused, gait(), 0.5, fps=20)
    assert_same(a, b)
    assert np.array_equal(poses_a.pos, poses_b.pos)
    assert np.array_equal(poses_a.quat, poses_b.quat)
    assert reused.start is not None and fresh.start is not None
    assert np.array_equal(reused.start.root_pos, fresh.start.root_pos)
    reused.close()


def test_the_pool_keeps_at_most_pool_size_clients(backend, monkeypatch):
    monkeypatch.setattr(pbmod, "POOL_SIZE", 3)  # the rule, without dozens of idle clients
    _drain_pool()
    worlds = [backend.compile(wheel_plan(), Terrain("flat"), PhysicsOptions(settle=0.02))
              for _ in range(pbmod.POOL_SIZE + 2)]
    clients = [w.client for w in worlds]
    assert len(set(clients)) == len(clients)
    for w in worlds:
        w.close()
    assert len(pbmod._IDLE) == pbmod.POOL_SIZE
    assert sum(pb.isConnected(physicsClientId=c) for c in clients) == pbmod.POOL_SIZE
    _drain_pool()

# --------------------------------------------------------------------------- quadruped
def test_the_quadruped_stands_under_a_constant_controller(backend, quadruped):
    start = quadruped.start
    assert start is not None and not quadruped.unstable_start
    (tr,) = backend.simulate(quadruped, Constant(np.zeros((1, 9))), 1.5)
    assert tr.root_pos.shape == (76, 3) and tr.targets.shape == (75, 9)
    assert np.abs(tr.root_pos[:, 2] - start.root_pos[2]).max() < 0.005
    assert 0.11 < start.root_pos[2] < 0.14
    assert tr.up_z.min() > 0.99 and tr.foot_contact.all() and not tr.body_contact.any()
    assert not tr.cheat.any() and not tr.diverged
    # Angles at mid-range (0), feet touching (1), nothing within the rays' 5 m (1).
    assert np.allclose(tr.sensors[-1], [0] * 8 + [1] * 6, atol=0.01)


def test_the_same_controller_gives_the_same_trajectory(backend, quadruped):
    a, b = backend.simulate(quadruped, gait(2), 1.0)
    c = backend.simulate(quadruped, gait(1), 1.0)[0]
    assert_same(a, b)
    assert_same(a, c)
    assert np.linalg.norm(a.root_pos[-1] - a.root_pos[0]) > 0.005  # it did move


def test_a_batch_wider_than_the_body_uses_its_first_columns(backend, quadruped):
    wide = np.zeros((1, 12))
    wide[0, :9] = 0.3
    wide[0, 9:] = 5.0  # padding for other bodies' joints: ignored here
    (a,) = backend.simulate(quadruped, Constant(wide), 0.5)
    (b,) = backend.simulate(quadruped, Constant(wide[:, :9]), 0.5)
    assert a.targets.shape == (25, 9)
    assert_same(a, b)


def test_record_replays_the_simulated_physics(backend, quadruped):
    (sim,) = backend.simulate(quadruped, gait(), 1.0)
    poses, rec = backend.record(quadruped, gait(), 1.0, fps=30)
    assert_same(sim, rec)
    plan = quadruped.plan
    assert poses.pos.shape == (30, len(plan.links), 3)
    assert poses.quat.shape == (30, len(plan.links), 4)
    assert np.allclose(np.linalg.norm(poses.quat, axis=2), 1.0)
    assert np.allclose(poses.pos[0, 0], rec.root_pos[0])
    # The front thighs' frames hang on the root frame alone: where the plan puts them.
    for f in (0, len(poses.pos) - 1):
        r0 = quat_to_mat(poses.quat[f, 0])
        for name in ("FL_thigh", "FR_thigh"):
            i = [lk.name for lk in plan.links].index(name)
            expect = poses.pos[f, 0] + r0 @ np.asarray(plan.link(name).pos)
            assert np.allclose(poses.pos[f, i], expect, atol=1e-6), name


def test_the_rays_see_a_wall_through_their_own_link(backend):
    plan = quadruped_plan()
    # A third ray from inside the torso's shell: it must pass through its own link.
    inner = Sensor("ray_inner", "range", "torso", pos=(0.05, 0.0, 0.0),
                   direction=(1.0, 0.0, 0.0))
    plan = dataclasses.replace(plan, sensors=(*plan.sensors[:-1], inner, plan.sensors[-1]))
    wall = Terrain("wall", (Box((1.1, 0.0, 0.25), (0.1, 2.0, 0.25)),))
    w = backend.compile(plan, wall, PhysicsOptions(settle=0.2))
    (tr,) = backend.simulate(w, Constant(np.zeros((1, 9))), 0.1)
    front = 0.005 + 2 * 0.045 + 0.002  # the rays' origin on the front face
    x0 = float(tr.root_pos[0, 0])
    side = (1.0 - x0 - front) / math.cos(math.radians(15)) / 5.0
    assert tr.sensors[0, 12:14] == pytest.approx([side, side], abs=2e-3)
    assert tr.sensors[0, 14] == pytest.approx((1.0 - x0 - 0.05) / 5.0, abs=2e-3)


# --------------------------------------------------------------------------- joints
def test_a_velocity_servo_spins_an_unlimited_hinge(backend):
    w = backend.compile(wheel_plan(), Terrain("flat"), PhysicsOptions(settle=0.2))
    (tr,) = backend.simulate(w, Constant(np.ones((1, 1))), 2.0)
    # 2 rad/s for 2 s: past a half turn, which a limited ±π hinge could not reach.
    angle = tr.sensors[:, 0] * math.pi
    assert angle[-1] == pytest.approx(4.0, abs=0.1)
    assert np.all(np.diff(angle[1:]) > 0)
    assert tr.joint_speed[5:] == pytest.approx(2.0, abs=0.02)
    (back,) = backend.simulate(w, Constant(-0.5 * np.ones((1, 1))), 1.0)
    assert back.sensors[-1, 0] * math.pi == pytest.approx(-1.0, abs=0.05)


def test_a_position_servo_turns_at_most_its_speed_limit(backend):
    w = backend.compile(wheel_plan("position", kp=50.0), Terrain("flat"),
                        PhysicsOptions(settle=0.2))
    (tr,) = backend.simulate(w, Constant(np.ones((1, 1))), 2.0)
    # From 0 to π at no more than 2 rad/s, then held there.
    assert tr.joint_speed.max() <= 2.0 * 1.001  # (the base rocks a little)
    assert tr.sensors[-1, 0] == pytest.approx(1.0, abs=0.01)


def test_a_fixed_joint_holds(backend):
    w = backend.compile(wheel_plan(), Terrain("flat"), PhysicsOptions(settle=0.2))
    poses, tr = backend.record(w, Constant(np.ones((1, 1))), 1.0, fps=20)
    assert not tr.sensors[:, 1].any()  # a fixed joint's angle reads 0
    plan = w.plan
    arm = plan.link("arm")
    for f in range(len(poses.pos)):
        r = quat_to_mat(poses.quat[f, 0])
        assert np.allclose(poses.pos[f, 2], poses.pos[f, 0] + r @ np.asarray(arm.pos),
                           atol=1e-6)
        assert np.allclose(quat_to_mat(poses.quat[f, 2]), r @ quat_to_mat(arm.quat),
                           atol=1e-6)


def test_self_collision_is_off_unless_asked_for(backend):
    base = Link("base", 1.0, (Geom("box", (0.1, 0.1, 0.05)),))
    arms = tuple(Link(n, 0.1, (Geom("box", (0.05, 0.02, 0.02), (0.05, 0.0, 0.0)),),
                      parent="base", pos=(x, 0.0, 0.1),
                      joint=Joint(f"j{n}", (0.0, 0.0, 1.0), -1.0, 1.0))
                 for n, x in (("a", 0.10), ("b", 0.12)))  # the two arms overlap
    plan = BodyPlan("overlap", (base, *arms))
    for on in (False, True):
        w = backend.compile(plan, Terrain("flat"),
                            PhysicsOptions(self_collision=on, settle=0.01, gravity=0.0))
        r = w.bodies.robot
        pairs = {(c[3], c[4]) for c in pb.getContactPoints(r, r, physicsClientId=w.client)}
        assert bool(pairs) == on
        assert all(-1 not in pair for pair in pairs)  # never an arm with its parent


# --------------------------------------------------------------------------- terrain
def test_the_mountain_surface_is_where_height_at_says(backend):
    terrain = TerrainSpec(kind="mountain", rocks=6).build(np.random.default_rng(0))
    hf = terrain.heightfield
    assert hf is not None and len(terrain.boxes) > 4
    w = backend.compile(quadruped_plan(), terrain, PhysicsOptions(settle=0.05))
    rng = np.random.default_rng(1)
    rocks = np.array([b.pos[:2] for b in terrain.boxes if b.name.startswith("rock")])
    xy = np.vstack([rng.uniform(-4.9, 4.9, (30, 2)), [[0.0, 0.0], [2.05, -1.0]], rocks,
                    rocks + [0.03, -0.02]])
    hits = pb.rayTestBatch([[x, y, 10.0] for x, y in xy], [[x, y, -1.0] for x, y in xy],
                           physicsClientId=w.client)
    assert all(h[0] in w.bodies.terrain for h in hits)
    assert sum(h[0] == w.bodies.terrain[-1] for h in hits) >= 30  # the height field's body
    z = np.array([h[3][2] for h in hits])
    # Height field samples and yawed rocks alike: the surface ground_height describes.
    assert np.abs(z - terrain.ground_height(xy[:, 0], xy[:, 1])).max() < 0.01
    assert z[30] == pytest.approx(hf.top, abs=1e-3)
    # The robot starts at the arena's start, above the slope there.
    start = w.start
    assert start is not None
    assert np.allclose(start.root_pos[:2], terrain.start, atol=0.05)
    assert start.root_pos[2] > float(terrain.ground_height(*terrain.start))


def test_drops_settle_where_mujoco_settles_them(backend):
    from evobots.sim.mujoco import MujocoBackend

    cube = BodyPlan("cube", (Link("cube", 1.0, (Geom("box", (0.05, 0.05, 0.05)),)),))
    mj = MujocoBackend(threads=1)
    try:
        for plan in (quadruped_plan(), cube):
            heights = []
            for b in (backend, mj):
                w = b.compile(plan, Terrain("flat"), PhysicsOptions(settle=0.3))
                nu = len(plan.actuators)
                (tr,) = b.simulate(w, Constant(np.zeros((1, max(nu, 1)))), 0.5)
                heights.append(tr.root_pos[-1, 2])
            assert heights[0] == pytest.approx(heights[1], abs=0.01), plan.name
    finally:
        mj.close()


# --------------------------------------------------------------------------- URDF
@pytest.mark.parametrize("plan", [quadruped_plan(), wheel_plan()], ids=["quadruped", "wheel"])
def test_the_urdf_export_loads_in_pybullet(backend, plan, tmp_path):
    text = backend.export(plan, Terrain("flat"), PhysicsOptions(), "urdf")
    assert text == plan_to_urdf(plan)
    path = tmp_path / f"{plan.name}.urdf"
    path.write_text(text)
    client = pb.connect(pb.DIRECT)
    try:
        robot = pb.loadURDF(str(path), flags=pb.URDF_USE_INERTIA_FROM_FILE,
                            physicsClientId=client)
        n = pb.getNumJoints(robot, physicsClientId=client)
        assert n + 1 == len(plan.links)
        mass = sum(pb.getDynamicsInfo(robot, i, physicsClientId=client)[0]
                   for i in range(-1, n))
        assert mass == pytest.approx(plan.total_mass, rel=1e-9)
        # Each link's inertia is the plan's: the same principal moments.
        index = {pb.getJointInfo(robot, i, physicsClientId=client)[12].decode(): i
                 for i in range(n)}
        index[plan.root.name] = -1
        for lk in plan.links:
            got = pb.getDynamicsInfo(robot, index[lk.name], physicsClientId=client)[2]
            assert np.sort(got) == pytest.approx(np.linalg.eigvalsh(lk.mass_properties()[1]),
                                                 rel=1e-6), lk.name
        infos = {pb.getJointInfo(robot, i, physicsClientId=client)[1].decode():
                 pb.getJointInfo(robot, i, physicsClientId=client) for i in range(n)}
        for j in plan.joints:
            info = infos[j.name]
            if j.kind == "fixed":
                assert info[2] == pb.JOINT_FIXED
                continue
            assert info[2] == pb.JOINT_REVOLUTE
            if j.limited:
                assert (info[8], info[9]) == pytest.approx((j.lower, j.upper))
            else:
                assert info[8] > info[9]  # PyBullet's mark of no limit
            # PyBullet gives the axis in the child's inertial frame: turn it into the link's.
            orn = pb.getDynamicsInfo(robot, info[0], physicsClientId=client)[4]
            rot = np.reshape(pb.getMatrixFromQuaternion(orn), (3, 3))
            assert np.allclose(rot @ info[13], np.asarray(j.axis) / np.linalg.norm(j.axis))
    finally:
        pb.disconnect(client)


def test_export_refuses_other_formats(backend):
    with pytest.raises(ValueError, match="urdf"):
        backend.export(quadruped_plan(), Terrain("flat"), PhysicsOptions(), "mjcf")


def test_a_closed_loop_controller_reads_the_sensors(backend, quadruped):
    class Echo(Controller):
        """Sends each hip the reading of its foot's touch sensor."""

        seen: list[np.ndarray]

        def __init__(self) -> None:
            self.seen = []

        @property
        def n(self) -> int:
            return 1

        @property
        def n_outputs(self) -> int:
            return 9

        def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
            self.seen.append(sensors.copy())
            out = np.zeros((1, 9))
            out[0, [0, 2, 4, 6]] = 0.2 * sensors[0, 8:12]
            return out

        def take(self, rows: np.ndarray) -> Echo:
            return self

    echo = Echo()
    (tr,) = backend.simulate(quadruped, echo, 0.5)
    assert len(echo.seen) == 25
    assert np.array_equal(np.vstack(echo.seen), tr.sensors[:-1])
    assert np.allclose(tr.targets[:, 0], 0.2)


def test_an_exploding_settle_makes_every_individual_unstable_without_raising(backend):
    wild = quadruped_plan(QuadrupedOptions(stall_torque=1e6, no_load_speed=1e4, kp=1e7))
    w = backend.compile(wild, Terrain("flat"), PhysicsOptions(settle=0.3))
    assert w.unstable_start
    trs = backend.simulate(w, gait(2), 0.3)
    assert all(t.diverged for t in trs)
    assert all(np.isfinite(t.root_pos).all() for t in trs)


def test_a_quadruped_preset_evolves_on_pybullet_and_repeats(tmp_path):
    """``physics.engine = "pybullet"`` on a quadruped preset: the same run twice is the same
    history, and its gaits score as the backend scores them."""
    from evobots.config import build_config
    from evobots.runs.experiment import Experiment

    sets = ["physics.engine=pybullet", "optimizer.population=4", "optimizer.generations=2",
            "physics.seconds=0.5"]
    config, _ = build_config("quadruped-cgp-sensors", sets, seed=2)
    runs = [Experiment.assemble(config).evolve() for _ in range(2)]
    strip = [[{k: v for k, v in row.items() if k != "wall_s"} for row in r] for r in runs]
    assert strip[0] == strip[1] and len(strip[0]) == 2
    exp = Experiment.assemble(config)
    assert type(exp.environment.backend).__name__ == "PybulletBackend"
