"""What every environment scored in a physics engine shares: the engine named in
``[physics]``, made once per process, and the engine state that never travels to a worker.

The quadruped (seed 002) and the creatures (seed 001) differ in bodies, terrains and fitness,
but not in how they hold an engine: a backend built on first use with its share of the
machine's cores, compiled worlds kept beside it, both dropped when the environment is
pickled to a worker process (where they are rebuilt) and on :meth:`close`. A replay is made
the same way too: the champion re-simulated on its own world, scored again where it ran for
the evaluation's length. So does a varying world (``terrain.vary``, seed 001 6.2): each
generation's or each evaluation's terrain drawn from the terrain's random family
(:mod:`evobots.sim.terrain_family`), and the held-out worlds a champion is tested on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from ..artifacts import Output, ReplayMedia
from ..errors import UserError
from ..problem import Champion, Environment, EvalResult, rng_for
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
from ..sim.terrain import Terrain, TerrainSpec
from ..sim.terrain_family import TerrainFamily, draw, held_out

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


_FAMILY = TerrainFamily()
#: Stream of rng_for (and of the generation's seed) that draws a varied world.
VARY_STREAM = 0x7A47
Vary = Literal["none", "per-generation", "per-evaluation"]


class FamilySection(Section):
    """``[terrain.family]``: the ranges a varied world's parameters are drawn from, each
    ``[low, high]`` (see :mod:`evobots.sim.terrain_family` for which kind uses which)."""

    #: A factor on every contact's grip, every kind.
    friction: tuple[float, float] = _FAMILY.friction
    #: Stairs: each step's rise (m).
    rise: tuple[float, float] = _FAMILY.rise
    #: Room and corridor: how many boxes, and the tallest box (m).
    boxes: tuple[int, int] = _FAMILY.boxes
    box_height: tuple[float, float] = _FAMILY.box_height
    #: Mountain: the peak's height (m) and spread (m).
    peak: tuple[float, float] = _FAMILY.peak
    sigma: tuple[float, float] = _FAMILY.sigma

    @field_validator("friction", "rise", "boxes", "box_height", "peak", "sigma")
    @classmethod
    def _range(cls, v: tuple[float, float], info: ValidationInfo) -> tuple[float, float]:
        grip = info.field_name == "friction"  # no grip at all is no world to walk in
        if not ((0 < v[0] if grip else 0 <= v[0]) and v[0] <= v[1]):
            raise ValueError(f"terrain.family.{info.field_name} = {list(v)}: must be "
                             f"[low, high] with {'0 <' if grip else '0 <='} low <= high")
        return v

    def family(self) -> TerrainFamily:
        return TerrainFamily(**self.model_dump())


class VaryingSection(Section):
    """The keys of ``[terrain]`` that vary the world (seed 001 6.2; seed 000's moving
    light, in 3-D): every physics environment's terrain has them."""

    #: "none": the one world of the run; "per-generation": one world of the family per
    #: generation, drawn from the run seed and the generation; "per-evaluation": one per
    #: evaluation, drawn from its key. Varied worlds re-score survivors every generation.
    vary: Vary = "none"
    family: FamilySection = Field(default_factory=FamilySection)
    #: Held-out worlds of the family the champion is scored on at the end (best.json's
    #: ``test``: mean, worst and CI); the same worlds for every run.
    test_terrains: int = Field(0, ge=0, le=10_000)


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

    #: The terrain kinds ``evobots evaluate --family`` may test on.
    terrain_kinds: ClassVar[tuple[str, ...]] = ()

    def __init__(self, settings: Any, seed: int) -> None:
        super().__init__(settings, seed)
        self._backend: Backend | None = None
        self._varied: tuple[tuple[int, int], Terrain] | None = None
        self.__dict__.update(self.engine_state())
        if self.vary != "none":  # a survivor's score was another world's: score it again
            self.dynamic = True  # type: ignore[misc]

    # ------------------------------------------------------------------ varying worlds
    @property
    def vary(self) -> Vary:
        v: Vary = getattr(self.settings.terrain, "vary", "none")
        return v

    def terrain_spec(self) -> TerrainSpec:
        """The terrain ``[terrain]`` describes, before any variation."""
        raise NotImplementedError

    def varied_terrain(self, key: np.ndarray | None) -> Terrain | None:
        """The world of the family an evaluation with ``key`` runs on (None when the
        terrain does not vary, or without a key): per generation, from the key's seed and
        generation; per evaluation, from the whole key."""
        if self.vary == "none" or key is None:
            return None
        if self.vary == "per-evaluation":
            return draw(self.terrain_spec(), self.settings.terrain.family.family(),
                        rng_for(key, VARY_STREAM))
        which = (int(key[0]), int(key[1]))
        if self._varied is None or self._varied[0] != which:  # drawn once a generation
            rng = np.random.default_rng(np.random.SeedSequence([*which, VARY_STREAM]))
            self._varied = (which, draw(self.terrain_spec(),
                                        self.settings.terrain.family.family(), rng))
        return self._varied[1]

    def held_out_terrains(self, n: int, kind: str | None = None) -> list[Terrain]:
        """``n`` worlds of the family of this terrain (or of ``kind``, with the run's other
        terrain settings) that no run trains on: the same for every run."""
        spec = self.terrain_spec()
        if kind is not None and kind != spec.kind:
            if kind not in self.terrain_kinds:
                raise UserError(f"--family {kind}: the {self.registered_name} environment's "
                                f"terrains are {', '.join(self.terrain_kinds)}")
            spec = replace(spec, kind=kind)  # type: ignore[arg-type]
        return held_out(spec, self.settings.terrain.family.family(), n)

    def evaluate_on(self, genome: np.ndarray, key: np.ndarray,
                    terrains: Sequence[Terrain]) -> EvalResult:
        """One genome scored on each of ``terrains`` (with its own ``key``)."""
        raise NotImplementedError

    def engine_state(self) -> dict[str, Any]:
        """The attributes that hold engine state, as a fresh process has them: dropped on
        pickling and on :meth:`close`. Subclasses add their compiled worlds and caches.
        The controller encoding goes too: it is rebuilt on first use where it runs."""
        return {"_backend": None, "_encoding": None, "_varied": None}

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
