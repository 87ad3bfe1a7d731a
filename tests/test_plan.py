"""Body plans: inertia from geometry, JSON round trips, MJCF compilation, the quadruped's numbers.

Inertia is checked twice: against the textbook formulas, and against MuJoCo's own computation
from the same geoms (``inertiafromgeom``), which shares no code with ours.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from evobots.robots.quadruped import JOINTS, QuadrupedOptions, quadruped_plan
from evobots.sim.backend import PhysicsOptions
from evobots.sim.mujoco import compile_world
from evobots.sim.mujoco.build import build_spec
from evobots.sim.plan import Actuator, BodyPlan, Geom, Joint, Link, Sensor, axis_angle_quat
from evobots.sim.terrain import TerrainSpec

FLAT = TerrainSpec().build()
NO_SETTLE = PhysicsOptions(settle=0.0)


def test_primitive_inertia_matches_the_textbook_formulas():
    m = 2.0
    a, b, c = 0.3, 0.2, 0.1  # full box edges
    box = Geom("box", (a / 2, b / 2, c / 2)).inertia(m)
    assert np.diag(box) == pytest.approx([m * (b * b + c * c) / 12, m * (a * a + c * c) / 12,
                                          m * (a * a + b * b) / 12])
    r, half = 0.05, 0.2
    cyl = Geom("cylinder", (r, half)).inertia(m)
    assert np.diag(cyl) == pytest.approx([m * (3 * r * r + (2 * half) ** 2) / 12] * 2
                                         + [m * r * r / 2])
    assert np.diag(Geom("sphere", (r,)).inertia(m)) == pytest.approx([0.4 * m * r * r] * 3)
    # A capsule with a vanishing straight part is a sphere; with a vanishing radius a rod.
    assert np.diag(Geom("capsule", (r, 1e-9)).inertia(m)) == pytest.approx([0.4 * m * r * r] * 3)
    rod = Geom("capsule", (1e-6, half)).inertia(m)
    assert rod[0, 0] == pytest.approx(m * (2 * half) ** 2 / 12, rel=1e-4)
    assert Geom("box", (0.1, 0.2, 0.3)).volume == pytest.approx(0.048)
    assert Geom("capsule", (r, half)).volume == pytest.approx(
        math.pi * r * r * 2 * half + 4 / 3 * math.pi * r ** 3)


def mujoco_inertia(link: Link) -> tuple[float, np.ndarray, np.ndarray]:
    """MuJoCo's own (mass, com, principal moments) of the link's geoms at uniform density."""
    vol = sum(g.volume for g in link.geoms)
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b")
    body.add_freejoint()
    for g in link.geoms:
        size = list(g.size) + [0.0] * (3 - len(g.size))
        body.add_geom(type=getattr(mujoco.mjtGeom, f"mjGEOM_{g.kind.upper()}"), size=size,
                      pos=list(g.pos), quat=list(g.quat), density=link.mass / vol)
    m = spec.compile()
    return float(m.body_mass[1]), m.body_ipos[1].copy(), np.sort(m.body_inertia[1])


@pytest.mark.parametrize("link", [
    Link("box", 0.7, (Geom("box", (0.05, 0.03, 0.02)),)),
    Link("capsule", 0.2, (Geom("capsule", (0.01, 0.04), quat=axis_angle_quat((1, 1, 0), 0.7)),)),
    Link("cylinder", 0.3, (Geom("cylinder", (0.02, 0.05), pos=(0.01, 0.0, -0.03)),)),
    Link("compound", 1.1, (
        Geom("box", (0.05, 0.04, 0.01)),
        Geom("sphere", (0.02,), pos=(0.06, 0.0, 0.02)),
        Geom("capsule", (0.012, 0.03), pos=(-0.04, 0.02, -0.03),
             quat=axis_angle_quat((0, 1, 0), 1.1)),
    )),
], ids=lambda lk: lk.name)
def test_link_inertia_agrees_with_mujocos_own_computation(link):
    mass, com, moments = mujoco_inertia(link)
    ours_com, ours = link.mass_properties()
    assert mass == pytest.approx(link.mass)
    assert ours_com == pytest.approx(com, abs=1e-9)
    assert np.allclose(ours, ours.T)
    assert np.sort(np.linalg.eigvalsh(ours)) == pytest.approx(moments, rel=1e-6)


def test_compiled_quadruped_carries_the_plan_inertia_and_joints():
    plan = quadruped_plan()
    world = compile_world(plan, FLAT, NO_SETTLE)
    m = world.model
    assert m.nu == 9 and m.njnt == 10  # 9 hinges + the free joint
    assert m.body_subtreemass[m.body("torso").id] == pytest.approx(plan.total_mass)
    for lk in plan.links:
        b = m.body(lk.name).id
        com, inertia = lk.mass_properties()
        assert m.body_mass[b] == pytest.approx(lk.mass)
        assert m.body_ipos[b] == pytest.approx(com, abs=1e-12)
        assert np.sort(m.body_inertia[b]) == pytest.approx(np.sort(np.linalg.eigvalsh(inertia)))
    for a in plan.actuators:
        j = plan.joint(a.joint)
        jid = m.joint(j.name).id
        assert m.jnt_range[jid] == pytest.approx([j.lower, j.upper])
        act = m.actuator(a.name)
        assert act.forcerange == pytest.approx([-a.torque_limit, a.torque_limit])
        assert act.ctrlrange == pytest.approx([j.lower, j.upper])
        assert act.gainprm[0] == pytest.approx(a.kp)
        assert m.dof_damping[m.jnt_dofadr[jid]] == pytest.approx(a.torque_limit / a.speed_limit)


def test_exported_mjcf_loads_in_mujoco_and_has_the_same_model(tmp_path):
    from evobots.sim.mujoco import MujocoBackend

    plan = quadruped_plan(QuadrupedOptions(foot_friction_lateral=0.3))
    terrain = TerrainSpec(kind="stairs").build()
    text = MujocoBackend(threads=1).export(plan, terrain, NO_SETTLE, "mjcf")
    path = tmp_path / "q.xml"
    path.write_text(text)
    loaded = mujoco.MjModel.from_xml_path(str(path))
    direct = build_spec(plan, terrain, NO_SETTLE).compile()
    for attr in ("nq", "nu", "ngeom", "nsensor", "npair", "nkey"):
        assert getattr(loaded, attr) == getattr(direct, attr) + (attr == "nkey")
    # MJCF text keeps about 6 significant digits.
    for attr in ("body_mass", "body_inertia", "jnt_range", "pair_friction", "actuator_gainprm"):
        assert getattr(loaded, attr) == pytest.approx(getattr(direct, attr), rel=1e-5, abs=1e-9)
    assert loaded.key("settled").qpos[2] > 0.05  # standing, as after the settle period


def test_body_plans_round_trip_through_json():
    plan = quadruped_plan(QuadrupedOptions(foot_friction_lateral=0.4, mirror_front_knees=False))
    text = plan.to_json()
    back = BodyPlan.from_json(text)
    assert back == plan
    assert back.to_json() == text
    small = BodyPlan("one", (Link("a", 1.0, (Geom("sphere", (0.1,)),)),))
    assert BodyPlan.from_json(small.to_json(indent=None)) == small


def test_bad_plans_say_what_is_wrong():
    ball = (Geom("sphere", (0.1,)),)
    with pytest.raises(ValueError, match="box needs 3 positive sizes"):
        Geom("box", (0.1, 0.1))
    with pytest.raises(ValueError, match="lower"):
        Joint("j", (0, 1, 0), 0.5, -0.5)
    with pytest.raises(ValueError, match="needs a joint"):
        BodyPlan("p", (Link("a", 1.0, ball), Link("b", 1.0, ball, parent="a")))
    with pytest.raises(ValueError, match="parent 'c' must come before"):
        BodyPlan("p", (Link("a", 1.0, ball),
                       Link("b", 1.0, ball, parent="c", joint=Joint("j", (0, 1, 0), -1, 1))))
    with pytest.raises(ValueError, match="no joint 'x'"):
        BodyPlan("p", (Link("a", 1.0, ball),), actuators=(Actuator("s", "x", 1, 1, 1),))
    with pytest.raises(ValueError, match="no link 'x'"):
        BodyPlan("p", (Link("a", 1.0, ball),), sensors=(Sensor("t", "touch", "x"),))


def test_quadruped_has_the_thesis_layout():
    plan = quadruped_plan()
    assert tuple(a.joint for a in plan.actuators) == JOINTS and len(JOINTS) == 9
    assert all(a.torque_limit == 1.5 and a.speed_limit == 6.0 for a in plan.actuators)
    kinds = [s.kind for s in plan.control_sensors()]
    assert kinds == ["joint_angle"] * 8 + ["touch"] * 4 + ["range"] * 2
    assert "spine" not in {s.target for s in plan.control_sensors()}
    assert [s.name for s in plan.cheat_sensors()] == ["back"]
    left, right = (np.array(s.direction) for s in plan.control_sensors()[-2:])
    assert math.degrees(math.acos(left @ right)) == pytest.approx(30.0)
    assert 0.5 < plan.total_mass < 1.2  # a small 3-D printed robot with nine servos
    deg = {j.name: (round(math.degrees(j.lower)), round(math.degrees(j.upper)))
           for j in plan.joints}
    assert deg == {**{f"{leg}_hip": (-45, 45) for leg in ("FL", "FR", "RL", "RR")},
                   **{f"{leg}_knee": (0, 90) for leg in ("FL", "FR", "RL", "RR")},
                   "spine": (-30, 30)}
    # Mirrored knees: the front shins swing forwards, the rear ones backwards, so at the same
    # bend the front feet stand ahead of their hips and the rear feet behind theirs.
    frames = plan.world_frames({f"{leg}_knee": math.radians(60) for leg in ("FL", "RR")})
    foot = {lk: frames[lk][0] @ np.array([0.0, 0.0, -0.075]) + frames[lk][1]
            for lk in ("FL_shin", "RR_shin")}
    assert foot["FL_shin"][0] > 0.08 + 0.05 and foot["RR_shin"][0] < -0.08 - 0.05


def test_a_free_servo_turns_at_its_no_load_speed_and_holds_its_stall_torque():
    """Torque falls linearly from stall to zero at the no-load speed (back-EMF damping)."""
    plan = quadruped_plan()
    spec = build_spec(plan, FLAT, NO_SETTLE)
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.delete(spec.joint("torso_free"))  # weld the torso to the world, in mid-air
    spec.body("torso").pos = [0.0, 0.0, 1.0]
    m = spec.compile()
    d = mujoco.MjData(m)
    hip = m.joint("FL_hip")
    d.ctrl[m.actuator("FL_hip_servo").id] = hip.range[1]
    d.qpos[hip.qposadr[0]] = hip.range[0]
    speeds = []
    for _ in range(150):  # 0.3 s: the swing takes about 1.5 rad / 6 rad/s = 0.26 s
        mujoco.mj_step(m, d)
        speeds.append(d.qvel[hip.dofadr[0]])
    assert 5.5 < max(speeds) <= 6.0 + 1e-6
    assert d.qpos[hip.qposadr[0]] == pytest.approx(hip.range[1], abs=0.02)  # got there
    assert abs(d.actuator_force[m.actuator("FL_hip_servo").id]) <= 1.5 + 1e-9


def test_anisotropic_friction_acts_along_the_capsule_axis_only():
    """A sideways capsule pushed along its axis slides far on slippery friction_along; pushed
    across it rolls the same either way."""
    from evobots.sim.mujoco.world import settled_data
    from evobots.sim.terrain import Terrain

    sideways = axis_angle_quat((1.0, 0.0, 0.0), math.pi / 2)  # axis along y
    slid: dict[tuple[object, int], float] = {}
    for along in (None, 0.05):
        geom = Geom("capsule", (0.02, 0.05), quat=sideways, friction=0.9, friction_along=along)
        plan = BodyPlan("puck", (Link("puck", 0.2, (geom,)),))
        world = compile_world(plan, Terrain("flat"), PhysicsOptions(settle=0.2))
        for axis in (0, 1):
            d = settled_data(world)
            d.qvel[axis] = 1.0
            mujoco.mj_step(world.model, d, nstep=500)
            slid[along, axis] = float(d.qpos[axis])
    assert slid[None, 1] == pytest.approx(1.0 / (2 * 0.9 * 9.81), rel=0.05)  # v² / 2µg
    assert slid[0.05, 1] > 10 * slid[None, 1]
    assert slid[0.05, 0] == pytest.approx(slid[None, 0], rel=0.02)


def test_a_servo_holds_up_to_its_stall_torque_and_is_back_driven_beyond_it():
    """Against a steady load of 1.4 N·m the servo holds (deflected by 1.4 / kp); at 1.6 N·m it
    gives way at (1.6 - 1.5) / (stall / no-load speed) = 0.4 rad/s: the other end of the line."""
    plan = quadruped_plan()
    spec = build_spec(plan, FLAT, NO_SETTLE)
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.delete(spec.joint("torso_free"))
    spec.body("torso").pos = [0.0, 0.0, 1.0]
    m = spec.compile()
    hip = m.joint("FL_hip")
    for load, holds in ((1.4, True), (1.6, False)):
        d = mujoco.MjData(m)
        d.ctrl[m.actuator("FL_hip_servo").id] = 0.0
        d.qfrc_applied[hip.dofadr[0]] = load  # pushing towards the upper limit
        mujoco.mj_step(m, d, nstep=250)  # 0.5 s
        q, v = d.qpos[hip.qposadr[0]], d.qvel[hip.dofadr[0]]
        if holds:
            assert q == pytest.approx(load / 9.0, abs=0.005) and abs(v) < 0.01
        else:
            assert v == pytest.approx((load - 1.5) / 0.25, rel=0.1)


@pytest.mark.parametrize("mirror", [True, False], ids=["default", "same-way-knees"])
def test_standing_weight_is_shared_by_the_four_feet(mirror):
    """The default robot's front and rear feet each carry about a quarter of its weight; with
    all four knees bending the same way the front feet carry most of it."""
    plan = quadruped_plan(QuadrupedOptions(mirror_front_knees=mirror))
    from evobots.sim.mujoco.world import settled_data

    world = compile_world(plan, FLAT, PhysicsOptions())
    d = settled_data(world)
    touch = [i for i, k in enumerate(world.layout.kinds) if k == "touch"]
    load = d.sensordata[world.index.control[touch]]  # normal force (N) at FL, FR, RL, RR
    weight = plan.total_mass * 9.81
    assert load.sum() == pytest.approx(weight, rel=0.02)
    front, rear = load[:2].sum(), load[2:].sum()
    if mirror:
        assert front / weight == pytest.approx(0.5, abs=0.05)
    else:
        assert front / rear > 3
