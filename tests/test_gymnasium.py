"""Gymnasium ids as environments: evolving a controller for any registered id (seed 001,
6.2: hybrids with reinforcement learning), on the real gymnasium package."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="needs the gym extra")


def _run(run_cli, out, *sets, preset="gym-pendulum", workers=1):
    args = [a for s in sets for a in ("--set", s)]
    r = run_cli("run", preset, "--out", str(out), "--quiet", "--workers", str(workers), *args)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "gymnasium.json").read_text())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_discrete_action_is_the_largest_output_and_cartpole_is_balanced(run_cli, tmp_path,
                                                                          seed):
    got = _run(run_cli, tmp_path / "c", "gym.id=CartPole-v1", "controller.kind=linear",
               "optimizer.generations=12", "gym.episodes=5", "gym.starts=individual",
               "gym.normalise=probe", "gym.test_episodes=20", f"seed={seed}")
    # CartPole-v1 counts as solved at a mean of 475 of its 500 steps: on held-out starts.
    assert got["test_mean"] >= 475, got["test_returns"]


def test_the_pendulum_preset_swings_up_and_holds_from_held_out_starts(run_cli, tmp_path):
    # gym-pendulum as it ships (24 x 100 genomes of 6 spread starts, 2.9 million steps):
    # about a minute. Its seed 0 is one of the five in eight seeds that reach above -200
    # (docs/rl.md has the rate); a change that breaks learning, starts or scoring lands
    # below it, near -700 (a policy that never swings up) or -1,200 (one that does nothing).
    got = _run(run_cli, tmp_path / "p")
    assert len(got["test_returns"]) == 50
    assert got["test_mean"] > -200, got["test_returns"]
    assert got["training_return"] > -200


def test_the_same_history_with_one_and_two_workers(run_cli, tmp_path):
    sets = ("optimizer.generations=3", "gym.episodes=2", "gym.test_episodes=2",
            "gym.starts=generation")
    runs = [_run(run_cli, tmp_path / f"w{w}", *sets, workers=w) for w in (1, 2)]
    histories = [(tmp_path / f"w{w}" / "fitness.f64").read_bytes() for w in (1, 2)]
    assert histories[0] == histories[1] and runs[0]["test_returns"] == runs[1]["test_returns"]


def test_common_starts_score_a_generation_from_the_same_resets():
    from evobots.config import build_config
    from evobots.keys import eval_keys
    from evobots.problem import environment_for

    for starts, shared in (("generation", True), ("individual", False)):
        config, _ = build_config("gym-pendulum", [f"gym.starts={starts}"], 0)
        env = environment_for(config)
        seeds = np.array(env.episode_seeds(eval_keys(0, 4, 3), 3)).reshape(3, 3)
        assert (seeds == seeds[0]).all() == shared
        assert len(set(seeds[0])) == 3  # a genome's episodes start apart either way
        later = np.array(env.episode_seeds(eval_keys(0, 5, 3), 3)).reshape(3, 3)
        assert not set(later.ravel()) & set(seeds.ravel())


def test_spread_starts_cover_the_circle_and_both_spins_and_are_the_runs_own():
    import math

    import gymnasium as gym

    from evobots.config import build_config
    from evobots.keys import eval_keys
    from evobots.problem import environment_for

    env = environment_for(build_config("gym-pendulum", ["gym.starts=spread"], 0)[0])
    probe = gym.make("Pendulum-v1")

    for run_seed in range(10):
        picks = env.spread_seeds(run_seed, 6)
        first = [probe.reset(seed=s)[0] for s in picks]
        a = sorted(math.degrees(math.atan2(o[1], o[0])) % 360 for o in first)
        # Six starts a sixth of the circle apart leave 60 degree gaps; six random ones
        # leave gaps of 130 to 240 degrees in seven of these ten runs.
        assert max(np.diff([*a, a[0] + 360])) <= 125, a
        # Pendulum starts spinning at up to 1 rad/s either way: both ends are met.
        spins = [float(o[2]) for o in first]
        assert min(spins) <= -0.75 and max(spins) >= 0.75, spins
        keys = eval_keys(run_seed, 7, 2)
        assert env.episode_seeds(keys, 6) == picks * 2  # every genome of the run, alike
    assert env.spread_seeds(0, 6) != env.spread_seeds(1, 6)


def test_observations_are_normalised_by_a_frozen_random_action_probe():
    from evobots.config import build_config
    from evobots.problem import environment_for

    config, _ = build_config("gym-pendulum", [], 0)
    env = environment_for(config)
    mean, std = env.normaliser
    # Pendulum's observation is (cos, sin, angular velocity): under random torques the angle
    # wanders over the circle and the velocity spreads over several rad/s.
    assert mean.shape == (3,) and np.all(np.abs(mean[:2]) < 0.5)
    assert 0.3 < std[0] < 1 and 0.3 < std[1] < 1 and std[2] > 1
    again = environment_for(build_config("gym-pendulum", [], 5)[0]).normaliser
    assert np.array_equal(again[0], mean)  # the probe's seed is its own, not the run's


@pytest.mark.parametrize(("sets", "message"), [
    (["gym.id=NoSuchEnv-v0"], "gym.id = 'NoSuchEnv-v0': "),
    (["gym.kwargs={bogus = 1}"], "gym.kwargs: Pendulum-v1 refuses them: "),
    (["controller.kind=sine"], "controller.kind"),
    (["gym.episodes=0"], "gym.episodes"),
])
def test_what_it_cannot_drive_is_one_line_naming_the_key(run_cli, tmp_path, sets, message):
    args = [a for s in sets for a in ("--set", s)]
    r = run_cli("run", "gym-pendulum", "--out", str(tmp_path / "x"), "--quiet", *args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert message in r.stderr
    assert not (tmp_path / "x").exists()


def test_a_policy_genome_is_its_layers_weights_and_biases_in_order():
    from evobots.controllers.base import ControllerIO
    from evobots.controllers.policy import LinearEncoding, LinearSettings, MLPEncoding, MLPSettings

    io = ControllerIO(("a", "b", "c"), ("u", "v"), 1.0)
    mlp = MLPEncoding(MLPSettings(hidden=[4]), io)
    assert mlp.space.width == 3 * 4 + 4 + 4 * 2 + 2
    genomes = np.random.default_rng(0).uniform(-1, 1, (5, mlp.space.width))
    x = np.random.default_rng(1).normal(size=(5, 3))
    w1 = genomes[:, :12].reshape(5, 3, 4)
    b1 = genomes[:, 12:16]
    w2 = genomes[:, 16:24].reshape(5, 4, 2)
    b2 = genomes[:, 24:]
    want = np.tanh(np.einsum("nh,nho->no", np.tanh(np.einsum("ni,nih->nh", x, w1) + b1), w2)
                   + b2)
    assert np.allclose(mlp.controller(genomes)(0.0, x), want)
    assert np.allclose(mlp.controller(genomes).take(np.array([3]))(0.0, x[3:4]), want[3:4])
    linear = LinearEncoding(LinearSettings(bound=3.0), io)
    g = np.full((1, linear.space.width), 3.0)
    assert (linear.controller(g)(0.0, np.ones((1, 3))) == 1.0).all()  # clipped to [-1, 1]
    start = linear.initial_population(np.random.default_rng(0), 6)
    assert (start[0] == 0).all() and start[1:].std() > 0 and np.abs(start).max() <= 3.0
