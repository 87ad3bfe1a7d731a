"""Evolved creatures (seed 001): bodies and motors bred together, scored on the ground or on
a mountain, in MuJoCo or PyBullet.

The genome is the creature framework's DNA (:class:`~evobots.genomes.creature.CreatureSpace`,
17 floats per gene); :func:`~evobots.robots.creature.creature_plan` decodes it into an
engine-neutral body plan plus one wave motor per joint
(:class:`~evobots.controllers.creature_motors.WaveMotors`). Every individual is its own
body, so each gets its own compiled world (kept in a small cache, since elites come back
every generation); the whole batch is still simulated in one backend call.

``physics.mode`` picks the physics: ``compat`` is the framework. On PyBullet, on flat ground or
the framework's mountain (``terrain.kind = "framework-mountain"``), each creature is run as
the framework's ``Simulation.run_creature`` runs it, call for call
(:mod:`evobots.sim.pybullet.framework`: its URDF text, ``loadURDF``, the drop to (0, 0, 2.5)
or (5, -4, 1), 2400 steps of 1/240 s, velocity motors of force 5 set every 24 steps, gravity
10); on MuJoCo it is a body plan as close to that as MuJoCo allows. ``default`` fixes what
is physically wrong in it (see docs/creatures.md). ``physics.engine`` picks MuJoCo (the default)
or PyBullet. ``dna.gene_spec`` says how genes decode (public copies of the framework differ).

Fitness (``fitness.measure``), each named for what it measures:

- ``distance``: the root's horizontal distance from start to end (m);
- ``framework-distance``: the framework's ``get_distance_travelled``, the 3-D distance
  between the first and the last recorded root positions (the drop included);
- ``max-distance``: seed 001's 4.3 as written, the largest 3-D distance from the start the
  root reaches after ``fitness.settle`` s;
- ``final-height``: the root's final height ``pos[2]``, the framework's mountain fitness;
- ``max-height`` (formerly ``height-naive``): the highest root height after
  ``fitness.settle`` s;
- ``climb`` (the default): the highest terrain height under the creature while it touches
  the terrain, after ``fitness.settle`` s: a tall creature that falls over gains nothing,
  nor does one launched into the air.

Labels come from :func:`evobots.sim.labels.creature_labels`: ``airborne``, ``unstable``,
``tipped`` and, from ``evobots crosscheck``, ``engine-dependent``.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from ..artifacts import Artifact, Output, ReplayMedia
from ..controllers.base import Controller, ControllerIO
from ..errors import UserError
from ..problem import Champion, EvalResult, Measure, rng_for
from ..settings import Section
from ..sim import measures as behaviour
from ..sim.backend import (
    Trajectory,
    World,
)
from ..sim.labels import (
    CREATURE_LABELS,
    CreatureThresholds,
    creature_labels,
    creature_measure,
)
from ..sim.plan import BodyPlan
from ..sim.replay import Replay
from ..sim.terrain import Terrain, TerrainSpec
from .creature_settings import MEASURES, CreatureSettings, Mode
from .physics import PhysicsEnvironment

if TYPE_CHECKING:
    from ..genomes.base import GenomeSpace
    from ..genomes.cgp import CGPSpace
    from ..genomes.creature import CreatureSpace

#: Random stream of rock layouts.
ROCK_STREAM = 0xC0C7
#: Compiled worlds kept per process (elites are re-simulated in replays and crosschecks).
WORLD_CACHE = 64


def measures(traj: Trajectory, ground: np.ndarray, settle: float) -> dict[str, float]:
    """Every fitness measure of one finite run (``ground``: the terrain height under the
    root at each sample, the arena's walls left out); ``settle`` s at the start are
    ignored by the maxima."""
    pos = traj.root_pos
    every = traj.positions if traj.positions is not None else pos
    after = traj.time - traj.time[0] >= settle
    late = after & np.asarray(traj.body_contact, bool)
    start = pos[0]
    reach = np.linalg.norm(pos[after] - start, axis=1) if after.any() else np.zeros(1)
    return {
        "distance": float(np.linalg.norm(pos[-1, :2] - pos[0, :2])),
        # The framework's get_distance_travelled: 3-D, between the first and the last
        # positions update_position was given (every step's, where they were recorded).
        "framework-distance": float(np.linalg.norm(np.asarray(every[0]) -
                                                   np.asarray(every[-1]))),
        "max-distance": float(reach.max()),
        "final-height": float(pos[-1, 2]),
        "max-height": float(pos[after, 2].max()) if after.any() else 0.0,
        "climb": float(ground[late].max()) if late.any() else 0.0,
    }


class Creature(PhysicsEnvironment):
    """Evolve seed 001's creatures: DNA in, fitness, labels and a replayable champion out."""

    renamed: ClassVar[dict[str, str]] = {"sim": "physics"}

    Settings: ClassVar[type[Section]] = CreatureSettings
    export_formats: ClassVar[tuple[str, ...]] = ("dna-csv", "urdf", "mjcf")
    thresholds: ClassVar[CreatureThresholds] = CreatureThresholds()
    label_names: ClassVar[tuple[str, ...]] = CREATURE_LABELS
    terrain_kinds: ClassVar[tuple[str, ...]] = ("flat", "mountain")
    #: A brain is optional: without ``[controller]`` the DNA's own wave motors drive the
    #: joints; ``kind = "cgp"`` evolves a closed-loop brain with the body (seed 002,
    #: 5.2.2), one graph run per joint (:mod:`evobots.controllers.joint_brain`).
    controllers: ClassVar[tuple[str, ...]] = ("cgp",)
    default_controller: ClassVar[str | None] = None
    measures: ClassVar[dict[str, Measure]] = {
        "final-xy": Measure(("x", "y"), ((-5.0, 5.0),) * 2,
                            "where the creature's root got to (m)"),
        "max-height": Measure(("",), ((0.0, 3.0),),
                              "its root's highest point after settling (m), as the "
                              "fitness measure of that name"),
    }

    def __init__(self, settings: Any, seed: int) -> None:
        self._worlds: OrderedDict[str, World]
        self._terrain: Terrain | None
        super().__init__(settings, seed)
        if self.vary != "none" and (self.framework or self.settings.terrain.kind
                                    == "framework-mountain"):
            raise UserError(f"terrain.vary = {self.vary!r}: the framework's own arena and "
                            "physics do not vary; use terrain.kind = \"mountain\" or "
                            "\"flat\" and physics.mode = \"default\"")
        if self.brain and self.mode != "default":
            raise UserError("controller.kind = \"cgp\": a brain drives position servos; "
                            "use physics.mode = \"default\" (compat has the framework's "
                            "velocity motors)")

    def engine_state(self) -> dict[str, Any]:
        return {**super().engine_state(), "_worlds": OrderedDict(), "_terrain": None}

    # ------------------------------------------------------------------ genome
    @property
    def brain(self) -> bool:
        """Whether a CGP brain evolves with the body (``[controller] kind = "cgp"``)."""
        return self.drives_controller

    @property
    def dna_space(self) -> CreatureSpace:
        """The genome space of the bodies (seed 001's DNA)."""
        from ..genomes.creature import CreatureSpace

        d = self.settings.dna
        return CreatureSpace(min_genes=d.min_genes, start_genes=d.start_genes,
                             max_genes=d.max_genes, shrink_rate=d.shrink_rate,
                             grow_rate=d.grow_rate)

    @property
    def space(self) -> GenomeSpace:
        """The DNA, followed by the brain's graph when there is one."""
        if not self.brain:
            return self.dna_space
        from ..genomes.body_brain import BodyBrainSpace

        return BodyBrainSpace(self.dna_space, cast("CGPSpace", self.encoding.space))

    def dna(self, genome: np.ndarray) -> np.ndarray:
        """The DNA columns of a genome (all of it without a brain)."""
        return np.asarray(genome)[..., : self.dna_space.width]

    def controller_genome(self, genome: np.ndarray) -> np.ndarray:
        """The brain's graph of a genome."""
        return np.asarray(genome)[..., self.dna_space.width :].astype(np.int64)

    def _note(self, champion: Champion) -> str:
        if not self.brain:
            return super()._note(champion)
        return (super()._note(champion) + "; every joint runs this brain: call it once per "
                "joint, on that joint's inputs, for that joint's target")

    def controller_io(self) -> ControllerIO:
        from ..controllers.joint_brain import BRAIN_INPUTS

        return ControllerIO(BRAIN_INPUTS, ("target",), self.physics.control_dt,
                            fixed_inputs=True)

    def initial_population(self, rng: np.random.Generator, n: int) -> np.ndarray:
        dna = self.dna_space
        pop = dna.sample(rng, n)
        if self.settings.dna.initial:
            genes = np.asarray(self.settings.dna.initial, dtype=np.float64)
            # Values of exactly 1 (allowed in the framework's CSV) fold onto the last bin.
            row = dna.from_genes(np.minimum(genes, np.nextafter(1.0, 0.0)))
            pop[:] = row
        if not self.brain:
            return pop
        brains = self.encoding.initial_population(rng, n)
        return np.concatenate([pop, brains.astype(np.float64)], axis=1)

    @property
    def mode(self) -> Mode:
        mode: Mode = self.settings.physics.mode
        return mode

    def body(self, genome: np.ndarray) -> tuple[BodyPlan, Any, list[str]]:
        """(plan, motors, notes) of one genome."""
        from ..robots.creature import creature_plan, sensed

        genes = self.dna_space.genes(self.dna(genome))
        plan, motors, notes = creature_plan(genes, mode=self.mode,
                                            max_links=self.settings.dna.max_links,
                                            scales=self.settings.dna.scales())
        return (sensed(plan) if self.brain else plan), motors, notes

    @property
    def gene_spec(self) -> str:
        from ..genomes.creature import gene_spec_name

        return gene_spec_name(self.settings.dna.gene_spec)

    def decode(self, genome: np.ndarray) -> dict[str, Any]:
        plan, _, notes = self.body(genome)
        out = {"genes": int(len(self.dna_space.genes(self.dna(genome)))),
               "links": len(plan.links), "joints": len(plan.hinges),
               "mass_kg": round(plan.total_mass, 4), "gene_spec": self.gene_spec,
               "notes": notes}
        if self.brain:  # one graph, run by every joint
            out["brain"] = super().decode(genome)
        return out

    @property
    def framework(self) -> bool:
        """Run as the coursework framework does (compat mode on PyBullet, on flat ground
        or the framework's mountain): :mod:`evobots.sim.pybullet.framework`."""
        return (self.mode == "compat" and self.settings.physics.engine == "pybullet"
                and self.settings.terrain.kind in ("flat", "framework-mountain"))

    def framework_world(self, genome: np.ndarray, key: np.ndarray) -> World:
        """The framework's body for one genome, to be run call for call as it runs it."""
        self.require()
        from ..robots.framework import framework_body
        from ..sim.pybullet.framework import FrameworkWorld

        plan, _, _ = self.body(genome)
        body = framework_body(self.dna_space.genes(self.dna(genome)), self.settings.dna.scales(),
                              self.settings.dna.max_links)
        motors = body.motors
        t = self.settings.terrain
        # On flat ground the framework's run_creature drops every creature at (0, 0):
        # x and y change nothing there but the last bits of every position.
        x, y = (0.0, 0.0) if t.kind == "flat" else t.start_xy(True)
        z = t.spawn_z(True)
        return FrameworkWorld(plan=plan, terrain=self.terrain(key), physics=self.physics,
                              urdf=body.urdf, pulse=motors.pulse, freq=motors.freq,
                              duplicate_names=body.duplicate_names,
                              ground="plane" if t.kind == "flat" else "mountain",
                              start=(x, y, 2.5 if z is None else z), arena=t.arena)

    # ------------------------------------------------------------------ engine
    def terrain_spec(self) -> TerrainSpec:
        spec: TerrainSpec = self.settings.terrain.spec(self.mode == "compat")
        return spec

    def terrain(self, key: np.ndarray | None = None) -> Terrain:
        varied = self.varied_terrain(key)
        if varied is not None:
            return varied
        spec = self.terrain_spec()
        if not spec.random:
            if self._terrain is None:
                self._terrain = spec.build()
            return self._terrain
        if self.settings.terrain.layout == "individual" and key is not None:
            return spec.build(rng_for(key, ROCK_STREAM))
        if self._terrain is None:
            self._terrain = spec.build(np.random.default_rng(
                np.random.SeedSequence([self.seed, ROCK_STREAM])))
        return self._terrain

    def world(self, plan: BodyPlan, terrain: Terrain, genome: np.ndarray | None = None) -> World:
        """The compiled world of a body on a terrain (cached by their content; ``genome``:
        the DNA ``plan`` was decoded from, which names the same body and is cheaper to key
        by than the plan's JSON)."""
        body = (b"dna:" + np.ascontiguousarray(self.dna(genome)).tobytes() if genome is not None
                else plan.to_json(None).encode())
        digest = hashlib.sha256(body + (terrain.name + str(len(terrain.boxes))).encode()
                                ).hexdigest()
        if terrain is not self._terrain:
            digest += hashlib.sha256(terrain.to_json(None).encode()).hexdigest()
        w = self._worlds.get(digest)
        if w is None:
            w = self.backend.compile(plan, terrain, self.physics)
            self._worlds[digest] = w
            while len(self._worlds) > WORLD_CACHE:
                self._worlds.popitem(last=False)
        else:
            self._worlds.move_to_end(digest)
        return w

    def motors(self, motors: list[Any]) -> Controller:
        from ..controllers.creature_motors import WaveMotors

        return WaveMotors.batch(motors, self.physics.control_dt)

    def controller(self, genomes: np.ndarray, plans: Sequence[BodyPlan],
                   motors: list[Any]) -> Controller:
        """What drives a batch of bodies: their wave motors, or their brains reading their
        sensors (each joint its own, wired from its body plan) with the wave motors as
        the brains' rhythm input."""
        if not self.brain:
            return self.motors(motors)
        from ..controllers.creature_motors import WaveMotors
        from ..controllers.joint_brain import SENSED, JointBrains
        from ..robots.creature import brain_wiring

        joints = np.array([len(p.actuators) for p in plans], dtype=np.int64)
        width = max(1, int(joints.max(initial=0)))  # a slot even where no body has a joint
        waves = WaveMotors.batch(motors, self.physics.control_dt, width=width)
        wiring = np.full((len(plans), width, SENSED), -1, dtype=np.int64)
        for i, p in enumerate(plans):
            wiring[i, : joints[i]] = brain_wiring(p)
        brains = self.encoding.controller(np.repeat(self.controller_genome(genomes),
                                                    width, axis=0))
        return JointBrains(brains, wiring, waves, joints)

    # ------------------------------------------------------------------ evaluation
    def simulate(self, genomes: np.ndarray, keys: np.ndarray,
                 terrains: Sequence[Terrain] | None = None
                 ) -> list[tuple[Trajectory | None, World | None, list[str]]]:
        """Each genome's trajectory (None when its body could not be built), its world and
        the decoder's notes; ``terrains``: row i's world instead of its key's."""
        genomes = np.atleast_2d(genomes)
        if self.framework:
            return [self._simulate_framework(g, k) for g, k in zip(genomes, keys, strict=True)]
        grounds = list(terrains) if terrains is not None else [self.terrain(k) for k in keys]
        notes: list[list[str]] = []
        decoded: list[tuple[int, BodyPlan, Any, Terrain, np.ndarray]] = []
        for i, (g, ground) in enumerate(zip(genomes, grounds, strict=True)):
            try:
                plan, motors, why = self.body(g)
            except ValueError as e:  # a body no engine can build: scored 0, the run goes on
                notes.append([f"invalid: {e}"])
                continue
            notes.append(why)
            decoded.append((i, plan, motors, ground, g))
        out: list[tuple[Trajectory | None, World | None, list[str]]] = [
            (None, None, n) for n in notes]
        if not decoded:
            return out
        # Each world is compiled (or fetched from the cache) when the backend asks for it,
        # so a backend with threads simulates the first bodies while the rest compile. The
        # bodies with the most links (the longest to simulate) go first, so that threads
        # end together instead of one waiting on the last big body; each individual's
        # result is its own whatever the order.
        decoded.sort(key=lambda d: -len(d[1].links))
        builders = [partial(self.world, plan, ground, g) for _, plan, _, ground, g in decoded]
        ctrl = self.controller(np.stack([g for _, _, _, _, g in decoded]),
                               [plan for _, plan, _, _, _ in decoded],
                               [motors for _, _, motors, _, _ in decoded])
        results = self.backend.build_and_simulate(builders, ctrl, self.settings.physics.seconds)
        for (i, _, _, _, _), r in zip(decoded, results, strict=True):
            if isinstance(r, ValueError):
                out[i] = (None, None, [f"invalid: {r}"])
            else:
                out[i] = (r[1], r[0], notes[i])
        return out

    def _simulate_framework(self, genome: np.ndarray, key: np.ndarray
                            ) -> tuple[Trajectory | None, World | None, list[str]]:
        self.require()
        from ..sim.pybullet.build import p
        from ..sim.pybullet.framework import FrameworkWorld

        try:
            world = self.framework_world(genome, key)
            _, _, notes = self.body(genome)
            assert isinstance(world, FrameworkWorld)
            run = world.run(self.settings.physics.seconds)
        except (ValueError, p.error) as e:  # a body PyBullet cannot load: scored 0
            return None, None, [f"invalid: {e}"]
        if world.duplicate_names:
            notes = [*notes, "the framework's link names repeat here (PyBullet would refuse "
                             "its URDF): run with unique names"]
        return run.trajectory(self.physics.timestep), world, notes

    def evaluate(self, genomes: np.ndarray, keys: np.ndarray) -> EvalResult:
        return self._scored(self.simulate(genomes, keys))

    def evaluate_on(self, genome: np.ndarray, key: np.ndarray,
                    terrains: Sequence[Terrain]) -> EvalResult:
        n = len(terrains)
        return self._scored(self.simulate(np.repeat(np.atleast_2d(genome), n, 0),
                                          np.repeat(np.atleast_2d(key), n, 0), terrains))

    def _scored(self, runs: list[tuple[Trajectory | None, World | None, list[str]]]
                ) -> EvalResult:
        scored = [self.score(t, w, notes) for t, w, notes in runs]
        names = self.measure_names
        measures = (np.array([self.measured(t, w, names) for t, w, _ in runs]) if names
                    else None)
        return EvalResult(np.array([f for f, _ in scored]), [info for _, info in scored],
                          measures)

    def measured(self, traj: Trajectory | None, world: World | None,
                 names: list[str]) -> np.ndarray:
        """The measures ``names`` of one creature's run (its start, 0, where it has none)."""
        if traj is None or world is None:
            return np.zeros(sum(len(type(self).measures[m].dims) for m in names))
        finite = bool(np.isfinite(traj.root_pos).all())
        if finite:
            pos = traj.root_pos
            height = measures(traj, world.terrain.ground_height(pos[:, 0], pos[:, 1],
                                                                walls=False),
                              self.settings.fitness.settle)["max-height"]
        parts = {"final-xy": lambda: behaviour.final_xy(traj),
                 "max-height": lambda: np.array([height if finite else 0.0])}
        return np.concatenate([parts[m]() for m in names])

    def score(self, traj: Trajectory | None, world: World | None,
              notes: list[str]) -> tuple[float, dict[str, Any]]:
        """(fitness, info) of one creature's run."""
        if traj is None or world is None:
            return 0.0, {"labels": ["unstable"], "notes": notes, "zeroed": True}
        f = self.settings.fitness
        terrain = world.terrain
        pos = np.nan_to_num(traj.root_pos, nan=0.0, posinf=0.0, neginf=0.0)
        ground = terrain.ground_height(pos[:, 0], pos[:, 1])
        m = creature_measure(traj, ground, self.thresholds)
        labels = creature_labels(m, self.thresholds)
        if getattr(world, "unstable_start", False) and "unstable" not in labels:
            labels.append("unstable")
        # What was climbed is the mountain and its rocks, never the arena's walls.
        floor = terrain.ground_height(pos[:, 0], pos[:, 1], walls=False)
        values = measures(traj, floor, f.settle) if m["finite"] else dict.fromkeys(
            MEASURES, 0.0)
        value = values[f.measure]
        zeroed = "unstable" in labels or any(lb in labels for lb in f.zero_on)
        info = {
            "distance": round(values["distance"], 5),
            "max_height": round(values["max-height"], 5),
            "climb": round(values["climb"], 5),
            "framework_distance": values["framework-distance"],
            "max_distance": round(values["max-distance"], 5),
            "final_height": round(values["final-height"], 5),
            "gene_spec": self.gene_spec,
            "labels": labels,
            "contact_fraction": round(m["contact_fraction"], 4),
            "longest_free_s": round(m["longest_free_s"], 4),
            "links": len(world.plan.links),
            "notes": notes,
            "zeroed": zeroed,
        }
        return (0.0 if zeroed else value), info

    # ------------------------------------------------------------------ outputs
    def champion_world(self, champion: Champion) -> tuple[World, Controller]:
        plan, motors, _ = self.body(champion.genome)
        world = self.world(plan, self.terrain(np.asarray(champion.key)), champion.genome)
        return world, self.controller(np.atleast_2d(champion.genome), [plan], [motors])

    def replay(self, champion: Champion, seconds: float | None = None, fps: int = 30) -> Replay:
        """Re-simulate the champion as it was evaluated, recording poses at ``fps``."""
        secs = self.settings.physics.seconds if seconds is None else seconds
        if self.framework:
            from ..sim.pybullet.framework import FrameworkWorld

            world = self.framework_world(champion.genome, np.asarray(champion.key))
            assert isinstance(world, FrameworkWorld)
            run = world.run(secs, fps=fps)
            assert run.poses is not None
            poses, traj = run.poses, run.trajectory(self.physics.timestep)
        else:
            world, ctrl = self.champion_world(champion)
            poses, traj = self.backend.record(world, ctrl, secs, fps)
        info = self.score(traj, world, [])[1] if secs == self.settings.physics.seconds else {}
        return self.replay_of(world, poses, champion, fps, info)

    def write_outputs(self, run_dir: Path, champion: Champion,
                      quiet: bool = False) -> list[Output]:
        """``robot.json``, ``dna.csv`` and ``replay.npz``, and the replay to film
        (``champion.png``, ``champion.mp4``)."""
        from ..sim.dna_csv import write_dna_csv

        plan, _, _ = self.body(champion.genome)
        dna = write_dna_csv(self.dna_space.genes(self.dna(champion.genome)), run_dir / "dna.csv",
                            self.settings.dna.gene_spec)
        robot, saved = self.write_body_and_replay(run_dir, plan, champion)
        return [robot, Path(dna), saved, ReplayMedia(saved)]

    def export(self, champion: Champion, fmt: str, out: Path) -> Path | Artifact:
        if fmt not in type(self).export_formats:  # the brain's code
            return super().export(champion, fmt, out)
        out.parent.mkdir(parents=True, exist_ok=True)
        if fmt == "dna-csv":
            from ..sim.dna_csv import write_dna_csv

            return Path(write_dna_csv(self.dna_space.genes(self.dna(champion.genome)), out,
                                      self.settings.dna.gene_spec))
        plan, _, _ = self.body(champion.genome)
        if fmt == "urdf":
            from ..sim.urdf import plan_to_urdf

            out.write_text(plan_to_urdf(plan))
            return out
        if fmt == "mjcf":
            from ..sim.mujoco import MujocoBackend

            out.write_text(MujocoBackend(threads=1).export(
                plan, self.terrain(np.asarray(champion.key)), self.physics, "mjcf"))
            return out
        raise NotImplementedError(fmt)
