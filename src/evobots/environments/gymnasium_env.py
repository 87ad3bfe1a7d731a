"""Any registered Gymnasium environment as the place a controller is evolved and scored.

``[environment] kind = "gymnasium"`` with ``[gym] id = "Pendulum-v1"`` (or ``HalfCheetah-v5``,
``CartPole-v1``, a user's registered id) evolves a controller for it (seed 001, 6.2: hybrids
with reinforcement learning): a linear or MLP policy (``controllers/policy.py``) or a CGP
graph reads the observation and writes the action. Fitness is the mean undiscounted return
over ``gym.episodes`` episodes, each started from a reset seeded by the individual's
evaluation key, so a run repeats whatever the worker count.

A batch is stepped as one Gymnasium vector environment (``gymnasium.make_vec``, sync: one
environment per row, each reset from its own seed): one row per (genome, episode), the
whole population's actions from one controller call per step.
Once a row's episode ends, the rest of its steps are discarded.

Observations are normalised as ARS does (Mania, Guy and Recht 2018), by a mean and standard
deviation, but frozen: they are measured once, from ``gym.probe_episodes`` episodes of
random actions drawn from ``gym.probe_seed``, rather than updated from the population's own
rollouts. That keeps every evaluation a pure function of (settings, genome, key), so the
runs of one sweep cell share an environment and a resumed run needs no normaliser state.
``gym.normalise = "none"`` reads raw observations.

Actions: a controller's outputs lie in [-1, 1]; for a ``Box`` action they are mapped onto its
bounds (infinite bounds: times ``gym.action_scale``), for a ``Discrete(n)`` action the
controller has n outputs and the largest is taken.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field

from ..artifacts import Output
from ..controllers.base import Controller, ControllerIO
from ..errors import UserError, require_extra
from ..problem import Champion, Environment, EvalResult, rng_for
from ..settings import Section

#: Stream of rng_for that seeds an individual's episodes.
EPISODE_STREAM = 7
#: ``gym.starts = "spread"``: candidate reset seeds per episode kept.
SPREAD_POOL = 32


class GymSection(Section):
    """``[gym]``: which Gymnasium environment, and how a genome is scored on it."""

    #: A registered id: ``Pendulum-v1``, ``HalfCheetah-v5``, ``evobots/Quadruped-v0``...
    id: str = "Pendulum-v1"
    #: Keyword arguments for ``gymnasium.make`` (numbers, strings, booleans, lists).
    kwargs: dict[str, Any] = Field(default_factory=dict)
    #: Episodes per genome; the fitness is their mean return.
    episodes: int = Field(3, ge=1, le=10_000)
    #: Where each genome's episodes start: "individual" (reset seeds drawn from its own
    #: key), "generation" (one draw per generation, shared by the whole population: common
    #: random numbers, so a generation's ranks compare policies, not luck) or "run" (one
    #: draw for the run: every genome is scored on the same episodes, a deterministic
    #: fitness, and the held-out test episodes say whether it generalises), or "spread"
    #: (one set for the run, chosen to cover the starts: of SPREAD_POOL candidates per
    #: episode, those whose first observations lie farthest apart, so a few episodes
    #: meet every kind of start instead of a lucky few).
    starts: Literal["individual", "generation", "run", "spread"] = "individual"
    #: Cut every episode after this many steps (unset: the id's own time limit).
    max_steps: int | None = Field(None, ge=1, le=10_000_000)
    #: Observation normalisation: "probe" (mean and std of random-action episodes, frozen)
    #: or "none".
    normalise: Literal["probe", "none"] = "probe"
    probe_episodes: int = Field(10, ge=1, le=10_000)
    probe_seed: int = Field(0, ge=0)
    #: Box actions with infinite bounds: a controller output of 1 is this much.
    action_scale: float = Field(1.0, gt=0, allow_inf_nan=False)
    #: Held-out episodes the champion is scored on at the end (``gymnasium.json``).
    test_episodes: int = Field(10, ge=0, le=10_000)


class GymSettings(Section):
    gym: GymSection = Field(default_factory=GymSection)  # type: ignore[arg-type]


def _gymnasium() -> Any:
    require_extra("gymnasium", "gym", "environment.kind = 'gymnasium'")
    import gymnasium

    return gymnasium


class GymnasiumEnvironment(Environment):
    """A Gymnasium id scored by the mean return of each genome's controller."""

    Settings = GymSettings
    controllers: ClassVar[tuple[str, ...]] = ("linear", "mlp", "cgp")
    default_controller: ClassVar[str | None] = "linear"
    #: A pure function of the settings and each individual's key (the probe is seeded by
    #: ``gym.probe_seed``, not the run's seed).
    seeded: ClassVar[bool] = False
    #: A non-finite return (an engine that blew up) scores -inf.
    label_names: ClassVar[tuple[str, ...]] = ("unstable",)

    def __init__(self, settings: Any, seed: int) -> None:
        super().__init__(settings, seed)
        self._spaces: tuple[Any, Any] | None = None
        self._box_obs = self._discrete = False
        self._action_map: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._norm: tuple[np.ndarray, np.ndarray] | None = None
        self._vector: dict[int, Any] = {}
        self._spread: dict[tuple[int, int], list[int]] = {}
        #: Environment steps the observation probe took (0 until it ran).
        self.probe_steps = 0

    def __getstate__(self) -> dict[str, Any]:
        # Gymnasium environments hold simulators and threads; a copy builds its own.
        return {**self.__dict__, "_vector": {}}

    def require(self) -> None:
        _gymnasium()
        self.spaces  # noqa: B018 - an unknown id is a one-line error before the run starts

    # ------------------------------------------------------------------ spaces
    def _kwargs(self) -> dict[str, Any]:
        """``gym.kwargs``, and the time limit ``gym.max_steps`` sets."""
        s = self.settings.gym
        kwargs = dict(s.kwargs)
        if s.max_steps is not None:
            kwargs["max_episode_steps"] = s.max_steps
        return kwargs

    def _make(self) -> Any:
        gym = _gymnasium()
        s = self.settings.gym
        try:
            return gym.make(s.id, **self._kwargs())
        except gym.error.Error as e:
            raise UserError(f"gym.id = {s.id!r}: {e}") from None
        except TypeError as e:
            raise UserError(f"gym.kwargs: {s.id} refuses them: {e}") from None

    @property
    def spaces(self) -> tuple[Any, Any]:
        """The id's (observation, action) spaces, checked for what a controller can drive."""
        if self._spaces is None:
            gym = _gymnasium()
            env = self._make()
            obs, act = env.observation_space, env.action_space
            env.close()
            s = self.settings.gym
            if isinstance(act, gym.spaces.Box):
                if not np.issubdtype(act.dtype, np.floating):
                    raise UserError(f"gym.id = {s.id!r}: its Box action is {act.dtype}; "
                                    "evobots drives float Box and Discrete actions")
            elif not isinstance(act, gym.spaces.Discrete):
                raise UserError(f"gym.id = {s.id!r}: its action space is {act}; evobots "
                                "drives Box and Discrete actions")
            try:
                gym.spaces.flatdim(obs)
            except (NotImplementedError, ValueError):
                raise UserError(f"gym.id = {s.id!r}: its observation space {obs} cannot be "
                                "flattened into a vector") from None
            self._spaces = (obs, act)
            # What every step needs, worked out once: whether observations need flattening,
            # and how controller outputs in [-1, 1] map onto a Box action's bounds.
            self._box_obs = isinstance(obs, gym.spaces.Box)
            self._discrete = isinstance(act, gym.spaces.Discrete)
            if not self._discrete:
                lo = act.low.astype(np.float64).ravel()
                hi = act.high.astype(np.float64).ravel()
                finite = np.isfinite(lo) & np.isfinite(hi)
                self._action_map = (finite, np.where(finite, lo, 0.0),
                                    np.where(finite, hi - lo, 0.0))
        return self._spaces

    def controller_io(self) -> ControllerIO:
        gym = _gymnasium()
        obs, act = self.spaces
        n_in = gym.spaces.flatdim(obs)
        n_out = int(act.n) if self._discrete else int(np.prod(act.shape))
        return ControllerIO(tuple(f"obs{i}" for i in range(n_in)),
                            tuple(f"action{i}" for i in range(n_out)), 1.0)

    # ------------------------------------------------------------------ stepping
    def _vec(self, rows: int) -> Any:
        """A vector environment of ``rows`` sub-environments (kept for the next batch)."""
        if rows not in self._vector:
            gym = _gymnasium()
            # "sync": one environment per row, each reset from its own seed. An id's own
            # vectorised implementation (CartPole's) seeds all its rows from one number,
            # so a genome's starts would depend on its place in the batch and the worker
            # count.
            self._vector[rows] = gym.make_vec(self.settings.gym.id, num_envs=rows,
                                              vectorization_mode="sync", **self._kwargs())
            # One cached size is what a run uses; a last, smaller chunk adds a second.
            while len(self._vector) > 2:
                self._vector.pop(next(iter(self._vector))).close()
        return self._vector[rows]

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        space = self.spaces[0]
        x = np.asarray(obs, dtype=np.float64)
        if not self._box_obs:
            flatten = _gymnasium().spaces.flatten
            x = np.stack([flatten(space, o) for o in obs]).astype(np.float64)
        x = x.reshape(len(x), -1)
        if self.settings.gym.normalise == "none":
            return x
        mean, std = self.normaliser
        return (x - mean) / std

    def _act(self, out: np.ndarray) -> np.ndarray:
        act = self.spaces[1]
        if self._discrete:
            return np.argmax(out, axis=1).astype(act.dtype)
        assert self._action_map is not None
        finite, low, span = self._action_map
        mapped = np.where(finite, low + (out + 1) / 2 * span, out * self.settings.gym.action_scale)
        return mapped.reshape(len(out), *act.shape).astype(act.dtype)

    def rollout(self, policy: Controller, seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Returns and step counts of one episode per seed, row i driven by row i of
        ``policy``."""
        envs = self._vec(len(seeds))
        obs, _ = envs.reset(seed=seeds)
        policy.reset()
        n = len(seeds)
        returns, steps = np.zeros(n), np.zeros(n, dtype=np.int64)
        done = np.zeros(n, dtype=bool)
        t = 0
        subs = envs.envs  # the vector's own environments, one per row
        obs = np.array(obs, copy=True)
        while not done.all():
            action = self._act(policy(float(t), self._observe(obs)))
            # Only the rows still in an episode are stepped (what the vector's step does
            # for each, without stepping, resetting and discarding the finished ones): a
            # task whose episodes end early (Ant falling over) costs its live steps only.
            for i in np.flatnonzero(~done):
                o, reward, term, trunc, _ = subs[i].step(action[i])
                obs[i] = o
                returns[i] += float(reward)
                steps[i] += 1
                done[i] = bool(term or trunc)
            t += 1
        return returns, steps

    @property
    def normaliser(self) -> tuple[np.ndarray, np.ndarray]:
        """The frozen (mean, std) of the observations of random-action episodes."""
        if self._norm is None:
            s = self.settings.gym
            rng = np.random.default_rng(s.probe_seed)
            seeds = [int(v) for v in rng.integers(2**31, size=s.probe_episodes)]
            rows = self._probe_observations(seeds, rng)
            self.probe_steps = len(rows)  # environment steps the probe took
            std = rows.std(axis=0)
            # A constant observation (a flag, a fixed target) is centred, not blown up.
            self._norm = rows.mean(axis=0), np.where(std > 1e-6, std, 1.0)
        return self._norm

    def _probe_observations(self, seeds: list[int], rng: np.random.Generator) -> np.ndarray:
        gym = _gymnasium()
        env = self._make()
        space = self.spaces[0]
        seen: list[np.ndarray] = []
        try:
            for seed in seeds:
                obs, _ = env.reset(seed=seed)
                env.action_space.seed(int(rng.integers(2**31)))
                done = False
                while not done:
                    seen.append(np.asarray(gym.spaces.flatten(space, obs), dtype=np.float64))
                    obs, _, term, trunc, _ = env.step(env.action_space.sample())
                    done = bool(term or trunc)
        finally:
            env.close()
        return np.stack(seen)

    # ------------------------------------------------------------------ scoring
    def spread_seeds(self, run_seed: int, episodes: int) -> list[int]:
        """``episodes`` reset seeds whose first observations cover the start distribution:
        greedy farthest-point picks (in observations scaled by their spread) among
        :data:`SPREAD_POOL` × ``episodes`` candidates drawn from the run's seed (the keys'
        first column), the first the candidate nearest their mean. A pure function of the
        settings and that seed."""
        if (run_seed, episodes) in self._spread:
            return self._spread[run_seed, episodes]
        gym = _gymnasium()
        rng = np.random.default_rng(np.random.SeedSequence([run_seed, EPISODE_STREAM, 3]))
        pool = [int(v) for v in rng.integers(2**31, size=SPREAD_POOL * episodes)]
        env = self._make()
        try:
            first = np.stack([np.asarray(gym.spaces.flatten(self.spaces[0],
                                                            env.reset(seed=s)[0]),
                                         dtype=np.float64) for s in pool])
        finally:
            env.close()
        std = first.std(axis=0)
        x = (first - first.mean(axis=0)) / np.where(std > 1e-12, std, 1.0)
        picked = [int(np.argmin((x * x).sum(axis=1)))]
        gap = ((x - x[picked[0]]) ** 2).sum(axis=1)
        while len(picked) < episodes:
            k = int(np.argmax(gap))
            picked.append(k)
            gap = np.minimum(gap, ((x - x[k]) ** 2).sum(axis=1))
        self._spread[run_seed, episodes] = [pool[k] for k in picked]
        return self._spread[run_seed, episodes]

    def episode_seeds(self, keys: np.ndarray, episodes: int) -> list[int]:
        """The reset seeds of each key's episodes, row after row."""
        starts = self.settings.gym.starts
        if starts == "spread":
            return [s for k in np.asarray(keys) for s in self.spread_seeds(int(k[0]), episodes)]
        if starts != "individual":
            def draw(k: np.ndarray) -> np.ndarray:
                shared = [int(k[0]), int(k[1])] if starts == "generation" else [int(k[0])]
                seq = np.random.SeedSequence([*shared, EPISODE_STREAM, len(shared)])
                return np.random.default_rng(seq).integers(2**31, size=episodes)
        else:
            def draw(k: np.ndarray) -> np.ndarray:
                return rng_for(k, EPISODE_STREAM).integers(2**31, size=episodes)
        return [int(s) for k in np.asarray(keys) for s in draw(k)]

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        e = self.settings.gym.episodes
        policy = self.encoding.controller(np.repeat(genomes, e, axis=0))
        returns, steps = self.rollout(policy, self.episode_seeds(keys, e))
        returns = returns.reshape(len(genomes), e)
        fitness = np.where(np.isfinite(returns).all(axis=1), returns.mean(axis=1), -np.inf)
        info: list[dict[str, Any]] = [{"return_std": float(r.std()), "steps": int(s.sum())}
                for r, s in zip(returns, steps.reshape(len(genomes), e), strict=True)]
        for d, f in zip(info, fitness, strict=True):
            if not np.isfinite(f):
                d["labels"] = ["unstable"]
        return EvalResult(fitness, info)

    def write_outputs(self, run_dir: Path, champion: Champion,
                      quiet: bool = False) -> list[Output]:
        """``gymnasium.json``: the champion's returns on held-out episodes (seeds no
        evaluation drew: a stream of the run's seed of its own)."""
        import json

        s = self.settings.gym
        out: dict[str, Any] = {"id": s.id, "training_return": champion.fitness}
        if s.test_episodes:
            rng = np.random.default_rng([self.seed, EPISODE_STREAM, 2**20])
            seeds = [int(v) for v in rng.integers(2**31, size=s.test_episodes)]
            policy = self.encoding.controller(np.repeat(champion.genome[None], len(seeds), 0))
            returns, steps = self.rollout(policy, seeds)
            out.update(test_seeds=seeds, test_returns=returns.tolist(),
                       test_mean=float(returns.mean()), test_min=float(returns.min()),
                       test_steps=int(steps.sum()))
        if s.normalise == "probe":
            mean, std = self.normaliser
            out["normaliser"] = {"mean": mean.tolist(), "std": std.tolist()}
        path = run_dir / "gymnasium.json"
        path.write_text(json.dumps(out, indent=1))
        return [path]

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return {"gym": self.settings.gym.id, "controller": self.encoding.decode(genome)}

    def close(self) -> None:
        for envs in self._vector.values():
            envs.close()
        self._vector.clear()
