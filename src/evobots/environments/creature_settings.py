"""The creature environment's config sections: ``[dna]`` (the genome and how its genes
decode), ``[physics]`` (engine, fidelity mode, timing), ``[terrain]`` (flat ground or seed
001's mountain arena) and ``[fitness]`` (the measure bred for)."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..errors import UserError
from ..settings import Section
from ..sim.backend import PhysicsOptions
from ..sim.labels import CREATURE_LABELS
from ..sim.terrain import TerrainSpec
from .physics import EngineSection, VaryingSection, ZeroOnSection

Mode = Literal["compat", "default"]
Measure = Literal["distance", "framework-distance", "max-distance", "final-height",
                  "max-height", "climb"]
#: Every measure a creature's info records, by name (each described in the module docstring).
MEASURES: tuple[str, ...] = ("distance", "framework-distance", "max-distance",
                             "final-height", "max-height", "climb")


class DnaSection(Section):
    """``[dna]``: the genome (see :mod:`evobots.genomes.creature`)."""

    #: Genes of a random creature of generation 0 (the framework starts with 3).
    start_genes: int = Field(3, ge=1, le=64)
    min_genes: int = Field(1, ge=1, le=64)
    max_genes: int = Field(12, ge=1, le=64)
    #: Links after recurrence at most; beyond it the extra links are dropped.
    max_links: int = Field(64, ge=1, le=512)
    #: Chance per creature of losing one gene and of gaining a random one.
    shrink_rate: float = Field(0.25, ge=0, le=1)
    grow_rate: float = Field(0.1, ge=0, le=1)
    #: Seed generation 0 with this DNA (a list of genes of 17 values in [0, 1)), as
    #: ``evobots import-dna`` does; empty: random creatures.
    initial: list[list[float]] = Field(default_factory=list)
    #: How genes decode: a named variant of the framework's ``get_gene_spec`` ("1/4", the
    #: common one; "2/3", "2/2", "1/3-r0.5") or a table of per-gene scales, e.g.
    #: ``{ "link-length" = 2, "link-recurrence" = 3 }`` (see docs/creatures.md).
    gene_spec: str | dict[str, float] = "1/4"

    @field_validator("gene_spec")
    @classmethod
    def _spec(cls, v: str | dict[str, float]) -> str | dict[str, float]:
        from ..genomes.creature import gene_scales

        try:
            gene_scales(v)
        except ValueError as e:
            raise ValueError(f"dna.gene_spec: {e}") from None
        return v

    def scales(self) -> np.ndarray:
        from ..genomes.creature import gene_scales

        return gene_scales(self.gene_spec)

    @model_validator(mode="after")
    def _counts(self) -> DnaSection:
        if not self.min_genes <= self.start_genes <= self.max_genes:
            raise ValueError(f"dna.start_genes = {self.start_genes}: must be within "
                             f"[dna.min_genes, dna.max_genes] = [{self.min_genes}, "
                             f"{self.max_genes}]")
        for i, gene in enumerate(self.initial):
            if len(gene) != 17:
                raise ValueError(f"dna.initial[{i}]: a gene has 17 values, not {len(gene)}")
            if not all(0.0 <= v <= 1.0 for v in gene):
                raise ValueError(f"dna.initial[{i}]: values must be in [0, 1]")
        if len(self.initial) > self.max_genes:
            raise ValueError(f"dna.initial: {len(self.initial)} genes, more than "
                             f"dna.max_genes = {self.max_genes}")
        return self


class CreaturePhysics(EngineSection):
    """``[physics]``: engine, fidelity mode and evaluation timing. Unset timing keys take the
    mode's values (compat: the framework's 240 Hz, 24-step motor updates, 10 s, gravity 10,
    no settle; default: 200 Hz, the same motor rate, 10 s, gravity 9.81, 0.5 s settle)."""

    mode: Mode = "default"
    seconds: float = Field(10.0, gt=0, le=600)
    timestep: float | None = Field(None, gt=0, le=0.02)
    control_hz: float = Field(10.0, gt=0, le=1000)
    settle: float | None = Field(None, ge=0, le=10)
    gravity: float | None = Field(None, ge=0, le=100)
    self_collision: bool = False

    def options(self) -> PhysicsOptions:
        compat = self.mode == "compat"
        timestep = self.timestep or (1 / 240 if compat else 1 / 200)
        control_dt = 1.0 / self.control_hz
        k = control_dt / timestep
        if k < 1 - 1e-9 or abs(k - round(k)) > 1e-6:
            raise UserError(f"physics.control_hz = {self.control_hz:g}: the control period must "
                            f"be a whole number of physics steps of {timestep:g} s")
        if compat and self.engine == "pybullet" and self.timestep not in (None, 1 / 240):
            raise UserError(f"physics.timestep = {self.timestep:g}: compat mode on PyBullet "
                            "steps as the framework does, at PyBullet's 1/240 s; unset it "
                            "or use physics.mode = \"default\"")
        if compat and self.engine == "pybullet" and self.settle:
            raise UserError(f"physics.settle = {self.settle:g}: compat mode on PyBullet starts "
                            "the clock as the framework does, at the drop; unset it or use "
                            "physics.mode = \"default\"")
        settle = self.settle if self.settle is not None else (0.0 if compat else 0.5)
        gravity = self.gravity if self.gravity is not None else (10.0 if compat else 9.81)
        return PhysicsOptions(timestep=timestep, control_dt=round(k) * timestep,
                              settle=settle, gravity=gravity,
                              self_collision=self.self_collision)


class ArenaSection(VaryingSection):
    """``[terrain]``: flat ground or seed 001's mountain arena (see
    :mod:`evobots.sim.terrain`), and how it varies."""

    #: ``framework-mountain``: the coursework's own arena and ``gaussian_pyramid`` mesh
    #: (in compat mode on PyBullet, loaded as the framework loads it).
    kind: Literal["flat", "mountain", "framework-mountain"] = "mountain"
    peak: float = Field(5.0, gt=0, le=50)
    sigma: float = Field(2.5, gt=0, le=50)
    #: The square the height field covers. Compat: the framework's 10 m mesh, whose edge
    #: is a 0.68 m cliff (and its spawn point sits on it); unset otherwise: the whole
    #: arena, so the mountain's foot runs out smoothly into the floor.
    mountain_size: float | None = Field(None, gt=0, le=200)
    arena: float = Field(20.0, gt=1, le=200)
    #: Metres between height samples; unset: a 101 × 101 grid.
    resolution: float | None = Field(None, ge=0.01, le=2)
    rocks: int = Field(0, ge=0, le=500)
    #: Rocks laid out once per run ("run") or anew for every individual ("individual").
    layout: Literal["run", "individual"] = "run"
    #: Where the creature starts (x, y) and, when set, its root's height. Unset: the
    #: framework's spawns in compat mode, (0, 0, 2.5) on flat ground (``run_creature``)
    #: and (5, -4, 1) on a mountain; in default mode (5, -4) just above the ground.
    start: tuple[float, float] | None = None
    start_z: float | None = Field(None, ge=0, le=100)

    def start_xy(self, compat: bool) -> tuple[float, float]:
        if self.start is not None:
            return self.start
        return (0.0, 0.0) if compat and self.kind == "flat" else (5.0, -4.0)

    def spawn_z(self, compat: bool) -> float | None:
        if self.start_z is not None or not compat:
            return self.start_z
        return 2.5 if self.kind == "flat" else 1.0

    def spec(self, compat: bool) -> TerrainSpec:
        size = self.mountain_size or (10.0 if compat else self.arena)
        return TerrainSpec(kind=self.kind, arena=self.arena, peak=self.peak, sigma=self.sigma,
                           mountain_size=size, resolution=self.resolution or size / 100,
                           rocks=self.rocks, start_xy=self.start_xy(compat),
                           start_z=self.spawn_z(compat))


class FitnessSection(ZeroOnSection):
    """``[fitness]``: what the creature is bred for."""

    measure: Measure = "climb"
    #: Seconds at the start that ``climb``, ``max-height`` and ``max-distance`` ignore (a
    #: creature dropped on a slope must not score the height it was dropped at).
    settle: float = Field(1.0, ge=0, le=600)

    @field_validator("measure", mode="before")
    @classmethod
    def _alias(cls, v: Any) -> Any:
        # "height-naive" was this measure's first name; it is the highest root, not pos[2].
        return "max-height" if v == "height-naive" else v
    #: The labels ``zero_on`` may name.
    labels: ClassVar[tuple[str, ...]] = CREATURE_LABELS


class CreatureSettings(Section):
    dna: DnaSection = Field(default_factory=DnaSection)  # type: ignore[arg-type]
    physics: CreaturePhysics = Field(default_factory=CreaturePhysics)  # type: ignore[arg-type]
    terrain: ArenaSection = Field(default_factory=ArenaSection)  # type: ignore[arg-type]
    fitness: FitnessSection = Field(default_factory=FitnessSection)  # type: ignore[arg-type]
