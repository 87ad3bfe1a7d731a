"""The MuJoCo backend: compile with ``mujoco.MjSpec``, simulate batches in C.

:class:`MujocoBackend` (:mod:`evobots.sim.mujoco.backend`) compiles worlds
(:mod:`evobots.sim.mujoco.build`, :mod:`evobots.sim.mujoco.world`) and simulates them:

- Open-loop policies (no sensor reads): the whole control sequence is computed up front and
  the batch is stepped by ``mujoco.rollout`` on a persistent thread pool, never returning to
  Python between steps. Worlds of different array sizes cannot share a rollout (evolved
  creatures mostly differ): with more than one thread such groups are stepped side by side,
  one rollout per group on a thread of its own, instead of one after another.
- Closed-loop policies: ``mujoco.batch.Batch`` steps the batch on its thread pool, the
  policy computing the next targets for the whole batch at once
  (:mod:`evobots.sim.mujoco.stepping`).
- Replays: one ``MjData``, recording every link's world pose at the frame rate
  (:mod:`evobots.sim.mujoco.record`).

All three start from the same settled state (warm start included) and are bit-identical.
Worlds whose models have the same array sizes share one rollout or batch even when their
bodies differ, each reading its own columns (:mod:`evobots.sim.mujoco.readout`).

A batch of bodies with different numbers of servos (evolved creatures) gets one controller
batch as wide as the widest body: each world takes the first ``nu`` columns of the targets
(the rest is padding) and its trajectory's ``targets`` holds those columns only.

Importing this module routes MuJoCo's warnings to ``sys.stderr`` (unless the program has
installed a handler of its own): MuJoCo's default handler also appends every warning to a
``MUJOCO_LOG.TXT`` in the current directory, which would litter wherever a run is started
(:mod:`evobots.sim.mujoco.messages`).
"""

from __future__ import annotations

from ... import _gl

_gl.configure()  # before mujoco reads MUJOCO_GL, once, at its import

from .backend import MujocoBackend
from .messages import QUIET_WARNINGS, quiet_divergence, route_warnings
from .world import MujocoWorld, compile_world, settle

route_warnings()

__all__ = ["QUIET_WARNINGS", "MujocoBackend", "MujocoWorld", "compile_world", "quiet_divergence",
           "route_warnings", "settle"]
