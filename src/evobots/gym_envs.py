"""evobots' robots as Gymnasium environments: ``evobots/Quadruped-v0``, ``evobots/Creature-v0``.

An RL user trains on exactly the robot evobots evolves for (seed 001, 6.2: hybrids with
reinforcement learning): the same body plan, terrain and MuJoCo physics, built from a preset
(``quadruped-sine`` unless ``preset=`` names another quadruped preset, ``overrides=`` any of
its keys). The observation is the controller's sensor vector (joint angles, and the foot
touch and distance rays a preset's robot has), as evobots' controllers read it; the action
is one joint target per servo in [-1, 1] of its range, held for one control step.

The reward is the forward progress of each step, in the fitness's units (cm/s of the
episode for ``fitness.measure = "speed"``, metres for "distance"), and the last step adds
the rest: an episode's return equals the fitness evobots gives the same sequence of targets,
anti-cheat zeroing included (``info["fitness"]``, ``info["labels"]`` at the end). An episode
is the preset's ``physics.seconds``, truncated after its last control step.

``evobots/Creature-v0`` takes ``dna=``: one of seed 001's creatures (a ``(k, 17)`` gene
array, or a genome row as a run's best.json keeps it), decoded into its body on a creature
preset's terrain (``creature-walk`` unless ``preset=`` says otherwise). The action drives
every joint of the body, in place of its evolved wave motors; the observation is each
hinge's angle and speed and the root's orientation, height and velocity; the reward is the
growth of the preset's fitness measure, the last step adding the rest, so that the return
is the fitness evobots gives that motion.

Importing this module registers the id (Gymnasium 1.x has no plugin entry points any
more): ``import evobots.gym_envs`` first, or name the module in the id,
``gymnasium.make("evobots.gym_envs:evobots/Quadruped-v0")``. docs/rl.md shows both.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from .config import build_config
from .errors import UserError
from .problem import environment_for
from .sim.mujoco.world import FULL


class _Stepped(gymnasium.Env[np.ndarray, np.ndarray]):
    """One compiled MuJoCo world stepped one control period at a time from its settled
    start; a subclass says what is observed and how the fitness grows."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's own field

    def _setup(self, env: Any, world: Any) -> None:
        from .sim.mujoco.world import MujocoWorld

        if not isinstance(world, MujocoWorld):
            raise UserError(f"{self.name} steps MuJoCo: set physics.engine = 'mujoco'")
        self.evobots_env, self.world = env, world
        self.steps = env.physics.control_steps(env.settings.physics.seconds)
        self.substeps = env.physics.substeps
        # float64: the targets evobots evolves, bit for bit (float32 would round them).
        self.action_space = spaces.Box(-1.0, 1.0, (world.nu,), np.float64)
        self._data = world.make_data()
        self._states: list[np.ndarray] = []
        self._sensors: list[np.ndarray] = []
        self._targets: list[np.ndarray] = []
        self._paid = 0.0

    name = "evobots"

    def _preset(self, preset: str, overrides: dict[str, Any] | None, kind: type,
                what: str) -> Any:
        """The evobots environment of ``preset`` with ``overrides``, refused in one line
        unless it is a ``kind``."""
        config, _ = build_config(preset, overrides=dict(overrides or {}))
        env = environment_for(config)
        if not isinstance(env, kind):
            raise UserError(f"{self.name}: preset {preset!r} is a "
                            f"{config.environment.kind}, not {what}")
        return env

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        # The start is the settled robot, the same for every episode: the seed has nothing
        # to draw (Gymnasium seeds np_random all the same).
        super().reset(seed=seed)
        w = self.world
        w.load_start(self._data)
        self._states = [w.init_state.copy()]
        self._sensors = [w.init_sensordata.copy()]
        self._targets = []
        self._paid = 0.0
        return self._observe(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._states:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if len(self._targets) >= self.steps:
            raise gymnasium.error.ResetNeeded("the episode is over: call reset()")
        w, d = self.world, self._data
        u = np.clip(np.asarray(action, dtype=np.float64).reshape(w.nu), -1.0, 1.0)
        d.ctrl[:] = w.targets_to_ctrl(u)
        mujoco.mj_step(w.model, d, nstep=self.substeps)
        state = np.empty(mujoco.mj_stateSize(w.model, FULL))
        mujoco.mj_getState(w.model, d, state, FULL)
        self._states.append(state)
        self._sensors.append(d.sensordata.copy())
        self._targets.append(u)
        done = len(self._targets) == self.steps
        info: dict[str, Any] = {}
        if done:
            fitness, details = self._final(self._trajectory())
            reward = fitness - self._paid
            info = {"fitness": fitness, **details}
        else:
            reward = self._progress() - self._paid
        self._paid += reward
        return self._observe(), float(reward), False, done, info

    def _trajectory(self) -> Any:
        from .sim.mujoco.readout import trajectory

        diverged = bool(self._data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        return trajectory(self.world, np.stack(self._states), np.stack(self._sensors),
                          np.stack(self._targets) if self._targets
                          else np.zeros((0, self.world.nu)), diverged)

    def _observe(self) -> np.ndarray:
        raise NotImplementedError

    def _progress(self) -> float:
        """The fitness so far, before anti-cheat zeroing."""
        raise NotImplementedError

    def _final(self, traj: Any) -> tuple[float, dict[str, Any]]:
        """The episode's fitness and details, as evobots scores it."""
        raise NotImplementedError

    def close(self) -> None:
        self.evobots_env.close()


class QuadrupedEnv(_Stepped):
    """The thesis quadruped (seed 002) stepped one control period at a time on MuJoCo."""

    name = "evobots/Quadruped-v0"

    def __init__(self, preset: str = "quadruped-sine",
                 overrides: dict[str, Any] | None = None) -> None:
        from .environments.quadruped import Quadruped

        env = self._preset(preset, overrides, Quadruped, "a quadruped")
        if env.per_individual:
            raise UserError(f"{self.name}: terrain.layout = 'individual' draws a terrain "
                            "per genome; use the run's layout")
        self.quadruped = env
        self._setup(env, env.world())
        # Joint angles are fractions of each joint's half range about its middle (a joint
        # pressed past its limit reads a little beyond 1), touch is 0 or 1, rays 0 to 1.
        angle = np.asarray(self.world.layout.kinds) == "joint_angle"
        self.observation_space = spaces.Box(np.where(angle, -2.0, 0.0),
                                            np.where(angle, 2.0, 1.0), dtype=np.float64)

    def _observe(self) -> np.ndarray:
        w = self.world
        raw = np.asarray(self._data.sensordata)[None, w.index.control]
        return np.asarray(w.layout.process(raw)[0], dtype=np.float64)

    def _progress(self) -> float:
        sl = self.world.slices["qpos"]
        disp = self._states[-1][sl][:2] - self._states[0][sl][:2]
        if not np.isfinite(disp).all():
            return self._paid
        return self.quadruped.progress(disp)

    def _final(self, traj: Any) -> tuple[float, dict[str, Any]]:
        fitness, details = self.quadruped.score(traj)
        return float(fitness), details


class CreatureEnv(_Stepped):
    """One of seed 001's creatures (its DNA decoded into a body) stepped on MuJoCo: the
    action drives every joint the body has, in place of its evolved wave motors."""

    name = "evobots/Creature-v0"

    def __init__(self, dna: Any, preset: str = "creature-walk",
                 overrides: dict[str, Any] | None = None) -> None:
        from .environments.creature import Creature

        env = self._preset(preset, overrides, Creature, "a creature")
        if env.framework:
            raise UserError(f"{self.name}: physics.mode = 'compat' runs the framework on "
                            "PyBullet; use a MuJoCo preset")
        genes = np.asarray(dna, dtype=np.float64)
        if genes.ndim == 1:
            genes = env.space.genes(genes)  # a genome row as evobots keeps it
        try:
            genome = env.space.from_genes(genes)
            plan, _, self.notes = env.body(genome)
        except ValueError as e:
            raise UserError(f"{self.name}: dna: {e}") from None
        self.creature = env
        self._setup(env, env.world(plan, env.terrain(), genome))
        if self.world.nu == 0:
            raise UserError(f"{self.name}: dna: the body has no joints to drive")
        m = self.world.model
        self._hinges = self.world.hinge_dofs
        self._hinge_q = np.array([m.jnt_qposadr[m.dof_jntid[v]] for v in self._hinges],
                                 dtype=np.int64)
        n = len(self._hinges)
        # Per hinge its angle (rad) and speed (rad/s), then the root's orientation
        # (quaternion), height (m) and linear and angular velocity.
        low = np.concatenate([np.full(n, -np.pi), np.full(n, -1e3), -np.ones(4), [-100.0],
                              np.full(6, -1e3)])
        self._bounds = low, -low
        self.observation_space = spaces.Box(low, -low, dtype=np.float64)

    def _observe(self) -> np.ndarray:
        d = self._data
        q = np.asarray(d.qpos)
        v = np.asarray(d.qvel)
        obs = np.concatenate([np.angle(np.exp(1j * q[self._hinge_q])), v[self._hinges],
                              q[3:7], q[2:3], v[:6]])
        return np.asarray(np.clip(obs, *self._bounds), dtype=np.float64)

    def _progress(self) -> float:
        from .environments.creature import measures

        traj = self._trajectory()
        if not np.isfinite(traj.root_pos).all():
            return self._paid
        pos = traj.root_pos
        ground = self.world.terrain.ground_height(pos[:, 0], pos[:, 1], walls=False)
        f = self.creature.settings.fitness
        return float(measures(traj, ground, f.settle)[f.measure])

    def _final(self, traj: Any) -> tuple[float, dict[str, Any]]:
        fitness, details = self.creature.score(traj, self.world, self.notes)
        return float(fitness), details


def register() -> None:
    """Register ``evobots/Quadruped-v0`` and ``evobots/Creature-v0`` with Gymnasium (once)."""
    for cls in (QuadrupedEnv, CreatureEnv):
        if cls.name not in gymnasium.registry:
            gymnasium.register(cls.name, entry_point=cls)  # type: ignore[arg-type]


register()
