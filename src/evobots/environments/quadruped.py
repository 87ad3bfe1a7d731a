"""Walking for the thesis quadruped (seed 002): a physics world that scores gaits.

:class:`Quadruped` is the environment for every controller family: it compiles the robot and
terrain once per worker (per individual only when the terrain is laid out anew per
individual), simulates a whole batch per call, and turns each trajectory into a fitness, the
cheat labels and the details stored in ``best.json``. The controller is a part of its own,
picked by ``[controller] kind`` (the sine gait, the thesis's earlier control system, is the
default): its inputs are the robot's control sensors and its outputs the nine joint servos.

Evaluation (thesis 4.3.1, 4.4.1): the robot settles for ``physics.settle`` s with its servos
at mid-range, then runs ``physics.seconds`` (7 s) of simulated time; fitness is the distance
from the start to the end (m) or the speed (cm/s, the thesis's later scoring), in any
direction or along ``fitness.heading_deg``. The anti-cheat sensor on the back zeroes it
(4.4), so does an unstable simulation, and any other label listed in ``fitness.zero_on``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator, model_validator

from ..artifacts import Artifact, Output, ReplayMedia
from ..controllers.base import Controller, ControllerIO, Wrapped
from ..errors import UserError
from ..genomes.base import GenomeSpace
from ..genomes.pair import PairSpace
from ..genomes.strings import IntSpace
from ..problem import Champion, EvalResult, Measure, rng_for
from ..robots.quadruped import (
    LEGS,
    QuadrupedOptions,
    SensorMorphology,
    joint_couplings,
    quadruped_plan,
)
from ..settings import Section
from ..sim import damage as harm
from ..sim import measures as behaviour
from ..sim import reality_gap as reality
from ..sim.backend import (
    Integrator,
    PhysicsOptions,
    Trajectory,
    World,
)
from ..sim.labels import (
    LABELS,
    LabelThresholds,
    displacement,
    labels_from,
    measure,
)
from ..sim.plan import BodyPlan
from ..sim.reality_gap import Gap
from ..sim.replay import Replay
from ..sim.sensors import SENSOR_GROUPS, SensorLayout
from ..sim.terrain import Terrain, TerrainSpec
from .physics import EngineSection, PhysicsEnvironment, VaryingSection, ZeroOnSection

#: Random stream of terrain layouts (apart from anything else seeded by a key or the run).
TERRAIN_STREAM = 0x7E22
#: Stream of rng_for that draws an individual's reality gap (its robot's perturbation and
#: its sensors' noise).
GAP_STREAM = 0x6A9
# The config sections take their defaults from the engine-side dataclasses, so every number
# is written (and documented) once.
_PHYSICS, _ROBOT, _TERRAIN = PhysicsOptions(), QuadrupedOptions(), TerrainSpec()


class PhysicsSection(EngineSection):
    """``[physics]``: engine and evaluation timing."""

    timestep: float = Field(_PHYSICS.timestep, gt=0, le=0.02)
    control_hz: float = Field(50.0, gt=0, le=1000)
    seconds: float = Field(7.0, gt=0, le=600)
    settle: float = Field(_PHYSICS.settle, ge=0, le=10)
    integrator: Integrator = _PHYSICS.integrator
    cone: Literal["pyramidal", "elliptic"] = _PHYSICS.cone
    iterations: int = Field(_PHYSICS.iterations, ge=1, le=1000)
    #: false lets targets outside the joint range reach the servos (for stress tests).
    clamp_ctrl: bool = _PHYSICS.clamp_ctrl
    #: The robot's parts collide with each other (a shin folding onto the body stops there).
    self_collision: bool = True

    @model_validator(mode="after")
    def _whole_substeps(self) -> PhysicsSection:
        k = 1.0 / (self.control_hz * self.timestep)
        if k < 1 - 1e-9 or abs(k - round(k)) > 1e-6:
            raise ValueError(
                f"physics.control_hz = {self.control_hz:g}: the control period must be a whole "
                f"number of physics steps of physics.timestep = {self.timestep:g} s")
        return self

    def options(self) -> PhysicsOptions:
        return PhysicsOptions(timestep=self.timestep, control_dt=1.0 / self.control_hz,
                              integrator=self.integrator, cone=self.cone,
                              iterations=self.iterations, settle=self.settle,
                              clamp_ctrl=self.clamp_ctrl, self_collision=self.self_collision)


class RobotSection(Section):
    """``[robot]``: the quadruped's servos, joint limits and friction (see
    :mod:`evobots.robots.quadruped` for where each default comes from)."""

    stall_torque: float = Field(_ROBOT.stall_torque, gt=0, le=1000)
    no_load_speed: float = Field(_ROBOT.no_load_speed, gt=0, le=1000)
    kp: float = Field(_ROBOT.kp, gt=0, le=1e7)
    armature: float = Field(_ROBOT.armature, ge=0, le=10)
    hip_limit_deg: float = Field(_ROBOT.hip_limit_deg, gt=0, le=180)
    knee_lower_deg: float = Field(_ROBOT.knee_lower_deg, ge=-180, le=180)
    knee_upper_deg: float = Field(_ROBOT.knee_upper_deg, ge=-180, le=180)
    spine_limit_deg: float = Field(_ROBOT.spine_limit_deg, gt=0, le=180)
    #: Front knees bend the other way from the rear ones (the default, front-back symmetric).
    mirror_front_knees: bool = _ROBOT.mirror_front_knees
    foot_friction: float = Field(_ROBOT.foot_friction, ge=0, le=10)
    #: Set for anisotropic feet: the friction for sliding sideways (along the foot's axis).
    foot_friction_lateral: float | None = Field(_ROBOT.foot_friction_lateral, ge=0, le=10)
    body_friction: float = Field(_ROBOT.body_friction, ge=0, le=10)

    @model_validator(mode="after")
    def _knee_range(self) -> RobotSection:
        if self.knee_lower_deg >= self.knee_upper_deg:
            raise ValueError(f"robot.knee_lower_deg = {self.knee_lower_deg:g}: must be below "
                             f"robot.knee_upper_deg = {self.knee_upper_deg:g}")
        return self

    def options(self) -> QuadrupedOptions:
        return QuadrupedOptions(**self.model_dump())


class TerrainSection(VaryingSection):
    """``[terrain]``: the world (see :mod:`evobots.sim.terrain`), and how it varies."""

    #: Seed 001's mountain arena is the creatures' (its start lies on a slope, off the
    #: quadruped's flat start).
    kind: Literal["flat", "stairs", "room", "corridor", "pile"] = "flat"
    #: Random kinds: one layout for the whole run ("run", the thesis default) or a new one
    #: for every individual ("individual", from its evaluation key).
    layout: Literal["run", "individual"] = "run"
    stairs_start: float = Field(_TERRAIN.start, gt=0, le=50)
    steps: int = Field(_TERRAIN.steps, ge=1, le=50)
    rise: float = Field(_TERRAIN.rise, gt=0, le=1)
    tread: float = Field(_TERRAIN.tread, gt=0, le=10)
    room_size: float = Field(_TERRAIN.size, gt=0.5, le=100)
    boxes: int = Field(_TERRAIN.boxes, ge=0, le=500)
    box_size: tuple[float, float] = _TERRAIN.box_size
    box_height: tuple[float, float] = _TERRAIN.box_height
    free_radius: float = Field(_TERRAIN.free_radius, ge=0, le=50)
    corridor_width: float = Field(_TERRAIN.width, gt=0.2, le=20)
    corridor_length: float = Field(_TERRAIN.length, gt=2, le=100)

    @field_validator("box_size", "box_height")
    @classmethod
    def _ordered(cls, v: tuple[float, float], info: ValidationInfo) -> tuple[float, float]:
        if not 0 < v[0] <= v[1]:
            raise ValueError(f"terrain.{info.field_name} = {list(v)}: must be [low, high] "
                             f"with 0 < low <= high")
        return v

    @model_validator(mode="after")
    def _one_variation(self) -> TerrainSection:
        if self.vary != "none" and self.layout != "run":
            raise ValueError(f"terrain.layout = {self.layout!r}: terrain.vary = "
                             f"{self.vary!r} draws every world's layout itself; leave "
                             "layout unset")
        return self

    def spec(self) -> TerrainSpec:
        return TerrainSpec(kind=self.kind, start=self.stairs_start, steps=self.steps,
                           rise=self.rise, tread=self.tread, size=self.room_size,
                           boxes=self.boxes, box_size=self.box_size, box_height=self.box_height,
                           free_radius=self.free_radius, width=self.corridor_width,
                           length=self.corridor_length)


#: The physics labels (sim/labels.py), then the gait's own: ``lame``, a leg that barely
#: moves (seed 002, 2.3.3: gaits that "somewhat resembles crippled animals").
QUADRUPED_LABELS = (*LABELS, "lame")


class FitnessSection(ZeroOnSection):
    """``[fitness]``: what counts as walking well."""

    #: "distance": metres from start to end; "speed": cm/s (the thesis's later scoring).
    measure: Literal["distance", "speed"] = "distance"
    #: Score only progress along this heading (degrees from the robot's forward axis, +x);
    #: unset (or "any") = distance in any direction, as in the thesis.
    heading_deg: float | None = Field(None, ge=-360, le=360)
    #: Reward symmetry (seed 002, 5.2.1): the fitness times (1 - w + w × the gait's
    #: symmetry score, see sim/measures.py gait_symmetry); 0 leaves it alone, 1 scores
    #: speed times symmetry.
    symmetry_reward: float = Field(0.0, ge=0.0, le=1.0)

    @field_validator("heading_deg", mode="before")
    @classmethod
    def _any(cls, v: Any) -> Any:
        return None if isinstance(v, str) and v.strip().lower() == "any" else v
    #: The labels ``zero_on`` may name; the anti-cheat sensor's by default (4.4).
    labels: ClassVar[tuple[str, ...]] = QUADRUPED_LABELS
    zero_on: list[str] = Field(default_factory=lambda: ["back-contact", "unstable"])


class DamageSection(Section):
    """``[damage]``: what is broken (see :mod:`evobots.sim.damage`): ``spec`` such as
    ``"missing:FL"`` or ``"weak:RR_hip=0.3,friction=0.3"``."""

    spec: str


class RobustnessSection(Section):
    """``[robustness]``: the reality gap (seed 001, 6.2; Jakobi's noise), see
    :mod:`evobots.sim.reality_gap`. ``mode = "train"`` perturbs every evaluation (domain
    randomisation), each individual's draw its own; ``"test"`` leaves training alone and
    gives ``evobots robustness`` its defaults."""

    mode: Literal["train", "test"] = "test"
    #: Uniform factors 1 ± this: each link's mass, the ground's friction, each servo's torque.
    mass: float = Field(0.1, ge=0.0, lt=1.0)
    friction: float = Field(0.2, ge=0.0, lt=1.0)
    strength: float = Field(0.2, ge=0.0, lt=1.0)
    #: Gaussian noise on every sensor reading (std, in the controller's sensor units).
    sensor_noise: float = Field(0.02, ge=0.0, le=10.0)
    #: Control steps between a target and the servo acting on it.
    latency: int = Field(1, ge=0, le=100)
    #: The servos' dead band, a fraction of each joint's range (an AX-12's compliance
    #: margin of 1 of its 1,024 steps over 300 degrees, about 1% of a 90 degree joint).
    dead_band: float = Field(0.01, ge=0.0, le=0.5)
    #: ``mode = "train"``: robots across the gap each walk is scored on, each drawn on its
    #: own; the fitness is their mean (one draw lets a lucky robot crown a gait).
    draws: int = Field(1, ge=1, le=1000)
    #: Robots across the gap the champion is scored on at the end (best.json's
    #: ``robustness``: its transfer score on the run's engine); 0: none.
    test_samples: int = Field(0, ge=0, le=100_000)

    def gap(self) -> Gap:
        return Gap(self.mass, self.friction, self.strength, self.sensor_noise, self.latency,
                   self.dead_band)


_MORPHOLOGY = SensorMorphology()


class SensorSection(Section):
    """``[sensor]``: evolved sensor morphology (seed 002, 5.2.3): with ``evolve``, the two
    distance rays' mounts on the torso's front face and their aim, and which feet have a
    touch sensor, are genes next to the controller's (see
    :class:`evobots.robots.quadruped.SensorMorphology`)."""

    evolve: bool = False
    #: Values each mount and aim gene may take, evenly spaced over its range.
    levels: int = Field(_MORPHOLOGY.levels, ge=2, le=4096)
    #: Ray aims: yaw left of straight ahead and pitch up, each [low, high] degrees.
    yaw_deg: tuple[float, float] = _MORPHOLOGY.yaw_deg
    pitch_deg: tuple[float, float] = _MORPHOLOGY.pitch_deg
    #: Whether each foot's touch sensor is a gene too (there or not).
    touch: bool = _MORPHOLOGY.touch

    @field_validator("yaw_deg", "pitch_deg")
    @classmethod
    def _aim(cls, v: tuple[float, float], info: ValidationInfo) -> tuple[float, float]:
        limit = 180.0 if info.field_name == "yaw_deg" else 90.0
        if not -limit <= v[0] <= v[1] <= limit:
            raise ValueError(f"sensor.{info.field_name} = {list(v)}: must be [low, high] "
                             f"with -{limit:g} <= low <= high <= {limit:g}")
        return v

    def morphology(self) -> SensorMorphology:
        return SensorMorphology(self.levels, self.yaw_deg, self.pitch_deg, self.touch)


class QuadrupedSettings(Section):
    physics: PhysicsSection = Field(default_factory=PhysicsSection)  # type: ignore[arg-type]
    robot: RobotSection = Field(default_factory=RobotSection)  # type: ignore[arg-type]
    terrain: TerrainSection = Field(default_factory=TerrainSection)  # type: ignore[arg-type]
    fitness: FitnessSection = Field(default_factory=FitnessSection)  # type: ignore[arg-type]
    #: Unset (the default): the robot is whole.
    damage: DamageSection | None = None
    #: Unset (the default): the nominal physics, always.
    robustness: RobustnessSection | None = None
    sensor: SensorSection = Field(default_factory=SensorSection)  # type: ignore[arg-type]


@dataclass(frozen=True)
class SelectedIO(ControllerIO):
    """The inputs of a controller that reads a chosen part of the robot's sensors."""

    selected: bool = True


class SelectedSensors(Wrapped):
    """A controller batch fed only some columns of the robot's sensor vector: ``columns``
    ``(S,)`` for every row, or ``(n, S)`` each row its own (a robot whose sensors evolved),
    where -1 feeds 0 (a sensor that robot does not have)."""

    def __init__(self, inner: Controller, columns: np.ndarray) -> None:
        super().__init__(inner)
        self.columns = np.asarray(columns, dtype=np.int64)
        self._rows = np.arange(inner.n)[:, None] if self.columns.ndim == 2 else None

    def __call__(self, t: float, sensors: np.ndarray) -> np.ndarray:
        s = np.asarray(sensors)
        if self._rows is None:
            return self.inner(t, s[:, self.columns])
        padded = np.concatenate([s, np.zeros((len(s), 1))], axis=1)  # column -1 reads 0
        return self.inner(t, padded[self._rows, self.columns])

    def open_loop(self, times: np.ndarray) -> np.ndarray | None:
        return self.inner.open_loop(times)

    def take(self, rows: np.ndarray) -> SelectedSensors:
        own = self.columns if self._rows is None else self.columns[np.asarray(rows)]
        return SelectedSensors(self.inner.take(rows), own)


class Quadruped(PhysicsEnvironment):
    """The physics, fitness and outputs of quadruped walking, for any controller kind."""

    Settings: ClassVar[type[Section]] = QuadrupedSettings
    controllers: ClassVar[tuple[str, ...]] = ("*",)
    default_controller: ClassVar[str | None] = "sine"
    renamed: ClassVar[dict[str, str]] = {"physics.backend": "physics.engine"}
    export_formats: ClassVar[tuple[str, ...]] = ("mjcf",)
    thresholds: ClassVar[LabelThresholds] = LabelThresholds()
    label_names: ClassVar[tuple[str, ...]] = QUADRUPED_LABELS
    terrain_kinds: ClassVar[tuple[str, ...]] = ("flat", "stairs", "room", "corridor", "pile")
    measures: ClassVar[dict[str, Measure]] = {
        "duty-factor": Measure(("FL", "FR", "RL", "RR"), ((0.0, 1.0),) * 4,
                               "the fraction of the time each foot touches the ground"),
        "final-xy": Measure(("x", "y"), ((-3.0, 3.0),) * 2,
                            "the displacement of the torso (m)"),
        "heading": Measure(("",), ((-180.0, 180.0),), "how far it turned (degrees)"),
        "body-height": Measure(("",), ((0.0, 0.3),), "the torso's mean height (m)"),
    }
    #: Each measure's function of a trajectory.
    _measure_of: ClassVar[dict[str, Any]] = {
        "duty-factor": behaviour.duty_factor, "final-xy": behaviour.final_xy,
        "heading": behaviour.heading, "body-height": behaviour.body_height,
    }

    def __init__(self, settings: Any, seed: int) -> None:
        self._world: World | None
        self._plan: BodyPlan | None
        #: The world of the last generation seen, by (seed, generation), when it varies.
        self._generation_world: tuple[tuple[int, int], World] | None
        super().__init__(settings, seed)
        self.check_terrain()
        self.check_sensors()

    def check_sensors(self) -> None:
        """Refuse evolved sensors that no controller reads, in one line."""
        if not self.settings.sensor.evolve:
            return
        reads = getattr(self.settings.controller, "sensors", False)
        if reads is True or (isinstance(reads, list) and {"rays", "touch"} & set(reads)):
            return
        shown = str(reads).lower() if isinstance(reads, bool) else repr(reads)
        raise UserError(f"sensor.evolve = true: controller.sensors = {shown} reads no ray "
                        "or touch sensor; set controller.sensors = true (or a list with "
                        "\"rays\" or \"touch\")")

    def engine_state(self) -> dict[str, Any]:
        return {**super().engine_state(), "_world": None, "_plan": None,
                "_generation_world": None}

    # ------------------------------------------------------------------ controller
    def sensor_columns(self) -> np.ndarray | None:
        """The control sensors the controller reads when ``controller.sensors`` names groups
        (seed 002, 4.9: the joint angles only), as positions in the robot's sensor vector;
        None when it reads all of them or none."""
        groups = getattr(self.settings.controller, "sensors", None)
        if not isinstance(groups, list):
            return None
        for g in groups:
            if g not in SENSOR_GROUPS:
                raise UserError(f"controller.sensors: unknown sensor {g!r}; the quadruped's "
                                f"are {', '.join(SENSOR_GROUPS)}")
        return SensorLayout.from_plan(self.plan).columns(groups)

    def controller_io(self) -> ControllerIO:
        names = SensorLayout.from_plan(self.plan).names
        outputs = tuple(a.joint for a in self.plan.actuators)
        columns = self.sensor_columns()
        couplings = joint_couplings(outputs)
        if columns is None:
            return ControllerIO(names, outputs, self.physics.control_dt, couplings=couplings)
        return SelectedIO(tuple(names[i] for i in columns), outputs, self.physics.control_dt,
                          couplings=couplings)

    def controller(self, genomes: np.ndarray,
                   plans: list[BodyPlan] | None = None) -> Controller:
        """The controllers of a batch of genomes (reading only the sensors they select,
        wherever each robot's evolved sensors are; ``plans``: the genomes' robots, when
        the caller has placed them already)."""
        genomes = np.atleast_2d(genomes)
        ctrl = self.encoding.controller(self.controller_genome(genomes))
        columns = self.sensor_columns()
        if self.morphology is None:
            return ctrl if columns is None else SelectedSensors(ctrl, columns)
        full = SensorLayout.from_plan(self.plan).names
        picked = np.arange(len(full)) if columns is None else columns
        rows = []
        for plan in plans if plans is not None else [self.plan_of(g) for g in genomes]:
            own = {n: i for i, n in enumerate(SensorLayout.from_plan(plan).names)}
            rows.append([own.get(full[k], -1) for k in picked])
        return SelectedSensors(ctrl, np.array(rows, dtype=np.int64).reshape(len(genomes), -1))

    # ------------------------------------------------------------------ evolved sensors
    @property
    def morphology(self) -> SensorMorphology | None:
        """Where the sensors may go when they evolve (``sensor.evolve``), else None."""
        section = self.settings.sensor
        return section.morphology() if section.evolve else None

    @property
    def space(self) -> GenomeSpace:
        """The controller's genes, followed by the sensors' when they evolve."""
        morph = self.morphology
        if morph is None:
            return self.encoding.space
        return PairSpace(self.encoding.space, IntSpace(morph.alphabet))

    def controller_genome(self, genome: np.ndarray) -> np.ndarray:
        if self.morphology is None:
            return genome
        return np.asarray(genome)[..., : self.encoding.space.width]

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        pop = self.encoding.initial_population(rng, n)
        morph = self.morphology
        if morph is None:
            return pop
        space = self.space
        assert isinstance(space, PairSpace)
        return space.join(pop, space.second.sample(rng, n))

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        out = super().decode(genome)
        morph = self.morphology
        if morph is not None:
            out = {"controller": out, "sensors": morph.describe(self.plan_of(genome))}
        return out

    def _note(self, champion: Champion) -> str:
        note = super()._note(champion)
        if self.gap is not None:  # bred across the reality gap
            draws = self.settings.robustness.draws
            each = f", the mean of {draws} robots a walk" if draws > 1 else ""
            note += f"; trained across the reality gap ({self.gap.describe()}{each})"
        morph = self.morphology
        if morph is not None:
            note += f"; its sensors: {morph.describe(self.plan_of(champion.genome))}"
        return note

    def plan_of(self, genome: np.ndarray) -> BodyPlan:
        """The robot of one genome: :attr:`plan`, its sensors placed as the genome says when
        they evolve."""
        morph = self.morphology
        if morph is None:
            return self.plan
        genes = np.asarray(genome)[self.encoding.space.width :]
        return morph.placed(self.plan, [int(g) for g in genes])

    # ------------------------------------------------------------------ body
    @property
    def plan(self) -> BodyPlan:
        """The robot, damaged as ``[damage]`` says."""
        if self._plan is None:
            plan = quadruped_plan(self.settings.robot.options())
            section = self.settings.damage
            if section is not None:
                plan = harm.apply(plan, self.damages(section.spec, plan))
            self._plan = plan
        return self._plan

    @staticmethod
    def damages(spec: str, plan: BodyPlan | None = None) -> tuple[harm.Damage, ...]:
        """The damages of ``spec`` on the quadruped (legs FL, FR, RL, RR; servos FL_hip, ...,
        spine), or a one-line :class:`UserError` naming ``damage.spec``."""
        plan = plan or quadruped_plan(QuadrupedOptions())
        try:
            return harm.parse(spec, plan, {leg: f"{leg}_shin" for leg in LEGS})
        except harm.DamageError as e:
            raise UserError(f"damage.spec: {e}") from None

    def terrain_spec(self) -> TerrainSpec:
        spec: TerrainSpec = self.settings.terrain.spec()
        return spec

    def terrain(self, key: np.ndarray | None = None) -> Terrain:
        """The terrain an individual with ``key`` is evaluated on."""
        varied = self.varied_terrain(key)
        if varied is not None:
            return varied
        spec = self.terrain_spec()
        if not spec.random:
            return spec.build()
        if self.settings.terrain.layout == "individual" and key is not None:
            return spec.build(rng_for(key, TERRAIN_STREAM))
        return spec.build(np.random.default_rng(np.random.SeedSequence([self.seed,
                                                                        TERRAIN_STREAM])))

    def check_terrain(self) -> None:
        """Raise a one-line :class:`UserError` when the terrain settings would start the robot
        inside an obstacle or leave no room for the random boxes."""
        t = self.settings.terrain
        reach = self.plan.horizontal_reach()
        need = f"the robot reaches {reach:.2f} m from its centre and must start clear"
        side = self.plan.horizontal_reach(axis=1)
        if t.kind in ("corridor", "pile") and t.corridor_width / 2 < side:
            raise UserError(f"terrain.corridor_width = {t.corridor_width:g}: the robot is "
                            f"{2 * side:.2f} m wide and must start clear of the walls")
        if t.kind in ("room", "corridor"):
            if t.free_radius < reach:
                raise UserError(f"terrain.free_radius = {t.free_radius:g}: {need} of the "
                                f"boxes (at least {reach:.2f})")
            room = t.room_size / 2 if t.kind == "room" else t.corridor_length
            if t.free_radius >= room:
                key = "terrain.room_size / 2" if t.kind == "room" else "terrain.corridor_length"
                raise UserError(f"terrain.free_radius = {t.free_radius:g}: must be below "
                                f"{key} = {room:g}, or no box fits outside the free centre")
        elif t.kind == "stairs" and t.stairs_start < reach:
            raise UserError(f"terrain.stairs_start = {t.stairs_start:g}: {need} of the "
                            f"first step (at least {reach:.2f})")

    @property
    def per_individual(self) -> bool:
        """Whether every evaluation has a world of its own."""
        t = self.settings.terrain
        return (self.vary == "per-evaluation"
                or (t.spec().random and t.layout == "individual"))

    @property
    def keyed(self) -> bool:
        """Whether the world depends on the evaluation key."""
        return self.per_individual or self.vary == "per-generation"

    def world(self, key: np.ndarray | None = None) -> World:
        if self.per_individual:
            return self.backend.compile(self.plan, self.terrain(key), self.physics)
        if self.vary == "per-generation" and key is not None:
            # A generation's individuals share its world: compiled once, when it starts.
            which = (int(key[0]), int(key[1]))
            if self._generation_world is None or self._generation_world[0] != which:
                world = self.backend.compile(self.plan, self.terrain(key), self.physics)
                self._generation_world = (which, world)
            return self._generation_world[1]
        if self._world is None:
            self._world = self.backend.compile(self.plan, self.terrain(), self.physics)
        return self._world

    # ------------------------------------------------------------------ evaluation
    @property
    def gap(self) -> Gap | None:
        """The reality gap every evaluation crosses (``[robustness] mode = "train"``), else
        None."""
        section = self.settings.robustness
        return section.gap() if section is not None and section.mode == "train" else None

    def simulate(self, genomes: np.ndarray, keys: np.ndarray,
                 controller: Controller | None = None, gap: Gap | None = None,
                 draws: Sequence[int] | None = None) -> list[Trajectory]:
        """Trajectories of a batch; ``gap`` (default :attr:`gap`): each individual on its
        own perturbed robot, through imperfect servos, drawn from its key (and its row's
        entry of ``draws``: which of the key's robots, 0 by default)."""
        genomes = np.atleast_2d(genomes)
        gap = gap if gap is not None else self.gap
        rngs: list[np.random.Generator] = []
        if gap is not None:
            # A key's first robot keeps the stream it always had; robot d > 0 is its
            # sub-stream d.
            which = [0] * len(keys) if draws is None else [int(d) for d in draws]
            rngs = [rng_for(k, GAP_STREAM, *([d] if d else []))
                    for k, d in zip(keys, which, strict=True)]
        # Robots of their own: each one's evolved sensors, or its perturbation of the gap.
        plans = ([self.plan_of(g) for g in genomes]
                 if self.morphology is not None and controller is None else None)
        ctrl = controller if controller is not None else self.controller(genomes, plans)
        if gap is not None and gap.touches_plan:
            plans = [reality.apply(p, reality.draw(gap, p, r)) for p, r in
                     zip(plans or [self.plan] * len(keys), rngs, strict=True)]
        if plans is not None:
            worlds: World | list[World] = [
                self.backend.compile(p, self.terrain(k), self.physics)
                for p, k in zip(plans, keys, strict=True)]
        else:
            worlds = [self.world(k) for k in keys] if self.keyed else self.world()
        if gap is not None and gap.touches_controller:
            ctrl = reality.ImperfectServos(ctrl, gap, rngs)
        return self.backend.simulate(worlds, ctrl, self.settings.physics.seconds)

    def evaluate_under(self, genomes: np.ndarray, keys: np.ndarray, gap: Gap) -> EvalResult:
        """Fitness of a batch across ``gap`` (each row's draw from its key), whatever the
        config's mode: what ``evobots robustness`` scores a champion by."""
        return self._scored(self.simulate(genomes, keys, gap=gap))

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        section = self.settings.robustness
        k = section.draws if self.gap is not None and section is not None else 1
        if k == 1:
            return self._scored(self.simulate(genomes, keys))
        # Domain randomisation over k robots a walk: every genome on the k robots its key
        # draws, all of them one batch.
        n = len(genomes)
        res = self._scored(self.simulate(np.repeat(genomes, k, 0), np.repeat(keys, k, 0),
                                         draws=np.tile(np.arange(k), n).tolist()))
        return res.over_draws(k)

    def evaluate_on(self, genome: np.ndarray, key: np.ndarray,
                    terrains: Sequence[Terrain]) -> EvalResult:
        genomes = np.repeat(np.atleast_2d(genome), len(terrains), 0)
        worlds = [self.backend.compile(self.plan_of(genome), t, self.physics) for t in terrains]
        return self._scored(self.backend.simulate(worlds, self.controller(genomes),
                                                  self.settings.physics.seconds))

    def evaluate_controller(self, controller: Controller,
                            keys: np.ndarray | None = None) -> EvalResult:
        """Score a hand-made controller batch (tests, baselines)."""
        if keys is None:
            keys = np.zeros((controller.n, 3), dtype=np.int64)
        return self._scored(self.simulate(np.zeros((controller.n, 0)), keys, controller))

    def _scored(self, trajs: list[Trajectory]) -> EvalResult:
        scored = [self.score(t) for t in trajs]
        names = self.measure_names
        measures = (np.array([np.concatenate([self._measure_of[m](t) for m in names])
                              for t in trajs]) if names else None)
        return EvalResult(np.array([f for f, _ in scored]), [info for _, info in scored],
                          measures)

    def score(self, traj: Trajectory) -> tuple[float, dict[str, Any]]:
        """(fitness, info) of one trajectory."""
        f = self.settings.fitness
        m = measure(traj, self.physics.control_dt, self.thresholds)
        labels = labels_from(m, self.thresholds)
        symmetry = self.symmetry(traj) if m["finite"] else None
        if symmetry is not None and symmetry["lame"]:
            labels.append("lame")
        disp = displacement(traj) if m["finite"] else np.zeros(2)
        value = self.progress(disp)
        seconds = self.settings.physics.seconds
        unrewarded = value
        if f.symmetry_reward:
            score = symmetry["score"] if symmetry is not None else 0.0
            value *= 1.0 - f.symmetry_reward + f.symmetry_reward * score
        zeroed = "unstable" in labels or any(lb in labels for lb in f.zero_on)
        info = {
            "distance": round(float(np.linalg.norm(disp)), 5),
            "displacement": [round(float(x), 5) for x in disp],
            "speed_cm_s": round(100.0 * float(np.linalg.norm(disp)) / seconds, 4),
            "labels": labels,
            "no_foot_fraction": round(m["no_foot_fraction"], 4),
            "airborne_fraction": round(m["airborne_fraction"], 4),
            "body_contact_fraction": round(m["body_contact_fraction"], 4),
            "lift_fraction": round(m["lift_fraction"], 4),
            "min_up": round(m["min_up"], 4),
            "zeroed": zeroed,
        }
        if symmetry is not None:
            info["symmetry"] = symmetry
        if f.symmetry_reward:  # what the walk scores without the reward, for tables
            info["unrewarded"] = 0.0 if zeroed else round(unrewarded, 6)
        return (0.0 if zeroed else value), info

    def progress(self, disp: np.ndarray) -> float:
        """The fitness of a horizontal displacement ``disp`` (m) over the walk, before any
        zeroing or reward: metres or cm/s, in any direction or along ``heading_deg``."""
        f = self.settings.fitness
        if f.heading_deg is None:
            progress = float(np.linalg.norm(disp))
        else:
            h = math.radians(f.heading_deg)
            progress = max(0.0, float(disp[0] * math.cos(h) + disp[1] * math.sin(h)))
        seconds = self.settings.physics.seconds
        return progress if f.measure == "distance" else 100.0 * progress / seconds

    @functools.cached_property
    def _leg_angles(self) -> tuple[int, dict[str, list[int]] | None]:
        """The sensor vector's width and each leg's hip and knee angle columns in it
        (None for a robot without every one), found once: every walk's score reads them."""
        names = SensorLayout.from_plan(self.plan).names
        cols = {leg: [f"{leg}_{part}_angle" for part in ("hip", "knee")] for leg in LEGS}
        if not all(c in names for leg in cols.values() for c in leg):
            return len(names), None
        return len(names), {leg: [names.index(c) for c in want] for leg, want in cols.items()}

    def symmetry(self, traj: Trajectory) -> dict[str, Any] | None:
        """How symmetric the walk was (:func:`evobots.sim.measures.gait_symmetry` of the
        legs' joint angles); None for a robot without every leg's angle sensors."""
        width, legs = self._leg_angles
        # Evolved sensors may leave touch sensors out, after the angles: a narrower vector.
        if legs is None or traj.sensors.shape[1] < width - len(LEGS) * bool(self.morphology):
            return None
        return behaviour.gait_symmetry({leg: traj.sensors[:, c] for leg, c in legs.items()})

    # ------------------------------------------------------------------ outputs
    def replay(self, champion: Champion, seconds: float | None = None, fps: int = 30) -> Replay:
        """Re-simulate the champion exactly as it was evaluated (its key, its terrain),
        recording poses at ``fps``; ``seconds`` beyond the evaluation just keeps going."""
        key = np.asarray(champion.key)
        world = (self.world(key) if self.morphology is None else self.backend.compile(
            self.plan_of(champion.genome), self.terrain(key), self.physics))
        ctrl = self.controller(np.atleast_2d(champion.genome))
        secs = self.settings.physics.seconds if seconds is None else seconds
        poses, traj = self.backend.record(world, ctrl, secs, fps)
        # Over the evaluation's length the replay scores exactly as the evaluation did.
        info = self.score(traj)[1] if secs == self.settings.physics.seconds else {}
        return self.replay_of(world, poses, champion, fps, info)

    def write_outputs(self, run_dir: Path, champion: Champion,
                      quiet: bool = False) -> list[Output]:
        """``robot.json`` and ``replay.npz``, and the replay to film (``champion.png``,
        ``champion.mp4``)."""
        robot, saved = self.write_body_and_replay(run_dir, self.plan_of(champion.genome),
                                                  champion)
        return [robot, saved, ReplayMedia(saved)]

    def model_text(self, champion: Champion, fmt: str) -> str:
        """The champion's robot and terrain as a model file (MJCF)."""
        if fmt not in self.backend.formats:
            raise UserError(f"--format {fmt}: the {self.backend.name} backend writes "
                            f"{', '.join(self.backend.formats)}")
        return self.backend.export(self.plan_of(champion.genome),
                                   self.terrain(np.asarray(champion.key)),
                                   self.physics, fmt)

    def export(self, champion: Champion, fmt: str, out: Path) -> Path | Artifact:
        if fmt not in type(self).export_formats:  # the controller's code
            return super().export(champion, fmt, out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(self.model_text(champion, fmt))
        return out
