"""Robustness to the reality gap (seed 001, 6.2; Jakobi's noise): perturbed robots as data,
imperfect servos and sensors, domain randomisation in training, and evobots robustness."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evobots.config import build_config
from evobots.controllers.base import Constant, Schedule
from evobots.keys import eval_keys
from evobots.problem import environment_for
from evobots.robots.quadruped import quadruped_plan
from evobots.sim import reality_gap as gap_mod
from evobots.sim.reality_gap import Gap, ImperfectServos


def test_a_perturbed_plan_scales_masses_frictions_and_torques_within_the_gap():
    plan = quadruped_plan()
    rng = np.random.default_rng(0)
    p = gap_mod.draw(Gap(mass=0.1, friction=0.2, strength=0.3), plan, rng)
    hurt = gap_mod.apply(plan, p)
    ratio = np.array([b.mass / a.mass for a, b in zip(plan.links, hurt.links, strict=True)])
    assert (np.abs(ratio - 1) <= 0.1).all() and ratio.std() > 0  # each link its own
    torque = np.array([b.torque_limit / a.torque_limit
                       for a, b in zip(plan.actuators, hurt.actuators, strict=True)])
    assert (np.abs(torque - 1) <= 0.3).all() and torque.std() > 0
    frictions = {b.friction / a.friction for la, lb in zip(plan.links, hurt.links, strict=True)
                 for a, b in zip(la.geoms, lb.geoms, strict=True)}
    assert len({round(f, 12) for f in frictions}) == 1  # one ground
    assert abs(frictions.pop() - 1) <= 0.2
    same = gap_mod.apply(plan, gap_mod.draw(Gap(), plan, rng))
    assert same == plan


def test_latency_delays_the_targets_and_the_dead_band_holds_small_moves():
    times = np.arange(6) * 0.02
    ramp = Schedule(lambda t: [t * 10, 0.5], 2, n=1)
    late = ImperfectServos(ramp, Gap(latency=2), [np.random.default_rng(0)])
    seq = late.open_loop(times)[0]
    assert np.allclose(seq[:2], 0) and np.allclose(seq[2:, 0], ramp.open_loop(times)[0, :4, 0])
    # A target closer than the dead band (2% of the range here) to the held one is ignored.
    steps = Schedule(lambda t: [0.01 * round(t / 0.02), 0.0], 2, n=1)
    banded = ImperfectServos(steps, Gap(dead_band=0.02), [np.random.default_rng(0)])
    held = banded.open_loop(np.arange(12) * 0.02)[0, :, 0]
    assert held[0] == 0 and held[4] == 0 and held[5] == pytest.approx(0.05)


def test_sensor_noise_is_each_rows_own():
    class Echo(Constant):
        reads_sensors = True

        def __call__(self, t, sensors):
            return np.asarray(sensors)[:, :2]

    rngs = [np.random.default_rng(s) for s in (1, 2, 3)]
    noisy = ImperfectServos(Echo(np.zeros((3, 2))), Gap(sensor_noise=0.1), rngs)
    out = noisy(0.0, np.zeros((3, 4)))
    assert out.std() > 0.02 and not np.allclose(out[0], out[1])
    alone = ImperfectServos(Echo(np.zeros((1, 2))), Gap(sensor_noise=0.1),
                            [np.random.default_rng(2)])
    assert np.array_equal(alone(0.0, np.zeros((1, 4)))[0], out[1])


def test_training_across_the_gap_draws_each_individuals_robot_from_its_key():
    sets = ["physics.seconds=1.0"]
    train = environment_for(build_config("quadruped-sine", [*sets, "robustness.mode=train"])[0])
    nominal = environment_for(build_config("quadruped-sine", sets)[0])
    genome = train.space.sample(np.random.default_rng(4), 1).repeat(4, axis=0)
    keys = eval_keys(0, 3, 4)
    f = train.evaluate(genome, keys).fitness
    assert len(set(f.round(9))) == 4  # four robots, four draws
    assert not np.allclose(f, nominal.evaluate(genome, keys).fitness)
    # Any split of the batch scores each individual the same: its draw is its key's.
    assert np.array_equal(train.evaluate(genome[2:], keys[2:]).fitness, f[2:])


def test_several_draws_a_walk_score_the_mean_of_as_many_robots():
    sets = ["physics.seconds=1.0", "robustness.mode=train"]
    one = environment_for(build_config("quadruped-sine", sets)[0])
    three = environment_for(build_config("quadruped-sine", [*sets, "robustness.draws=3"])[0])
    genome = one.space.sample(np.random.default_rng(5), 2)
    keys = eval_keys(0, 1, 2)
    each = np.stack([one._scored(one.simulate(genome, keys, draws=[d, d])).fitness
                     for d in range(3)], axis=1)
    res = three.evaluate(genome, keys)
    assert np.allclose(res.fitness, each.mean(axis=1))
    assert np.array_equal(each[:, 0], one.evaluate(genome, keys).fitness)  # draw 0: as before
    assert len(set(each.ravel().round(9))) == 6  # six robots
    assert res.info is not None and [d["draws"] for d in res.info] == each.round(6).tolist()
    speeds = [[one._scored(one.simulate(genome[i:i + 1], keys[i:i + 1], draws=[d])).info[0][
        "speed_cm_s"] for d in range(3)] for i in range(2)]
    assert [d["speed_cm_s"] for d in res.info] == pytest.approx(np.mean(speeds, axis=1))
    # A batch split anywhere scores each individual on the same robots.
    assert np.array_equal(three.evaluate(genome[1:], keys[1:]).fitness, res.fitness[1:])


@pytest.fixture(scope="module")
def walker(tmp_path_factory):
    from evobots.cli import main

    out = tmp_path_factory.mktemp("gap") / "run"
    assert main(["run", "quadruped-sine", "--quick", "--out", str(out), "--quiet",
                 "--set", "run.video=false", "--set", "physics.seconds=2.0"]) == 0
    return out


def test_the_robustness_command_prints_the_transfer_score(run_cli, walker):
    r = run_cli("robustness", str(walker), "--samples", "8", "--set", "latency=2")
    assert r.returncode == 0, r.stderr
    data = json.loads((walker / "robustness.json").read_text())
    (e,) = data["engines"]
    assert data["gap"]["latency"] == 2 and len(e["samples"]) == 8
    assert e["transfer"] == pytest.approx(np.percentile(e["samples"], 10) / e["nominal"])
    assert e["nominal"] == json.loads((walker / "best.json").read_text())["fitness"]
    assert f"transfer score {e['transfer']:.3f}" in r.stdout


def test_robustness_refuses_in_one_line(run_cli, walker, tmp_path):
    r = run_cli("robustness", str(walker), "--set", "mass=3")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "robustness.mass = 3" in r.stderr
    assert run_cli("run", "onemax", "--quick", "--out", str(tmp_path / "om"),
                   "--quiet").returncode == 0
    r = run_cli("robustness", str(tmp_path / "om"))
    assert r.returncode == 2 and "has no [robustness]" in r.stderr


@pytest.fixture(scope="module")
def graph_walker(tmp_path_factory):
    from evobots.cli import main

    out = tmp_path_factory.mktemp("gap-cgp") / "run"
    assert main(["run", "quadruped-cgp-sensors", "--quick", "--out", str(out), "--quiet",
                 "--seed", "1", "--set", "run.video=false", "--set", "robustness.mode=train",
                 "--set", "robustness.test_samples=6"]) == 0
    return out


def test_a_run_bred_across_the_gap_records_its_transfer_and_says_so_in_its_code(graph_walker):
    best = json.loads((graph_walker / "best.json").read_text())
    r = best["robustness"]
    assert len(r["samples"]) == 6 and r["engine"] == "mujoco" and r["nominal"] > 0
    assert r["transfer"] == pytest.approx(np.percentile(r["samples"], 10) / r["nominal"])
    code = (graph_walker / "controller.c").read_text()
    assert "trained across the reality gap (mass ±0.1, friction ±0.2" in code
    assert "latency 1 control step(s)" in code


def test_the_robustness_command_draws_the_distribution_and_stamps_the_code(run_cli,
                                                                            graph_walker):
    r = run_cli("robustness", str(graph_walker), "--samples", "6", "--engine", "both",
                "--set", "latency=3")
    assert r.returncode == 0, r.stderr
    assert (graph_walker / "robustness.png").stat().st_size > 10_000
    data = json.loads((graph_walker / "robustness.json").read_text())
    header = (graph_walker / "controller.c").read_text().split("*/")[0]
    assert "tested across the reality gap (" in header and "latency 3 control step(s)" in header
    for e in data["engines"]:
        assert f"transfer {e['transfer']:.3f} on {e['engine']}" in header
    assert run_cli("report", str(graph_walker)).returncode == 0
    page = (graph_walker / "report.html").read_text()
    assert "Robustness to the reality gap" in page
    for e in data["engines"]:
        assert f'data-key="{e["engine"]}"' in page


def test_the_reality_gap_sweep_tables_the_transfer_scores(tmp_path):
    from .cli_helpers import quick_sweep_table

    heads, rows = quick_sweep_table("reality-gap", tmp_path / "sw")
    assert "Across the gap, P10 (mean)" in heads
    assert [r[0] for r in rows] == ["nominal", "gap", "gap-x4"]
    assert all(r[heads.index("Transfer (mean)")] not in ("-", "nan") for r in rows)
