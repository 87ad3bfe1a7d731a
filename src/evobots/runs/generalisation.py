"""Generalisation: a champion scored on held-out worlds of its terrain's family (``evobots
evaluate RUN --terrains N``, and best.json's ``test`` when ``terrain.test_terrains`` is set).

Seed 000 moved its light between generations because a Scout bred under one light learns
that field by heart; seed 001 (6.2) asks for worlds of greater variability. The held-out
worlds (:func:`evobots.sim.terrain_family.held_out`) come from a stream no run trains on and
are the same for every run, so champions bred on one world and on many meet the same test.
The **generalisation score** is their mean fitness there, with its worst and the Student t
interval of the mean. The result is data (``generalisation.json``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..config import apply_set, parse_set, validate
from ..environments.physics import PhysicsEnvironment
from ..errors import UserError
from ..problem import Champion, Environment, environment_for
from .intervals import t_interval
from .store import atomic_write_text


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


def evaluate_run(run_dir: Path, *, terrains: int, family: str | None = None,
                 engine: str | None = None, sets: list[str] | None = None
                 ) -> tuple[dict[str, Any], Path]:
    """Score a finished run's champion on ``terrains`` held-out worlds (of ``family``, a
    terrain kind, else the run's own), on ``engine`` (else the run's), with ``sets``
    (``terrain.family.*`` keys, say) changed for this test; writes generalisation.json."""
    from .run_loop import RunLoop  # which records held_out_test as a run finishes

    runner = RunLoop.open(run_dir)
    try:
        champ = runner.finished_champion()
        data = runner.config.model_dump(mode="json", exclude_none=True)
        for item in sets or []:
            keys, value = parse_set(item)
            apply_set(data, keys, value)
        if engine is not None:
            data.setdefault("physics", {})["engine"] = engine
        env = environment_for(validate(data, "--set"), data)
        env.require()
        t0 = time.perf_counter()
        try:
            out = generalisation(env, champ, terrains, family)
        finally:
            env.close()
        out = {"run": str(run_dir), "engine": data.get("physics", {}).get("engine", "mujoco"),
               "champion_fitness": float(champ.fitness), **out,
               "wall_s": round(time.perf_counter() - t0, 3)}
    finally:
        runner.environment.close()
    path = run_dir / "generalisation.json"
    atomic_write_text(path, json.dumps(out, indent=1))
    return out, path
