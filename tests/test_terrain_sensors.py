"""Terrains (built, compiled, measured by MuJoCo's own ray casts); sensors in hand-made poses."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from evobots.config import build_config
from evobots.environments.quadruped import Quadruped
from evobots.robots.quadruped import quadruped_plan
from evobots.runs.experiment import build_environment
from evobots.sim.backend import PhysicsOptions
from evobots.sim.mujoco import compile_world
from evobots.sim.mujoco.world import settled_data
from evobots.sim.plan import axis_angle_quat
from evobots.sim.terrain import Box, Terrain, TerrainSpec

PLAN = quadruped_plan()
PHYS = PhysicsOptions(settle=0.3)


def height_at(model: mujoco.MjModel, data: mujoco.MjData, x: float, y: float) -> float:
    """Terrain height at (x, y): a ray cast straight down from 2 m, robot excluded."""
    geomid = np.zeros(1, dtype=np.int32)
    robot = model.body("torso").id
    dist = mujoco.mj_ray(model, data, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]),
                         None, 1, robot, geomid)
    return 2.0 - dist


def robot_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> set[str]:
    """Names of the world geoms the robot touches."""
    out = set()
    for c in data.contact[: data.ncon]:
        for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if model.geom_bodyid[a] == 0 and model.geom_bodyid[b] != 0:
                out.add(model.geom(a).name)
    return out


# ------------------------------------------------------------------------------ terrains
@pytest.mark.parametrize("tread", [0.2, 0.4], ids=["3.2.1", "4.7"])
def test_stairs_ring_has_five_steps_of_2_5_cm_from_1_m(tread):
    terrain = TerrainSpec(kind="stairs", tread=tread).build()
    world = compile_world(PLAN, terrain, PHYS)
    m, d = world.model, settled_data(world)
    for along in ((1, 0), (0, 1), (-1, 0), (0, -1)):
        def h(r: float, along: tuple[int, int] = along) -> float:
            return height_at(m, d, r * along[0], r * along[1])

        assert h(0.5) == pytest.approx(0.0, abs=1e-9)
        assert h(0.99) == pytest.approx(0.0, abs=1e-9)
        for k in range(5):
            assert h(1.0 + (k + 0.5) * tread) == pytest.approx(0.025 * (k + 1), abs=1e-9)
    # The ring is square: its corners are stepped too.
    assert height_at(m, d, 1.1, 1.1) == pytest.approx(0.025, abs=1e-9)
    assert robot_contacts(m, d) == {"floor"}


def test_room_is_walled_at_5_m_with_a_free_centre_and_random_boxes():
    spec = TerrainSpec(kind="room")
    a = spec.build(np.random.default_rng(1))
    b = spec.build(np.random.default_rng(2))
    boxes = [x for x in a.boxes if x.name.startswith("box")]
    walls = [x for x in a.boxes if x.name.startswith("wall")]
    assert len(boxes) == 20 and len(walls) == 4
    assert a != b and a == spec.build(np.random.default_rng(1))
    for box in boxes:
        reach = math.hypot(box.size[0], box.size[1])
        assert abs(box.pos[0]) + reach <= 2.5 + 1e-9 and abs(box.pos[1]) + reach <= 2.5 + 1e-9
        assert box.footprint_distance(0.0, 0.0) >= spec.free_radius
    assert a.clearance() >= spec.free_radius
    world = compile_world(PLAN, a, PHYS)
    m, d = world.model, settled_data(world)
    for x, y in ((2.55, 0.0), (-2.55, 1.0), (0.3, 2.55), (-1.0, -2.55)):
        assert height_at(m, d, x, y) == pytest.approx(0.3)  # the walls, 2.5 m from the start
    assert robot_contacts(m, d) == {"floor"}


def test_corridor_and_box_pile():
    spec = TerrainSpec(kind="corridor", boxes=12)
    corridor = spec.build(np.random.default_rng(3))
    boxes = [x for x in corridor.boxes if x.name.startswith("box")]
    assert len(boxes) == 12
    for box in boxes:
        assert abs(box.pos[1]) <= spec.width / 2 and -0.5 <= box.pos[0] <= spec.length
        assert box.footprint_distance(0.0, 0.0) >= spec.free_radius

    pile = TerrainSpec(kind="pile").build()
    assert pile == TerrainSpec(kind="pile").build()  # hand designed: no randomness
    for terrain in (corridor, pile):
        world = compile_world(PLAN, terrain, PHYS)
        m, d = world.model, settled_data(world)
        assert robot_contacts(m, d) == {"floor"}
        assert height_at(m, d, 1.0, 0.55) == pytest.approx(0.3)  # side wall
    world = compile_world(PLAN, pile, PHYS)
    m, d = world.model, settled_data(world)
    # Climbing: the floor of the corridor rises in steps of 3 cm towards its end.
    heights = [height_at(m, d, x, 0.0) for x in np.arange(4.55, 6.0, 0.3)]
    assert heights == pytest.approx([0.03, 0.06, 0.09, 0.12, 0.15])
    assert height_at(m, d, 5.75, -0.2) == pytest.approx(0.25)  # a loose crate on top
    assert height_at(m, d, 2.0, 0.0) == 0.0


def test_random_layout_once_per_run_or_per_individual():
    def terrains(layout: str, seed: int = 0) -> list[Terrain]:
        cfg, _ = build_config("quadruped-sine", ["terrain.kind='room'",
                                                 f"terrain.layout='{layout}'"], seed=seed)
        task = build_environment(cfg)
        assert isinstance(task, Quadruped)
        return [task.terrain(np.array([seed, g, i])) for g, i in ((1, 0), (1, 1), (2, 0))]

    run = terrains("run")
    assert run[0] == run[1] == run[2]
    assert terrains("run", seed=1)[0] != run[0]
    each = terrains("individual")
    assert each[0] != each[1] != each[2] != each[0]
    assert terrains("individual") == each  # a pure function of the key


# ------------------------------------------------------------------------------ sensors
def reading(world, data) -> dict[str, float]:
    values = world.layout.process(data.sensordata[world.index.control])
    return dict(zip(world.layout.names, values.tolist(), strict=True))


def test_feet_on_the_ground_read_1_and_a_lifted_foot_reads_0():
    world = compile_world(PLAN, Terrain("flat"), PHYS)
    m = world.model
    d = settled_data(world)
    r = reading(world, d)
    assert [r[f"{leg}_touch"] for leg in ("FL", "FR", "RL", "RR")] == [1.0] * 4
    assert r["ray_left"] == r["ray_right"] == 1.0  # nothing within 5 m on flat ground
    assert all(abs(r[f"{j}_angle"]) < 0.1 for j in ("FL_hip", "RR_knee"))  # mid-range pose

    knee = m.joint("FL_knee")
    d.qpos[knee.qposadr[0]] = knee.range[1]  # fold the front-left shin up, level with the knee
    mujoco.mj_forward(m, d)
    r = reading(world, d)
    assert (r["FL_touch"], r["FR_touch"], r["RL_touch"], r["RR_touch"]) == (0.0, 1.0, 1.0, 1.0)
    assert r["FL_knee_angle"] == pytest.approx(1.0)

    d.qpos[2] += 0.1  # the whole robot in the air
    mujoco.mj_forward(m, d)
    assert [reading(world, d)[f"{leg}_touch"] for leg in ("FL", "FR", "RL", "RR")] == [0.0] * 4


@pytest.mark.parametrize("side", ["both", "left"])
def test_a_box_1_m_ahead_reads_0_2_on_a_5_m_ray(side):
    probe = compile_world(PLAN, Terrain("flat"), PHYS)
    d0 = settled_data(probe)
    site = probe.model.site("site_ray_left").id
    origin, axis = d0.site_xpos[site].copy(), d0.site_xmat[site].reshape(3, 3)[:, 2].copy()
    face = origin[0] + 1.0
    # A wall 1 m ahead of the rays; "left" covers only y > 0.1, which the right ray never sees.
    y0, half_y = (0.0, 2.0) if side == "both" else (1.1, 1.0)
    wall = Box((face + 0.1, y0, 0.5), (0.1, half_y, 0.5), name="wall")
    world = compile_world(PLAN, Terrain("wall", (wall,)), PHYS)
    d = settled_data(world)
    r = reading(world, d)
    expected = (face - origin[0]) / axis[0] / 5.0  # 1 m / cos(15°) along the ray
    assert r["ray_left"] == pytest.approx(expected, abs=1e-4)
    assert r["ray_left"] == pytest.approx(0.2, abs=0.01)
    assert r["ray_right"] == (pytest.approx(expected, abs=1e-4) if side == "both" else 1.0)


def test_back_sensor_fires_upside_down_and_is_hidden_from_the_controller():
    world = compile_world(PLAN, Terrain("flat"), PHYS)
    m = world.model
    d = settled_data(world)
    assert d.sensordata[world.index.cheat].tolist() == [0.0]
    assert "back" not in world.layout.names and world.layout.size == 14

    mujoco.mj_resetData(m, d)
    d.qpos[3:7] = axis_angle_quat((1.0, 0.0, 0.0), math.pi)  # on its back, legs up
    d.qpos[2] = 0.037  # the cover (3.8 cm above the torso's centre) just touching the floor
    mujoco.mj_forward(m, d)
    assert d.sensordata[world.index.cheat][0] > 0
    assert reading(world, d)["FL_touch"] == 0.0
