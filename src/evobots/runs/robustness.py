"""Robustness to the reality gap: a finished run's champion re-scored on perturbed robots
(``evobots robustness``).

The champion is simulated ``samples`` times, each on its own draw of the gap
(:mod:`evobots.sim.reality_gap`: masses, friction, servo strength, sensor noise, latency, dead
band) from its own evaluation key, on each engine asked for, and once on the nominal robot.
The **transfer score** is the fraction of its nominal fitness kept at the 10th percentile of
the perturbed ones: 1 means nine draws in ten lose nothing, 0 that one in ten walks not at
all. The result is data (``robustness.json``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import validate
from ..environments.quadruped import Quadruped
from ..errors import UserError
from ..keys import eval_keys
from ..problem import environment_for
from .run_loop import RunLoop
from .store import atomic_write_text

#: The generation of the evaluation keys the samples are drawn with: far from any run's.
SAMPLE_GENERATION = 2**31 - 7


@dataclass
class EngineRobustness:
    """One engine's answer: the nominal fitness, every sample's, and the transfer score."""

    engine: str
    nominal: float
    samples: np.ndarray
    labels: list[list[str]]

    @property
    def transfer(self) -> float:
        if not np.isfinite(self.nominal) or self.nominal <= 0:
            return 0.0
        return float(np.percentile(self.samples, 10) / self.nominal)

    def as_json(self) -> dict[str, Any]:
        s = self.samples
        return {"engine": self.engine, "nominal": self.nominal, "transfer": self.transfer,
                "p10": float(np.percentile(s, 10)), "median": float(np.median(s)),
                "mean": float(s.mean()), "worst": float(s.min()),
                "samples": s.tolist(), "labels": self.labels}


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
                gap = env.settings.robustness.gap()
                used = env.settings.robustness.model_dump(exclude={"mode"})
                nominal = float(env.evaluate(champ.genome[None], champ.key[None]).fitness[0])
                keys = eval_keys(config.seed, SAMPLE_GENERATION, samples)
                res = env.evaluate_under(np.repeat(champ.genome[None], samples, 0), keys, gap)
                labels = [list((i or {}).get("labels") or []) for i in (res.info or [])]
                results.append(EngineRobustness(engine, nominal, res.fitness, labels))
            finally:
                env.close()
        out = {"run": str(run_dir), "samples": samples,
               "gap": used,
               "champion_fitness": float(champ.fitness),
               "engines": [r.as_json() for r in results],
               "wall_s": round(time.perf_counter() - t0, 3)}
    finally:
        runner.environment.close()
    path = run_dir / "robustness.json"
    atomic_write_text(path, json.dumps(out, indent=1))
    return out, path
