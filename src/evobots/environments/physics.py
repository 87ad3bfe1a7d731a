"""What every environment scored in a physics engine shares: the engine named in
``[physics]``, made once per process, and the engine state that never travels to a worker.

The quadruped (seed 002) and the creatures (seed 001) differ in bodies, terrains and fitness,
but not in how they hold an engine: a backend built on first use with its share of the
machine's cores, compiled worlds kept beside it, both dropped when the environment is
pickled to a worker process (where they are rebuilt) and on :meth:`close`. A replay is made
the same way too: the champion re-simulated on its own world, scored again where it ran for
the evaluation's length.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

from pydantic import Field, field_validator

from ..artifacts import Output, ReplayMedia
from ..problem import Champion, Environment
from ..settings import Section
from ..sim.backend import (
    Backend,
    PhysicsOptions,
    World,
    available_cores,
    check_engine,
    get_backend,
    require_engine,
)
from ..sim.labels import known_labels
from ..sim.plan import BodyPlan
from ..sim.replay import Replay

#: Where a map's gallery of elites goes in a run directory.
ELITES_FOLDER = "elites"

class EngineSection(Section):
    """The keys of ``[physics]`` every physics environment has."""

    #: The physics engine, a registered one: MuJoCo (the default), or PyBullet (the
    #: ``pybullet`` extra), to check that a behaviour is no artefact of one engine.
    engine: str = "mujoco"
    #: Simulation threads per worker process; 0 = the CPU cores divided by run.workers.
    threads: int = Field(0, ge=0, le=256)

    @field_validator("engine")
    @classmethod
    def _engine(cls, v: str) -> str:
        return check_engine(v)

    def options(self) -> PhysicsOptions:
        raise NotImplementedError


class ZeroOnSection(Section):
    """A ``[fitness]`` section whose ``zero_on`` names the cheat labels that set a fitness
    to 0, each one of the environment's ``labels`` ("unstable" always zeroes)."""

    labels: ClassVar[tuple[str, ...]] = ()
    #: Labels that set the fitness to 0 ("unstable" always does).
    zero_on: list[str] = Field(default_factory=lambda: ["unstable"])

    @field_validator("zero_on")
    @classmethod
    def _known(cls, v: list[str]) -> list[str]:
        return known_labels(v, cls.labels)


class PhysicsEnvironment(Environment):
    """An environment whose ``settings.physics`` is an :class:`EngineSection`."""

    def __init__(self, settings: Any, seed: int) -> None:
        super().__init__(settings, seed)
        self._backend: Backend | None = None
        self.__dict__.update(self.engine_state())

    def engine_state(self) -> dict[str, Any]:
        """The attributes that hold engine state, as a fresh process has them: dropped on
        pickling and on :meth:`close`. Subclasses add their compiled worlds and caches.
        The controller encoding goes too: it is rebuilt on first use where it runs."""
        return {"_backend": None, "_encoding": None}

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.update(self.engine_state())
        return state

    def require(self) -> None:
        engine = self.settings.physics.engine
        require_engine(engine, f"physics.engine = {engine!r}")

    @property
    def physics(self) -> PhysicsOptions:
        options: PhysicsOptions = self.settings.physics.options()
        return options

    @property
    def backend(self) -> Backend:
        """This process's engine, with ``physics.threads`` threads (or its share of the
        cores: every worker process has its own engine)."""
        if self._backend is None:
            self.require()
            threads = self.settings.physics.threads or max(
                1, available_cores() // max(1, self.settings.run.workers))
            self._backend = get_backend(self.settings.physics.engine, threads=threads)
        return self._backend

    def close(self) -> None:
        if self._backend is not None:
            self._backend.close()
        self.__dict__.update(self.engine_state())

    def replay_of(self, world: World, poses: Any, champion: Champion, fps: int,
                  replayed: dict[str, Any]) -> Replay:
        """The replay of ``champion`` recorded on ``world`` (``replayed``: how the replay
        scored, where it ran for the evaluation's length)."""
        return Replay.of(world.plan, world.terrain, poses, fps, track_body=world.plan.root.name,
                         meta={"fitness": champion.fitness,
                               "labels": champion.info.get("labels"),
                               "distance": champion.info.get("distance"),
                               "replayed": replayed,
                               "engine": self.settings.physics.engine})

    def write_body_and_replay(self, run_dir: Path, plan: BodyPlan, champion: Champion
                              ) -> tuple[Path, Path]:
        """``robot.json`` (the champion's body plan) and ``replay.npz``. The video is drawn
        from the saved replay data, as any later viewer would draw it."""
        robot = run_dir / "robot.json"
        robot.write_text(plan.to_json() + "\n")
        return robot, self.replay(champion).save(run_dir / "replay.npz")

    def elite_outputs(self, run_dir: Path, elites: Sequence[tuple[int, Champion]],
                      videos: int = 0) -> list[Output]:
        """``elites/elite-N.npz`` (each elite's replay, with its own key) and its still
        ``elite-N.png``, the first ``videos`` also filmed (``elite-N.mp4``)."""
        folder = run_dir / ELITES_FOLDER
        folder.mkdir(parents=True, exist_ok=True)
        out: list[Output] = []
        for i, (number, champion) in enumerate(elites):
            saved = self.replay(champion).save(folder / f"elite-{number}.npz")
            out += [saved, ReplayMedia(saved, basename=f"{ELITES_FOLDER}/elite-{number}",
                                       video=i < videos)]
        return out

    def replay(self, champion: Champion, seconds: float | None = None,
               fps: int = 30) -> Replay:
        raise NotImplementedError
