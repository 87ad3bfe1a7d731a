"""evobots' robots as Gymnasium environments (evobots/Quadruped-v0, evobots/Creature-v0):
Gymnasium's own checker passes, and an episode's return is the fitness evobots gives the
same targets, bit for bit."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="needs the gym extra")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from evobots.config import build_config  # noqa: E402
from evobots.errors import UserError  # noqa: E402
from evobots.problem import environment_for  # noqa: E402


def _checked(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    said = [str(w.message) for w in caught if "gymnasium" in (w.filename or "")]
    assert not said, said  # not even a warning about the spaces


def _episode(env, act):
    obs, _ = env.reset(seed=0)
    total, t, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(act(t, obs))
        assert env.observation_space.contains(obs)
        total += reward
        t += 1
        done = terminated or truncated
    return total, t, info


@pytest.mark.parametrize("preset", ["quadruped-sine", "quadruped-cgp-sensors"])
def test_the_quadruped_passes_check_env_and_its_return_is_the_fitness(preset):
    import evobots.gym_envs  # noqa: F401 - registers the ids

    sets = {"physics.seconds": 1.0}
    env = gym.make("evobots/Quadruped-v0", preset=preset, overrides=sets)
    _checked(env)
    q = environment_for(build_config(preset, overrides=sets)[0])
    for seed in range(3):
        genome = q.space.sample(np.random.default_rng(seed), 1)
        ctrl = q.controller(genome)
        dt = q.physics.control_dt
        total, steps, info = _episode(env, lambda t, obs, c=ctrl, dt=dt: c(t * dt, obs[None])[0])
        fitness = q.evaluate(genome, np.zeros((1, 3), dtype=np.int64)).fitness[0]
        assert steps == 50 and total == pytest.approx(fitness, abs=1e-9)
        assert info["fitness"] == fitness  # bit for bit: the same physics and scoring


def test_a_creature_from_its_dna_returns_what_its_own_motors_score():
    from evobots import gym_envs

    sets = {"physics.seconds": 1.0}
    c = environment_for(build_config("creature-walk", overrides=sets)[0])
    genomes = c.initial_population(np.random.default_rng(1), 12)
    fitness = c.evaluate(genomes, np.zeros((12, 3), dtype=np.int64)).fitness
    driven = 0
    for genome, f in zip(genomes, fitness, strict=True):
        plan, motors, _ = c.body(genome)
        if not plan.actuators:
            with pytest.raises(UserError, match="dna: the body has no joints to drive"):
                gym_envs.CreatureEnv(dna=genome, overrides=sets)
            continue
        env = gym.make("evobots.gym_envs:evobots/Creature-v0", dna=c.space.genes(genome),
                       overrides=sets)
        if not driven:
            _checked(env)
        n = env.unwrapped.world.nu
        targets = c.motors([motors]).open_loop(np.arange(50) * c.physics.control_dt)[0]
        total, _, info = _episode(env, lambda t, obs, tg=targets, n=n: tg[t, :n])
        assert info["fitness"] == f and total == pytest.approx(f, abs=1e-9)
        driven += 1
    assert driven >= 3


def test_what_it_cannot_step_is_one_line():
    from evobots import gym_envs

    with pytest.raises(UserError, match="preset 'onemax' is a onemax, not a quadruped"):
        gym_envs.QuadrupedEnv(preset="onemax")
    with pytest.raises(UserError, match="steps MuJoCo: set physics.engine"):
        gym_envs.QuadrupedEnv(overrides={"physics.engine": "pybullet"})
    with pytest.raises(UserError, match="physics.mode = 'compat'"):
        gym_envs.CreatureEnv(dna=np.full((2, 17), 0.5), preset="creature-climb-compat")
