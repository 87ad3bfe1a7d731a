"""The physics-backend interface: compile a body plan plus a terrain, then simulate batches.

A backend turns the engine-neutral :class:`~evobots.sim.plan.BodyPlan` and
:class:`~evobots.sim.terrain.Terrain` into its own compiled world once (per worker, per
terrain, per morphology) and then runs many controllers on it. Everything that leaves a
backend is engine-neutral too: a :class:`Trajectory` per individual, sampled at the control
rate, from which environments compute fitness and :mod:`evobots.sim.labels` the cheat labels, and
for replays the world pose of every link per frame (:class:`~evobots.sim.replay.Poses`),
which one renderer draws whichever engine recorded it.

Backends: MuJoCo (:mod:`evobots.sim.mujoco`, the reference) and PyBullet
(:mod:`evobots.sim.pybullet`, which exports URDF); another engine plugs in by implementing
:class:`Backend` and registering in :data:`evobots.registry.ENGINES` (or the entry-point
group ``evobots.engines``).

Controllers are the one interface of every simulator,
:class:`evobots.controllers.base.Controller`: a *batch* of ``n`` controllers, one row per
individual, mapping ``(t, sensors (n, S))`` to joint targets ``(n, J)`` in [-1, 1] (mapped
by the backend onto each joint's range). A controller that reads no sensors may offer its
whole target sequence up front (``open_loop``), which lets the backend roll out the batch in
C without returning to Python between control steps.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from ..errors import UserError, require_extra
from ..registry import ENGINES
from .plan import BodyPlan
from .replay import Poses
from .terrain import Terrain

if TYPE_CHECKING:
    from ..controllers.base import Controller

Integrator = Literal["euler", "implicitfast", "implicit", "rk4"]


@dataclass(frozen=True)
class PhysicsOptions:
    """Engine settings shared by all backends (each maps what it supports)."""

    timestep: float = 0.002
    control_dt: float = 0.02
    integrator: Integrator = "implicitfast"
    cone: Literal["pyramidal", "elliptic"] = "pyramidal"
    iterations: int = 50
    #: Hold the robot still (targets at mid-range) this long before the evaluation starts.
    settle: float = 0.5
    #: False turns off the engine's clamping of targets to the joint range (for tests of
    #: what happens when a controller sends wild commands).
    clamp_ctrl: bool = True
    gravity: float = 9.81
    #: Let a robot's links collide with each other (off by default, as in PyBullet: links
    #: joined by a joint always overlap where they meet).
    self_collision: bool = False

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        k = round(self.control_dt / self.timestep)
        if k < 1 or abs(k * self.timestep - self.control_dt) > 1e-9:
            raise ValueError(f"control period {self.control_dt} s must be a whole number of "
                             f"physics steps of {self.timestep} s")
        return k

    def control_steps(self, seconds: float) -> int:
        return max(1, round(seconds / self.control_dt))


@dataclass
class Trajectory:
    """One individual's run, sampled at the start and after every control step (T samples).

    ``sensors`` are the controller's inputs (processed, as it saw them); ``cheat`` is True where
    a cheat sensor fired; ``foot_contact[:, i]`` is True while foot link ``i`` touches the
    terrain, ``body_contact`` while any other link (body, thighs...) does.
    ``diverged`` is set when the engine reported numerical trouble (NaN, reset, huge values).
    """

    time: np.ndarray  # (T,)
    root_pos: np.ndarray  # (T, 3)
    up_z: np.ndarray  # (T,) z component of the root's up axis
    foot_contact: np.ndarray  # (T, feet) bool
    body_contact: np.ndarray  # (T,) bool
    cheat: np.ndarray  # (T,) bool
    targets: np.ndarray  # (T - 1, J) commanded targets in [-1, 1]
    joint_speed: np.ndarray  # (T,) max |joint velocity| rad/s
    root_speed: np.ndarray  # (T,) |root linear velocity| m/s
    sensors: np.ndarray  # (T, S)
    diverged: bool = False
    #: The root position after every physics step, where a backend records it (PyBullet's
    #: framework runs do: the framework measures its distance from these).
    positions: np.ndarray | None = None
    #: The root's yaw (rad, about +z, unwrapped) at every sample, where a backend records it
    #: (MuJoCo's and PyBullet's own runs do): how far the robot turned.
    yaw: np.ndarray | None = None

    @property
    def seconds(self) -> float:
        return float(self.time[-1] - self.time[0]) if len(self.time) > 1 else 0.0


class World(ABC):
    """A compiled plan + terrain, ready to simulate; engine specific."""

    plan: BodyPlan
    terrain: Terrain
    physics: PhysicsOptions


class Backend(ABC):
    """Compiles worlds and simulates policies on them."""

    name: ClassVar[str]
    #: Model formats :meth:`export` can write.
    formats: ClassVar[tuple[str, ...]]

    @abstractmethod
    def compile(self, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions) -> World:
        """Build the engine model (and its settled start state)."""

    @abstractmethod
    def simulate(self, worlds: World | list[World], policy: Controller,
                 seconds: float) -> list[Trajectory]:
        """Run ``policy`` (n individuals) for ``seconds`` from the settled start; one world
        for all or one per individual."""

    def build_and_simulate(self, builders: Sequence[Callable[[], World]], policy: Controller,
                           seconds: float) -> list[tuple[World, Trajectory] | ValueError]:
        """Build one world per individual (``builders[i]()``, run on the calling thread, in
        order) and simulate ``policy`` on them: per individual its world and trajectory, or
        the ``ValueError`` its builder raised (a body no engine can build; the others are
        simulated all the same). Backends that simulate on threads of their own override
        this to start simulating the first worlds while the later ones are still built."""
        built: list[World | ValueError] = []
        for build in builders:
            try:
                built.append(build())
            except ValueError as e:
                built.append(e)
        ok = [i for i, w in enumerate(built) if isinstance(w, World)]
        out: list[tuple[World, Trajectory] | ValueError] = list(built)  # type: ignore[arg-type]
        if ok:
            sub = policy if len(ok) == len(built) else policy.take(np.asarray(ok))
            worlds: list[World] = [built[i] for i in ok]  # type: ignore[misc]
            for i, w, t in zip(ok, worlds, self.simulate(worlds, sub, seconds), strict=True):
                out[i] = (w, t)
        return out

    @abstractmethod
    def record(self, world: World, policy: Controller, seconds: float,
               fps: int) -> tuple[Poses, Trajectory]:
        """Like :meth:`simulate` for one individual, also returning the world pose of every
        plan link at ``fps`` frames per second, from time 0 up to but excluding ``seconds``
        (for replays and videos); identical physics."""

    @abstractmethod
    def export(self, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
               fmt: str) -> str:
        """The world as a model file in ``fmt`` (e.g. ``"mjcf"``)."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release thread pools."""


def available_cores() -> int:
    """CPU cores this process may run on (its affinity where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


#: Engines that come with an extra of evobots, not with every install: name -> (the module
#: the engine imports, the extra that installs it).
ENGINE_EXTRAS: dict[str, tuple[str, str]] = {"pybullet": ("pybullet", "pybullet")}


def require_engine(name: str, what: str | None = None) -> None:
    """A one-line :class:`~evobots.errors.UserError` naming the extra when engine ``name``
    is not installed (``what``: how the message names the choice, e.g. the config key)."""
    if name in ENGINE_EXTRAS:
        module, extra = ENGINE_EXTRAS[name]
        require_extra(module, extra, what or f"physics engine {name!r}")


def check_engine(name: str, key: str = "physics.engine") -> str:
    """``name`` when it is a registered engine, else a ValueError naming ``key`` and the
    choices (a config validator's message)."""
    if name not in ENGINES:
        raise ValueError(f"{key} = {name!r}: must be one of {', '.join(ENGINES.names())}")
    return name


def get_backend(name: str = "mujoco", **kwargs: Any) -> Backend:
    """A backend of the registered engine ``name``, made with ``kwargs`` (``threads``)."""
    if name not in ENGINES:
        raise UserError(f"physics engine {name!r}: must be one of "
                        f"{', '.join(ENGINES.names())}")
    require_engine(name)
    backend: Backend = ENGINES.get(name)(**kwargs)
    return backend
