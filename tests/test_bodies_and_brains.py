"""Bodies and brains together (seed 002, 5.2.2; Sims 1994): creature DNA plus one CGP graph
run per joint, the joint-speed and tilt sensors it reads in both engines, joint variation,
the presets and the sweep against seed 001's wave motors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evobots.config import build_config
from evobots.genomes.body_brain import BodyBrainSpace
from evobots.genomes.cgp import CGPSpace
from evobots.genomes.creature import GENE_LENGTH, CreatureSpace
from evobots.keys import eval_keys
from evobots.problem import environment_for
from evobots.robots.creature import brain_wiring, creature_plan, sensed

SHORT = ["physics.seconds=2.0"]


def env(preset: str, *sets: str):
    return environment_for(build_config(preset, [*SHORT, *sets])[0])


@pytest.fixture(scope="module")
def space():
    return BodyBrainSpace(CreatureSpace(start_genes=4, max_genes=8, shrink_rate=0.5,
                                        grow_rate=0.5),
                          CGPSpace(8, 1, 1, 12, (2, 2, 2, 2, 0), mode="feed-forward"))


def test_a_genome_is_dna_then_a_graph_and_each_part_varies_by_its_own_operators(space):
    rng = np.random.default_rng(0)
    pop = space.sample(rng, 200)
    bodies, brains = space.parts(pop)
    assert pop.shape == (200, space.first.width + space.second.width)
    assert np.isnan(bodies).any() and not np.isnan(pop[:, space.cut:]).any()
    mutated = space.mutate_rate(rng, pop, 0.2)
    mb, mg = space.parts(mutated)
    same_nan = np.isnan(mb) == np.isnan(bodies)
    assert same_nan.all()  # padding stays padding
    assert (np.nan_to_num(mb) != np.nan_to_num(bodies)).any() and (mg != brains).any()
    assert np.array_equal(space.second.mutate(rng, mg, np.zeros(mg.shape, bool)), mg)
    # Redrawn brain genes are legal CGP genes: a valid graph decodes from every row.
    space.second.active(mg)
    # Exactly n point mutations, spread over both parts in proportion to their sizes.
    hits = np.zeros(2)
    for s in range(30):
        out = space.mutate_points(np.random.default_rng(s), pop, 40)
        ob, og = space.parts(out)
        hits += [(np.nan_to_num(ob) != np.nan_to_num(bodies)).sum(), (og != brains).sum()]
    values = space.gene_counts(pop).sum() * GENE_LENGTH
    expect = values / (values + 200 * space.second.width)
    assert hits.sum() <= 30 * 40 and abs(hits[0] / hits.sum() - expect) < 0.08


def test_crossover_keeps_each_childs_brain_with_the_body_it_starts_from(space):
    rng = np.random.default_rng(1)
    a, b = space.sample(rng, 50), space.sample(rng, 50)
    c1, c2 = space.crossover(rng, a, b, "one-point", 1.0)
    for child, front in ((c1, a), (c2, b)):
        assert np.array_equal(child[:, space.cut:], front[:, space.cut:])
        assert np.array_equal(child[:, :GENE_LENGTH], front[:, :GENE_LENGTH])  # its root
    assert not np.array_equal(np.nan_to_num(c1[:, :space.cut]), np.nan_to_num(a[:, :space.cut]))
    grown = space.vary(rng, a)
    assert np.array_equal(grown[:, space.cut:], a[:, space.cut:])
    assert (space.gene_counts(grown) != space.gene_counts(a)).any()
    row = a[3]
    assert np.array_equal(np.nan_to_num(space.from_json(space.to_json(row))),
                          np.nan_to_num(row))
    with pytest.raises(ValueError, match="second part has 3 genes"):
        space.from_json([space.to_json(row)[0], [1, 2, 3]])


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_a_brain_that_passes_its_wave_on_walks_exactly_as_the_wave_motors(engine):
    """The closed-loop path (sensors read, graph run per joint, every step) against the
    open-loop wave motors of the same bodies: bit for bit."""
    brain = env("creature-cgp-walk", f"physics.engine={engine}",
                "controller.output_scaling=clip")
    waves = env("creature-walk", f"physics.engine={engine}")
    pop = brain.initial_population(np.random.default_rng(3), 6)
    pop[:, -1] = 7  # the output gene reads input 7, the joint's wave motor
    keys = eval_keys(0, 0, 6)
    a = brain.evaluate(pop, keys)
    b = waves.evaluate(brain.dna(pop), keys)
    assert np.array_equal(a.fitness, b.fitness)
    assert len({i["links"] for i in a.info}) > 2 and max(a.fitness) > 0  # mixed bodies move
    # A brain that reads its sensors changes the walk.
    pop[:, -1] = 0  # the output reads the joint's own angle
    assert not np.array_equal(brain.evaluate(pop, keys).fitness, b.fitness)


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_tilt_and_joint_speed_sensors_read_the_pose_and_motion(engine):
    creature = env("creature-cgp-walk", f"physics.engine={engine}")
    genome = creature.initial_population(np.random.default_rng(11), 40)
    plans = [creature.body(g)[0] for g in genome]
    k = next(i for i, p in enumerate(plans) if len(p.actuators) >= 2)
    plan, motors, _ = creature.body(genome[k])
    world = creature.world(plan, creature.terrain(), genome[k])
    traj = creature.backend.simulate([world], creature.motors([motors]), 2.0)[0]
    names = [s.name for s in plan.control_sensors()]
    s = traj.sensors
    pitch, roll = s[:, names.index("root_pitch")], s[:, names.index("root_roll")]
    # The root's x and y axes' vertical components and its up axis's make a unit vector
    # (MuJoCo's sensors read the state at the start of the last physics step).
    assert np.allclose(pitch ** 2 + roll ** 2 + traj.up_z ** 2, 1.0, atol=5e-3)
    assert np.abs(pitch).max() > 0.05
    j = plan.actuators[0].joint
    angle, speed = s[:, names.index(f"{j}_angle")], s[:, names.index(f"{j}_speed")]
    joint, servo = plan.joint(j), plan.actuators[0]
    rate = np.gradient(angle * joint.half_range, traj.time)
    assert np.corrcoef(rate, np.clip(speed * servo.speed_limit, -servo.speed_limit,
                                     servo.speed_limit))[0, 1] > 0.8
    assert np.abs(speed).max() <= 1.0 and np.abs(speed).max() > 0.05


def test_the_wiring_names_each_joints_own_and_its_parents_sensors():
    rng = np.random.default_rng(2)
    for _ in range(20):
        dna = rng.random((5, GENE_LENGTH))
        plan = sensed(creature_plan(dna, mode="default")[0])
        names = [s.name for s in plan.control_sensors()]
        wiring = brain_wiring(plan)
        assert wiring.shape == (len(plan.actuators), 7)
        links = {lk.name: lk for lk in plan.links}
        for a, row in zip(plan.actuators, wiring, strict=True):
            assert names[row[0]] == f"{a.joint}_angle" and names[row[1]] == f"{a.joint}_speed"
            child = next(lk for lk in plan.links if lk.joint and lk.joint.name == a.joint)
            assert names[row[4]] == f"{child.name}_touch"
            assert (names[row[5]], names[row[6]]) == ("root_pitch", "root_roll")
            up = links[child.parent]
            while up.joint is not None and up.joint.kind != "hinge":
                up = links[up.parent]
            if up.joint is None:
                assert row[2] == row[3] == -1
            else:
                assert names[row[2]] == f"{up.joint.name}_angle"


def test_a_co_evolved_run_writes_its_body_and_its_brain(tmp_path):
    from evobots.cli import main

    out = tmp_path / "run"
    assert main(["run", "creature-cgp-climb", "--quick", "--out", str(out), "--quiet",
                 "--set", "run.video=false"]) == 0
    best = json.loads((out / "best.json").read_text())
    dna, brain = best["genome"]
    assert len(dna) == best["phenotype"]["genes"] and all(len(g) == 17 for g in dna)
    assert best["phenotype"]["brain"]["mode"] == "feed-forward"
    code = (out / "controller.c").read_text()
    assert "call it once per joint" in code and "in[7] wave" in code
    assert (out / "cgp.svg").exists() and (out / "dna.csv").exists()
    robot = json.loads((out / "robot.json").read_text())
    kinds = {s["kind"] for s in robot["sensors"]}
    assert {"joint_angle", "joint_speed", "touch", "tilt"} <= kinds or not robot["actuators"]
    assert main(["export", str(out), "--format", "c", "--out", str(tmp_path / "b.c")]) == 0


@pytest.mark.parametrize(("sets", "says"), [
    (["physics.mode=compat"], "a brain drives position servos"),
    (["controller.kind=sine"], "controller.kind = 'sine'"),
    # Its inputs are its joint's own readings: a choice of sensors would be ignored.
    (["controller.sensors=['touch']"], "(angle, speed, parent_angle, parent_speed, touch"),
])
def test_a_brain_refuses_what_it_cannot_drive_in_one_line(run_cli, tmp_path, sets, says):
    r = run_cli("run", "creature-cgp-climb", "--quick", "--out", str(tmp_path / "r"),
                *[a for s in sets for a in ("--set", s)])
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and says in r.stderr, r.stderr


def test_the_bodies_and_brains_sweep_compares_the_two_controllers(tmp_path):
    from .cli_helpers import quick_sweep_table

    out = tmp_path / "sw"
    heads, rows = quick_sweep_table("bodies-and-brains", out)
    assert heads[0] == "Controller" and [r[0] for r in rows] == ["waves", "brain"]
    brain = json.loads((out / "brain-01" / "best.json").read_text())
    waves = json.loads((out / "waves-01" / "best.json").read_text())
    assert "brain" in brain["phenotype"] and "brain" not in waves["phenotype"]
