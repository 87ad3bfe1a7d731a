"""Generalisation: a champion scored on held-out worlds of its terrain's family (``evobots
evaluate RUN --terrains N``, :mod:`evobots.runs.rescore`, and best.json's ``test`` when
``terrain.test_terrains`` is set).

Seed 000 moved its light between generations because a Scout bred under one light learns
that field by heart; seed 001 (6.2) asks for worlds of greater variability. The held-out
worlds (:func:`evobots.sim.terrain_family.held_out`) come from a stream no run trains on and
are the same for every run, so champions bred on one world and on many meet the same test.
The **generalisation score** is their mean fitness there, with its worst and the Student t
interval of the mean. The result is data (``generalisation.json``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..environments.physics import PhysicsEnvironment
from ..errors import UserError
from ..problem import Champion, Environment
from .intervals import t_interval


def generalisation(env: Environment, champion: Champion, n: int,
                   kind: str | None = None) -> dict[str, Any]:
    """The champion's scores on ``n`` held-out worlds of its terrain's family (or of
    ``kind``'s): each world's fitness and labels, their mean, worst and 95% CI."""
    if not isinstance(env, PhysicsEnvironment) or not env.terrain_kinds:
        raise UserError(f"environment {env.registered_name} has no terrains to hold out "
                        "(the quadruped's and the creatures' have)")
    terrains = env.held_out_terrains(n, kind)
    res = env.evaluate_on(np.asarray(champion.genome), np.asarray(champion.key), terrains)
    f = np.asarray(res.fitness, dtype=np.float64)
    mean, lo, hi = t_interval(f)
    return {"family": kind or env.terrain_spec().kind, "terrains": n,
            "mean": float(mean), "worst": float(f.min()), "best": float(f.max()),
            "ci95": [float(lo), float(hi)],
            "fitness": [float(x) for x in f],
            "worlds": [t.name for t in terrains],
            "labels": [list((i or {}).get("labels") or []) for i in (res.info or [])]}


def held_out_test(env: Environment, champion: Champion) -> dict[str, Any] | None:
    """What a finishing run records of its champion on ``terrain.test_terrains`` held-out
    worlds (None where it asks for none)."""
    terrain = getattr(env.settings, "terrain", None)
    n = int(getattr(terrain, "test_terrains", 0) or 0)
    return generalisation(env, champion, n) if n else None
