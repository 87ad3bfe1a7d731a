"""Seed 001's compat creatures on MuJoCo carry PyBullet's numbers for the framework's URDF:
the sizes and mass as written, the inertia ``loadURDF`` computes, friction 0.25 and
PyBullet's link damping; default mode is left as it was.

The PyBullet facts are measured here with PyBullet itself (``getDynamicsInfo`` and one step
of a body loaded from :func:`evobots.robots.framework.framework_urdf`), then read back from
the compiled MjModel."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from evobots.genomes.creature import GENE_INDEX, GENE_LENGTH
from evobots.robots.creature import (
    COMPAT_DAMPING,
    COMPAT_FRICTION,
    COMPAT_MIN_MASS,
    COMPAT_MIN_SIZE,
    MIN_LENGTH,
    MIN_RADIUS,
    bullet_cylinder_inertia,
    creature_plan,
    decode_dna,
    expand_links,
)
from evobots.sim.backend import PhysicsOptions
from evobots.sim.mujoco.build import build_spec
from evobots.sim.plan import BodyPlan, Geom, Link
from evobots.sim.terrain import TerrainSpec

I = GENE_INDEX  # noqa: E741


def dna_with_tiny_links() -> np.ndarray:
    """Four genes, one with a 3 mm radius and 5 mm length (far below default's minimums)."""
    rng = np.random.default_rng(16)
    dna = rng.random((4, GENE_LENGTH))
    dna[:, I["link-recurrence"]] = 0.0
    dna[2, I["link-radius"]], dna[2, I["link-length"]] = 0.003, 0.005
    return dna


def compat_model(plan: BodyPlan, gravity: float = 10.0) -> mujoco.MjModel:
    terrain = TerrainSpec(kind="flat", start_z=2.5).build()
    return build_spec(plan, terrain, PhysicsOptions(timestep=1 / 240, control_dt=0.1,
                                                    gravity=gravity), visuals=False).compile()


def body_tensor(model: mujoco.MjModel, b: int) -> np.ndarray:
    """A body's inertia tensor in its own frame (MuJoCo stores principal moments and axes)."""
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, model.body_iquat[b])
    r = r.reshape(3, 3)
    return r @ np.diag(model.body_inertia[b]) @ r.T


def test_compat_links_keep_the_framework_sizes_mass_and_get_pybullet_inertia():
    dna = dna_with_tiny_links()
    plan, _, notes = creature_plan(dna, "compat")
    assert notes == []  # nothing raised: 3 mm and 5 mm are kept
    flat = decode_dna(dna)
    links, _ = expand_links(flat)
    model = compat_model(plan)
    for i, (lk, e) in enumerate(zip(plan.links, links, strict=True)):
        f = flat[e.gene]
        b = model.body(lk.name).id
        g = model.geom(lk.geoms[0].name).id
        # The framework's cylinder and its π r² l, bit for bit.
        assert model.geom_size[g][:2].tolist() == [f.radius, 0.5 * f.length]
        assert model.body_mass[b] == np.pi * (f.radius * f.radius) * f.length
        # PyBullet's inertia: the padded bounding box of the mesh cylinder.
        a, c = 2 * f.radius + 0.006, f.length + 0.006
        m = model.body_mass[b]
        want = np.diag([m / 12 * (a * a + c * c)] * 2 + [m / 12 * 2 * a * a])
        assert body_tensor(model, b) == pytest.approx(want, rel=1e-12, abs=1e-18), i
        assert model.body_ipos[b].tolist() == [0.0, 0.0, 0.0]
        assert model.geom_friction[g][0] == COMPAT_FRICTION == 0.25
    (tiny,) = [lk for lk, e in zip(plan.links, links, strict=True) if e.gene == 2]
    assert tiny.geoms[0].size == (0.003, 0.0025)


def test_compat_links_are_damped_as_bullet_damps_them():
    """The ellipsoid fluid model gives each link the linear half of Bullet's
    -m k (1 + |v|) v at its centre of mass, exactly (the quadratic half is left out); the
    torque is of the same order as Bullet's -k I ω."""
    plan, _, _ = creature_plan(dna_with_tiny_links()[:1], "compat")
    root = plan.root
    assert root.velocity_damping == COMPAT_DAMPING == 0.04
    model = compat_model(plan, gravity=0.0)
    assert model.opt.viscosity > 0 and model.opt.density == 0
    data = mujoco.MjData(model)
    for v in ([1.0, 0.0, 0.0], [0.3, -2.0, 4.0]):
        data.qvel[:] = 0.0
        data.qvel[:3] = v
        mujoco.mj_forward(model, data)
        v_ = np.array(v)
        want = -root.mass * 0.04 * v_
        assert data.qfrc_passive[:3] == pytest.approx(want, rel=1e-9)
    assert root.inertia is not None
    for axis in range(3):
        data.qvel[:] = 0.0
        data.qvel[3 + axis] = 2.0
        mujoco.mj_forward(model, data)
        bullet = root.inertia[axis] * 0.04 * 2.0
        assert 0.2 < -data.qfrc_passive[3 + axis] / bullet < 5.0


def test_exact_zero_sizes_are_raised_only_as_far_as_mujoco_needs():
    dna = np.full((1, GENE_LENGTH), 0.5)
    dna[0, I["link-radius"]] = dna[0, I["link-length"]] = 0.0
    plan, _, notes = creature_plan(dna, "compat")
    assert plan.root.geoms[0].size == (COMPAT_MIN_SIZE, COMPAT_MIN_SIZE / 2)
    assert plan.root.mass == COMPAT_MIN_MASS
    assert len(notes) == 3 and all("raised" in n for n in notes)
    model = compat_model(plan)  # compiles: MuJoCo accepts it
    assert model.body_mass[1] == COMPAT_MIN_MASS
    default, _, _ = creature_plan(dna, "default")
    assert min(default.root.geoms[0].size) >= min(MIN_RADIUS, MIN_LENGTH / 2)


def test_default_mode_is_unchanged():
    """Default plans carry no explicit inertia and no damping, so the MuJoCo model has the
    geometry's inertia, friction 0.5 and no fluid, as before."""
    plan, _, _ = creature_plan(dna_with_tiny_links(), "default")
    model = compat_model(plan)
    assert model.opt.viscosity == 0 and model.opt.density == 0
    for lk in plan.links:
        assert lk.inertia is None and lk.velocity_damping == 0.0
        (g,) = lk.geoms
        assert g.friction == 0.5 and min(g.size) >= min(MIN_RADIUS, MIN_LENGTH / 2)
        b = model.body(lk.name).id
        _, inertia = lk.mass_properties()
        assert inertia == pytest.approx(np.diag(np.diag(g.inertia(lk.mass))), abs=0)
        assert body_tensor(model, b) == pytest.approx(inertia, rel=1e-12, abs=1e-15)
        assert np.all(model.geom_fluid[model.geom(g.name).id] == 0)


def test_explicit_inertia_is_optional_in_plan_json():
    link = Link("a", 2.0, (Geom("cylinder", (0.1, 0.2)),), inertia=(0.1, 0.2, 0.3),
                velocity_damping=0.04)
    plan = BodyPlan("p", (link,))
    assert BodyPlan.from_json(plan.to_json()) == plan
    assert np.diag(link.mass_properties()[1]).tolist() == [0.1, 0.2, 0.3]
    # A robot.json written before these fields existed still loads, with the defaults.
    old = BodyPlan("p", (Link("a", 2.0, (Geom("box", (0.1, 0.1, 0.1)),)),)).to_dict()
    for lk in old["links"]:
        del lk["inertia"], lk["velocity_damping"]
    back = BodyPlan.from_dict(old)
    assert back.root.inertia is None and back.root.velocity_damping == 0.0
    with pytest.raises(ValueError, match="inertia"):
        Link("a", 1.0, (Geom("box", (1, 1, 1)),), inertia=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="velocity_damping"):
        Link("a", 1.0, (Geom("box", (1, 1, 1)),), velocity_damping=-1.0)


def test_pybullet_gives_the_framework_urdf_these_numbers(tmp_path):
    """What the compat plan claims about PyBullet, measured on the framework's own URDF
    loaded as it loads it (no flags): mass π r² l, the padded box inertia, friction 0.5
    on link and plane, damping k (1 + |v|) v per step with k = 0.04."""
    p = pytest.importorskip("pybullet")
    from evobots.robots.framework import framework_urdf

    dna = dna_with_tiny_links()
    path = tmp_path / "creature.urdf"
    path.write_text(framework_urdf(dna))
    plan, _, _ = creature_plan(dna, "compat")
    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, 0, physicsClientId=cid)
        shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        plane = p.createMultiBody(shape, shape, physicsClientId=cid)
        assert p.getDynamicsInfo(plane, -1, physicsClientId=cid)[1] == 0.5
        body = p.loadURDF(str(path), physicsClientId=cid)
        for j, lk in enumerate(plan.links):
            info = p.getDynamicsInfo(body, j - 1, physicsClientId=cid)
            assert info[0] == pytest.approx(lk.mass, rel=1e-12)
            assert info[1] == 0.5  # link friction; times the plane's 0.5
            assert lk.inertia is not None
            assert info[2] == pytest.approx(lk.inertia, rel=1e-6)
            r, half = lk.geoms[0].size
            assert lk.inertia == bullet_cylinder_inertia(r, 2 * half, lk.mass)
        for j in range(p.getNumJoints(body, physicsClientId=cid)):
            lower, upper = p.getJointInfo(body, j, physicsClientId=cid)[8:10]
            assert lower > upper  # swapped: no limit
        # Damping: one step of a one-link body, free in no gravity.
        one = tmp_path / "one.urdf"
        one.write_text(framework_urdf(dna[:1]))
        body = p.loadURDF(str(one), [20, 20, 20], physicsClientId=cid)
        v = 3.0
        p.resetBaseVelocity(body, [v, 0, 0], [0, 0, 0], physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        lin, _ = p.getBaseVelocity(body, physicsClientId=cid)
        assert lin[0] == pytest.approx(v * (1 - 0.04 * (1 + v) / 240), rel=1e-7)
    finally:
        p.disconnect(physicsClientId=cid)
    assert math.isclose(COMPAT_FRICTION, 0.5 * 0.5)
