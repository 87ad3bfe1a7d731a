"""Evolved sensor morphology (seed 002, 5.2.3): the rays' mounts and aims and the feet's
touch sensors as genes next to the brain, in the robot, its readings, robot.json, the
exported code and the sweep."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from evobots.config import build_config
from evobots.keys import eval_keys
from evobots.problem import environment_for
from evobots.robots.quadruped import RAYS, TOUCHES, SensorMorphology, quadruped_plan
from evobots.sim.sensors import SensorLayout

EVOLVED = ["physics.seconds=1.0", "sensor.evolve=true"]


def quadruped(*sets: str):
    return environment_for(build_config("quadruped-cgp-sensors", [*EVOLVED, *sets])[0])


def test_genes_place_the_rays_and_keep_or_drop_each_foots_touch_sensor():
    morph = SensorMorphology(levels=5)
    plan = quadruped_plan()
    genes = [0, 4, 2, 4] + [4, 0, 0, 0] + [1, 0, 1, 0]
    placed = morph.placed(plan, genes)
    left, right = (next(s for s in placed.sensors if s.name == r) for r in RAYS)
    assert left.pos[1] < 0 < left.pos[2] and right.pos[1] > 0 > right.pos[2]
    assert left.direction == pytest.approx((math.cos(math.radians(15)), 0.0,
                                            math.sin(math.radians(15))))
    assert right.direction[1] < 0 and right.direction[2] < 0  # right and down
    kept = [s.name for s in placed.sensors if s.name in TOUCHES]
    assert kept == ["FL_touch", "RL_touch"]
    assert "touch sensors on FL, RL only" in morph.describe(placed)
    assert morph.placed(plan, genes) == placed
    assert len(morph.alphabet) == 12 and SensorMorphology(touch=False).alphabet[-1] == 32


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_an_evolved_robot_reads_its_own_sensors_and_zero_for_those_it_lacks(engine):
    env = quadruped(f"physics.engine={engine}")
    pop = env.initial_population(np.random.default_rng(0), 2)
    cut = env.encoding.space.width
    # Robot 0: the left ray straight down from the top of the face; no touch sensors.
    # Robot 1: the left ray straight ahead; every foot's touch sensor.
    levels = env.settings.sensor.levels
    pitch_down = 0  # the low end of pitch_deg, -45 degrees
    pop[0, cut:] = [levels // 2, levels - 1, levels // 2, pitch_down, 0, 0, 0, 0,
                    0, 0, 0, 0]
    pop[1, cut:] = [levels // 2, levels // 2, levels // 2, round(45 / 60 * (levels - 1)),
                    0, 0, 0, 0, 1, 1, 1, 1]
    plans = [env.plan_of(g) for g in pop]
    assert [s.name for s in plans[0].sensors if s.name in TOUCHES] == []
    trajs = env.simulate(pop, eval_keys(0, 0, 2))
    names0 = SensorLayout.from_plan(plans[0]).names
    down = trajs[0].sensors[1:, names0.index("ray_left")] * 5.0  # metres (5 m range)
    ray = next(s for s in plans[0].sensors if s.name == "ray_left")
    assert ray.direction[2] == pytest.approx(-math.sin(math.radians(45)))
    # A ray 45 degrees down from a body ~0.1 m up hits the floor within ~0.1-0.3 m.
    assert 0.03 < np.median(down) < 0.4
    names1 = SensorLayout.from_plan(plans[1]).names
    ahead = trajs[1].sensors[1:, names1.index("ray_left")]
    assert np.median(ahead) == 1.0  # nothing ahead on flat ground within 5 m
    # What the controller is fed: the full layout, 0 where robot 0 has no touch sensor.
    ctrl = env.controller(pop).take(np.array([0]))
    seen: list[np.ndarray] = []

    class Spy:
        n, n_outputs, reads_sensors = 1, 9, True

        def __call__(self, t, sensors):
            seen.append(np.asarray(sensors))
            return np.zeros((1, 9))

    ctrl.inner = Spy()
    ctrl(0.0, np.ones((1, len(names0))))
    full = SensorLayout.from_plan(env.plan).names
    fed = seen[0][0]
    for k, name in enumerate(full):
        assert fed[k] == (0.0 if name in TOUCHES else 1.0), name


def test_an_evolved_run_shows_its_sensors_and_any_split_scores_each_robot_alike(tmp_path):
    from evobots.cli import main

    sets = [a for s in ["sensor.evolve=true", "run.video=false", "physics.seconds=0.5"]
            for a in ("--set", s)]
    run = tmp_path / "one"
    assert main(["run", "quadruped-cgp-sensors", "--quick", *sets, "--out", str(run),
                 "--quiet"]) == 0
    # Each robot is its genome's (its sensors compiled in), so a worker scoring any part
    # of a batch scores every robot as the whole batch does.
    env = quadruped("physics.seconds=0.5")
    pop = env.initial_population(np.random.default_rng(4), 4)
    keys = eval_keys(0, 1, 4)
    whole = env.evaluate(pop, keys)
    assert [i["displacement"] for i in env.evaluate(pop[2:], keys[2:]).info] == [
        i["displacement"] for i in whole.info[2:]]
    best = json.loads((run / "best.json").read_text())
    brain, genes = best["genome"]
    env = quadruped()
    assert len(genes) == len(env.settings.sensor.morphology().alphabet)
    robot = json.loads((run / "robot.json").read_text())
    placed = env.plan_of(env.space.from_json(best["genome"]))
    assert [s["name"] for s in robot["sensors"]] == [s.name for s in placed.sensors]
    rays = {s["name"]: s for s in robot["sensors"] if s["name"] in RAYS}
    assert {tuple(s.direction) for s in placed.sensors if s.name in RAYS} == {
        tuple(s["direction"]) for s in rays.values()}
    code = (run / "controller.c").read_text()
    assert "its sensors: ray_left at (" in code and best["phenotype"]["sensors"] in code
    from evobots.sim.replay import Replay

    # The video is drawn from the replay's plan: the evolved rays, where they are.
    assert Replay.load(run / "replay.npz").plan == placed


def test_evolved_sensors_that_no_controller_reads_are_refused_in_one_line(run_cli, tmp_path):
    r = run_cli("run", "quadruped-cgp-boxes", "--quick", "--set", "sensor.evolve=true",
                "--out", str(tmp_path / "r"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "sensor.evolve = true: controller.sensors = false" in r.stderr
    r = run_cli("run", "quadruped-cgp-sensors", "--quick", "--set", "sensor.yaw_deg=[50, 10]",
                "--out", str(tmp_path / "r"))
    assert r.returncode == 2 and "sensor.yaw_deg = [50.0, 10.0]" in r.stderr


def test_the_sensor_morphology_sweep_runs_fixed_against_evolved(tmp_path):
    from .cli_helpers import quick_sweep_table

    out = tmp_path / "sw"
    heads, rows = quick_sweep_table("thesis-sensor-morphology", out)
    assert heads[0] == "Sensors evolve" and [r[0] for r in rows] == ["False", "True"]
    evolved = json.loads((out / "True-01" / "best.json").read_text())
    assert "sensors" in evolved["phenotype"]
