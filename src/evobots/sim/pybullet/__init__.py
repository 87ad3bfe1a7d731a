"""The PyBullet backend: the same body plans, terrains, controllers and trajectories in Bullet.

``get_backend("pybullet")`` (or ``physics.engine = "pybullet"``) gives a
:class:`PybulletBackend` (:mod:`evobots.sim.pybullet.backend`). Each compiled
:class:`PybulletWorld` owns one PyBullet physics client in ``DIRECT`` mode (no GUI, no
renderer, no visual shapes, no files: bodies are built in memory by
:mod:`evobots.sim.pybullet.build`; a closed world's client is reset and reused by the next
compile, :mod:`evobots.sim.pybullet.clients`), settles the robot once and keeps that state
(``saveState``); every individual then starts from it (``restoreState``, contact caches
included, so the order individuals run in never matters) and the bodies are never rebuilt
(:mod:`evobots.sim.pybullet.runs`). Individuals of a batch run one after another; a
closed-loop controller batch is split into one-row batches (``policy.take``), each stepped
with its own individual.

How servos become PyBullet motors is :mod:`evobots.sim.pybullet.motors`; how a world is
sampled (contacts, touch and range sensors, link poses) :mod:`evobots.sim.pybullet.readings`.
``physics.integrator``, ``cone`` and ``clamp_ctrl = False`` for velocity servos have no
PyBullet counterpart beyond what is said there.
"""

from __future__ import annotations

from .backend import PybulletBackend, compile_world
from .clients import _drop_renderer as _drop_renderer  # framework.py imports it from here
from .world import PybulletWorld

__all__ = ["PybulletBackend", "PybulletWorld", "compile_world"]
