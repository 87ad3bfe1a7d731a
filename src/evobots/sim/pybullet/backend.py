"""The PyBullet backend: compile a world (build, settle, save the state), simulate, record.

:func:`compile_world` builds the bodies in a pooled client, settles the robot and saves that
state; :class:`PybulletBackend` runs individuals from it one after another.
"""

from __future__ import annotations

import weakref
from typing import ClassVar

import numpy as np

from ...controllers.base import Controller
from ..backend import Backend, PhysicsOptions, Trajectory, World
from ..plan import BodyPlan
from ..replay import Poses
from ..sensors import SensorLayout
from ..terrain import Terrain
from ..urdf import plan_to_urdf
from ..worlds import own_world, per_individual
from .build import build, p
from .clients import connect, release
from .motors import apply_targets, free_unactuated, step
from .readings import read
from .runs import Frames, simulate_one
from .world import PybulletWorld, plan_sensing, plan_servos


def compile_world(plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions) -> PybulletWorld:
    """Build ``plan`` on ``terrain`` in an empty DIRECT client of its own (a pooled one
    when a closed world left one), settle it and save the state."""
    physics.substeps  # noqa: B018 - a control period that is no whole number of steps raises
    client = connect()
    try:
        p.setPhysicsEngineParameter(fixedTimeStep=physics.timestep,
                                    numSolverIterations=physics.iterations, numSubSteps=0,
                                    deterministicOverlappingPairs=1, physicsClientId=client)
        p.setGravity(0.0, 0.0, -physics.gravity, physicsClientId=client)
        bodies = build(client, plan, terrain, physics)
        world = PybulletWorld(plan, terrain, physics, client, bodies,
                              plan_servos(plan, physics), plan_sensing(plan, bodies),
                              SensorLayout.from_plan(plan))
    except BaseException:
        release(client)
        raise
    world._finalizer = weakref.finalize(world, release, client)
    _settle(world)
    return world


def _settle(world: PybulletWorld) -> None:
    """Hold position servos at mid-range and velocity servos still while the robot comes to
    rest; save the state and its first reading."""
    free_unactuated(world)
    apply_targets(world, np.zeros(world.servos.n))
    step(world, round(world.physics.settle / world.physics.timestep))
    world.start = read(world)
    world.unstable_start = not world.start.finite()
    world.state = int(p.saveState(physicsClientId=world.client))


class PybulletBackend(Backend):
    """Simulates plans in PyBullet; ``get_backend("pybullet")``."""

    name = "pybullet"
    formats: ClassVar[tuple[str, ...]] = ("urdf",)

    def __init__(self, threads: int | None = None) -> None:
        # Individuals run one after another in their world's client: ``threads`` is
        # accepted for the common interface and unused.
        self.threads = threads

    def compile(self, plan: BodyPlan, terrain: Terrain,
                physics: PhysicsOptions) -> PybulletWorld:
        return compile_world(plan, terrain, physics)

    def export(self, plan: BodyPlan, terrain: Terrain, physics: PhysicsOptions,
               fmt: str) -> str:
        """The robot as URDF text (a URDF holds no terrain or physics settings)."""
        if fmt not in self.formats:
            raise ValueError(f"format {fmt!r}: the PyBullet backend writes "
                             f"{', '.join(self.formats)}")
        return plan_to_urdf(plan)

    def simulate(self, worlds: World | list[World], policy: Controller,
                 seconds: float) -> list[Trajectory]:
        n = policy.n
        ws = per_individual(worlds, n, PybulletWorld, "PyBullet")
        if not ws:
            return []
        phys = ws[0].physics
        nctrl = phys.control_steps(seconds)
        policy.reset()
        targets = (None if policy.reads_sensors
                   else policy.open_loop(np.arange(nctrl) * phys.substeps * phys.timestep))
        out = []
        for i, w in enumerate(ws):
            if targets is not None:
                run = simulate_one(w, nctrl, np.asarray(targets[i], dtype=np.float64), None)
            else:
                run = simulate_one(w, nctrl, None, policy.take(np.array([i])))
            out.append(run.trajectory())
        return out

    def record(self, world: World, policy: Controller, seconds: float,
               fps: int) -> tuple[Poses, Trajectory]:
        if policy.n != 1:
            raise ValueError("record replays one individual")
        w = own_world(world, PybulletWorld, "PyBullet")
        nctrl = w.physics.control_steps(seconds)
        policy.reset()
        seq = (None if policy.reads_sensors
               else policy.open_loop(np.arange(nctrl) * w.physics.substeps * w.physics.timestep))
        # Frames at 0, 1/fps, ... up to but excluding ``seconds``.
        frames = Frames(fps, max(1, round(seconds * fps)))
        run = simulate_one(w, nctrl, None if seq is None else np.asarray(seq[0]),
                           policy if seq is None else None, frames)
        return frames.poses(), run.trajectory()

    def close(self) -> None:
        """Nothing to release here: each world's client is handed back when the world is
        garbage collected (or by :meth:`PybulletWorld.close`), so worlds compiled by this
        backend stay usable after it is closed, as MuJoCo worlds do."""
