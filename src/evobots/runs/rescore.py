"""A finished run's champion scored again: across the reality gap (``evobots robustness``:
:func:`robustness`, the transfer score) and on held-out worlds (``evobots evaluate RUN
--terrains N``: :func:`evaluate_run`, the generalisation score). Both read the run as data,
build the environment its config names (with this test's changes) and write their answer
beside the run's other outputs (``robustness.json`` and ``robustness.png``;
``generalisation.json``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from ..artifacts import render
from ..config import apply_set, parse_set, validate
from ..environments.quadruped import Quadruped
from ..errors import UserError
from ..problem import environment_for
from ..sim.reality_gap import Gap
from .generalisation import generalisation
from .robustness import RobustnessSamples, engine_robustness
from .run_loop import RunLoop
from .store import atomic_write_text


def robustness(run_dir: Path, *, samples: int = 50, engines: list[str] | None = None,
               overrides: dict[str, Any] | None = None) -> tuple[dict[str, Any], Path]:
    """Re-score the finished run's champion across the reality gap of its ``[robustness]``
    section (or the defaults), with ``overrides`` of that section's keys; writes and returns
    ``robustness.json``."""
    runner = RunLoop.open(run_dir)
    try:
        champ = runner.finished_champion()
        config = runner.config
        data = config.model_dump(mode="json", exclude_none=True)
        if not isinstance(runner.environment, Quadruped):
            raise UserError(f"{run_dir}: environment {config.environment.kind} has no "
                            "[robustness] to test (the quadruped's has)")
        section = {**data.get("robustness", {}), **(overrides or {}), "mode": "test"}
        data["robustness"] = section
        own = data.get("physics", {}).get("engine", "mujoco")
        results = []
        used: dict[str, Any] = {}
        t0 = time.perf_counter()
        for engine in engines or [own]:
            data.setdefault("physics", {})["engine"] = engine
            env = environment_for(validate(data, "--set"), data)
            assert isinstance(env, Quadruped)
            env.require()
            try:
                used = env.settings.robustness.model_dump(exclude={"mode", "test_samples",
                                                                   "draws"})
                results.append(engine_robustness(env, champ, samples))
            finally:
                env.close()
        engines_out = [r.as_json() for r in results]
        out = {"run": str(run_dir), "samples": samples,
               "gap": used,
               "champion_fitness": float(champ.fitness),
               "engines": engines_out,
               "wall_s": round(time.perf_counter() - t0, 3)}
        path = run_dir / "robustness.json"
        atomic_write_text(path, json.dumps(out, indent=1))
        words = Gap(**used).describe()
        env = runner.environment
        items: list[Any] = [RobustnessSamples(engines_out, words, str(run_dir.name))]
        if env.drives_controller:
            # The exported controller says what it was tested under and how it held up.
            held = ", ".join(f"transfer {e['transfer']:.3f} on {e['engine']}"
                             for e in engines_out)
            note = f"{env._note(champ)}; tested across the reality gap ({words}): {held}"
            items += env.encoding.artifacts(env.controller_genome(champ.genome), note)
        render(items, run_dir)
    finally:
        runner.environment.close()
    return out, path


def evaluate_run(run_dir: Path, *, terrains: int, family: str | None = None,
                 engine: str | None = None, sets: list[str] | None = None
                 ) -> tuple[dict[str, Any], Path]:
    """Score a finished run's champion on ``terrains`` held-out worlds (of ``family``, a
    terrain kind, else the run's own), on ``engine`` (else the run's), with ``sets``
    (``terrain.family.*`` keys, say) changed for this test; writes generalisation.json."""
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
