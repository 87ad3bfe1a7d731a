"""Seed 000's light-seeking LEGO Scout, bred from behaviour blocks.

The environment is ``light-field``; its controller is ``[controller] kind = "blocks"``: a
genome is a string of ``controller.length`` blocks (symbols 0..K-1 for B01..BK of the
chosen block set). Each string drives a simulated Scout on a black field with one light
(:mod:`evobots.sim.field2d`); its fitness is the sum of the colour codes of the pixels it
passes over. Where the light is:

- ``fixed``: always at ``light.positions[0]``. Strings over-adapt to it: the seed's
  "B07B01B04B03" happens to drive the right way without ever looking for the light.
- ``cycle``: generation g is scored with the light at ``positions[g % len(positions)]``
  (three positions by default, the seed's final program), so survivors are re-scored every
  generation (``dynamic``) and the fitness graph saw-tooths.
- ``all``: every string is scored on every position and the scores are averaged.

Outputs: ``path.png`` (the champion's path, one panel per light position), ``best.lasm`` (a
LEGO Scout assembler program, also ``evobots export RUN_DIR --format lasm``) and, with
``output.gif = true``, ``path.gif``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..artifacts import Artifact, Output
from ..controllers.base import ControllerIO
from ..controllers.block_program import BlockProgram, BlocksEncoding
from ..controllers.blocks import BlockSet
from ..genomes import PAD
from ..problem import Champion, Environment, EvalResult, Measure
from ..settings import Section
from ..sim.field2d import DT, Arena, Rollout, World, path_fitness, simulate

#: About 140 px from the start (ahead right, ahead left, behind right): reached within a block
#: or two, as in the seed's strings (see docs/light-seeker.md, "What was changed").
DEFAULT_POSITIONS = [(430.0, 150.0), (200.0, 170.0), (395.0, 360.0)]
#: A light position none of the modes trains on (behind left), for generalisation checks.
UNSEEN_POSITION = (215.0, 330.0)


class LightSection(Section):
    """``[light]``: where the light is and how it is drawn."""

    mode: Literal["fixed", "cycle", "all"] = "cycle"
    #: Light positions (x, y) in pixels; ``fixed`` uses the first.
    positions: list[tuple[float, float]] = Field(
        default_factory=lambda: list(DEFAULT_POSITIONS), min_length=1, max_length=64)
    #: Outer radius of the drawn light, pixels.
    radius: float = Field(80.0, gt=0.0, le=10_000.0)
    #: Colour codes of the bands from the outside in; the last is the core.
    bands: list[int] = Field(default_factory=lambda: [1, 4, 6, 12, 14, 15], min_length=1,
                             max_length=64)

    @field_validator("bands")
    @classmethod
    def _codes(cls, v: list[int]) -> list[int]:
        for i, c in enumerate(v):
            if not 0 <= c <= 15:
                raise ValueError(f"light.bands[{i}] = {c}: must be a colour code in [0, 15]")
            if c == 10:
                raise ValueError(f"light.bands[{i}] = 10: colour 10 is the robot's own path, "
                                 "which fitness ignores")
        return v


class FieldSection(Section):
    """``[field]``: the field's size and the robot's start pose."""

    width: int = Field(640, ge=16, le=4096)
    height: int = Field(480, ge=16, le=4096)
    start: tuple[float, float] = (320.0, 240.0)
    #: Start heading in degrees, counter-clockwise from east (90 = facing up).
    heading: float = Field(90.0, ge=-360.0, le=360.0)

    @model_validator(mode="after")
    def _start_inside(self) -> FieldSection:
        check_inside(self, [self.start], "field.start", indexed=False)
        return self


class OutputSection(Section):
    """``[output]``: optional outputs."""

    gif: bool = False


class LightFieldSettings(Section):
    light: LightSection = Field(default_factory=LightSection)  # type: ignore[arg-type]
    field: FieldSection = Field(default_factory=FieldSection)  # type: ignore[arg-type]
    output: OutputSection = Field(default_factory=OutputSection)

    @model_validator(mode="after")
    def _lights_inside(self) -> LightFieldSettings:
        check_inside(self.field, self.light.positions, "light.positions")
        return self


def make_world(field: FieldSection, light: LightSection) -> World:
    return World(width=field.width, height=field.height, bands=tuple(light.bands),
                 radius=light.radius, start=field.start, heading_deg=field.heading)


def check_inside(field: FieldSection, positions: list[tuple[float, float]], key: str,
                 indexed: bool = True) -> None:
    """A config check (ValueError, so that config validation names where it came from)."""
    for i, (x, y) in enumerate(positions):
        if not (0 <= x < field.width and 0 <= y < field.height):
            name = f"{key}[{i}]" if indexed else key
            raise ValueError(f"{name} = [{x:g}, {y:g}]: outside the {field.width}x"
                             f"{field.height} field (0 <= x < field.width, "
                             "0 <= y < field.height)")


def run_strings(blocks: BlockSet, arena: Arena, sequences: np.ndarray, light_index: np.ndarray,
                randoms: np.ndarray | None = None, record: bool = False
                ) -> tuple[np.ndarray, Rollout]:
    """Simulate block sequences (0-based, PAD-padded rows); robot i sees light
    ``light_index[i]``. Returns (fitness, rollout)."""
    prog = BlockProgram(blocks, sequences, DT, arena.world.bright_level, randoms)
    return run_programs(arena, prog, light_index, record)


def run_programs(arena: Arena, programs: BlockProgram, light_index: np.ndarray,
                 record: bool = False) -> tuple[np.ndarray, Rollout]:
    """Simulate a batch of programs; robot i sees light ``light_index[i]``."""
    rollout = simulate(arena.world, programs, arena.lights(light_index), record=record)
    return path_fitness(arena.fields, light_index, rollout.pixels), rollout


class LightField(Environment):
    """Seed 000's 2-D field with one light, scored by the colours a robot drives over."""

    Settings = LightFieldSettings
    controllers: ClassVar[tuple[str, ...]] = ("blocks",)
    default_controller: ClassVar[str | None] = "blocks"
    dynamic: ClassVar[bool] = False
    #: A pure function of the settings and each individual's key (its random numbers).
    seeded: ClassVar[bool] = False
    export_formats = ("lasm",)
    measures: ClassVar[dict[str, Measure]] = {
        "final-position": Measure(("x", "y"), ((0.0, 1.0), (0.0, 1.0)),
                                  "where the robot ends, as fractions of the field's width "
                                  "and height (the mean over the lights it is scored on)"),
    }

    def __init__(self, settings: Any, seed: int) -> None:
        super().__init__(settings, seed)
        self.world = make_world(settings.field, settings.light)
        self.mode = settings.light.mode
        # A moving light changes every genome's fitness between generations.
        self.dynamic = self.mode == "cycle"  # type: ignore[misc]
        self.arena = Arena(self.world, tuple(tuple(p) for p in settings.light.positions))

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["arena"] = Arena(self.world, self.arena.positions)  # rasters rebuild lazily
        return state

    # ------------------------------------------------------------------ genome
    def controller_io(self) -> ControllerIO:
        return ControllerIO(("light", "heading"), ("speed", "turn"), DT)

    @property
    def blocks(self) -> BlockSet:
        return self._blocks().blocks

    def _blocks(self) -> BlocksEncoding:
        enc = self.encoding
        assert isinstance(enc, BlocksEncoding)
        return enc

    def behaviour(self, genome: np.ndarray) -> str:
        return self._blocks().behaviour(genome)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        return self.encoding.decode(genome) | {"light_mode": self.mode}

    # ------------------------------------------------------------------ fitness
    def light_indices(self, keys: np.ndarray) -> np.ndarray:
        """Which light position each key is scored on (``all``: not used)."""
        if self.mode == "cycle":
            return np.asarray(keys[:, 1], dtype=np.int64) % len(self.arena.positions)
        return np.zeros(len(keys), dtype=np.int64)

    def score(self, genomes: np.ndarray, keys: np.ndarray,
              light_index: np.ndarray) -> np.ndarray:
        """Fitness of each genome with the light at ``positions[light_index[i]]``."""
        fit, _ = run_programs(self.arena, self._blocks().controller(genomes, keys), light_index)
        return fit

    def on_lights(self, genomes: np.ndarray, keys: np.ndarray, lights: np.ndarray,
                  record: bool = False) -> tuple[np.ndarray, Rollout]:
        """Each genome (with its key's random numbers) on each of the light positions
        ``lights``, in one batch: (n, L) fitness and the rollout, rows genome-major."""
        n, p = len(genomes), len(lights)
        programs = self._blocks().controller(np.repeat(genomes, p, axis=0),
                                             np.repeat(keys, p, axis=0))
        fit, rollout = run_programs(self.arena, programs, np.tile(lights, n), record=record)
        return fit.reshape(n, p), rollout

    def score_all(self, genomes: np.ndarray, keys: np.ndarray) -> np.ndarray:
        """(n, P) fitness of each genome on every light position, in one batch."""
        return self.on_lights(genomes, keys, np.arange(len(self.arena.positions)))[0]

    def final_positions(self, rollout: Rollout, per_genome: int = 1) -> np.ndarray:
        """Where each robot ended, as fractions of the field (the mean over each genome's
        ``per_genome`` consecutive rows)."""
        last = np.asarray(rollout.pixels)[:, -1]
        w, h = self.world.width, self.world.height
        xy = np.column_stack([(last % w + 0.5) / w, (last // w + 0.5) / h])
        return xy.reshape(-1, per_genome, 2).mean(axis=1)

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        genomes = np.asarray(genomes)
        measured = bool(self.measure_names)
        if self.mode == "all":
            lights = np.arange(len(self.arena.positions))
            per, rollout = self.on_lights(genomes, keys, lights)
            fit = per.mean(axis=1)
            info = [{"behaviour": self.behaviour(g), "fitness_per_light": row.tolist()}
                    for g, row in zip(genomes, per, strict=True)]
            return EvalResult(fit, info, self.final_positions(rollout, len(lights))
                              if measured else None)
        idx = self.light_indices(keys)
        fit, rollout = run_programs(self.arena, self._blocks().controller(genomes, keys), idx)
        info = [{"behaviour": self.behaviour(g), "light": list(self.arena.positions[i])}
                for g, i in zip(genomes, idx, strict=True)]
        return EvalResult(fit, info, self.final_positions(rollout) if measured else None)

    # ------------------------------------------------------------------ outputs
    def panels(self) -> list[int]:
        """Light positions shown in path.png: the one that was used, or all of them."""
        return [0] if self.mode == "fixed" else list(range(len(self.arena.positions)))

    def write_outputs(self, run_dir: Path, champion: Champion,
                      quiet: bool = False) -> list[Output]:
        """``path.png``, ``best.lasm`` and, with ``output.gif``, ``path.gif``: as
        artifacts, which report/ renders."""
        idx = np.asarray(self.panels())
        per, rollout = self.on_lights(champion.genome[None], champion.key[None], idx,
                                      record=True)
        text = self.behaviour(champion.genome)
        assert rollout.xy is not None
        paths = FieldPaths(self.arena, idx, rollout.xy, per[0],
                           title=f"{text}  ({self.blocks.name}, light {self.mode})")
        outputs: list[Output] = [paths, self.program(champion)]
        if self.settings.output.gif:
            outputs.append(replace(paths, animated=True))
        return outputs

    def program(self, champion: Champion) -> LasmProgram:
        """The champion as a LEGO Scout program (``best.lasm``)."""
        genes = tuple(int(g) for g in champion.genome if g != PAD)
        note = (f"evobots light-seeker: seed {self.seed}, light {self.mode}, "
                f"fitness {champion.fitness:g}")
        return LasmProgram(self.blocks, genes, note)

    def export(self, champion: Champion, fmt: str, out: Path) -> Path | Artifact:
        if fmt != "lasm":
            return super().export(champion, fmt, out)
        return self.program(champion)


@dataclass(frozen=True)
class FieldPaths(Artifact):
    """The champion's paths on the field, one panel per light position: ``path.png``
    (titled ``title``), or with ``animated`` the same panels growing in ``path.gif``."""

    arena: Arena
    #: The light position of each panel (indices into ``arena.positions``).
    panels: np.ndarray
    #: (panels, T, 2) pixel positions.
    xy: np.ndarray
    #: The fitness on each panel's light.
    fitness: np.ndarray
    title: str = ""
    animated: bool = False


@dataclass(frozen=True)
class LasmProgram(Artifact):
    """A flat block sequence (0-based indices into ``blocks``) as a LEGO Scout assembler
    program (:mod:`evobots.report.lasm`)."""

    formats: ClassVar[tuple[str, ...]] = ("lasm",)

    blocks: BlockSet
    genes: tuple[int, ...]
    #: Where it came from, for the program's header comment.
    note: str = ""
