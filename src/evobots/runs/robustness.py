"""Robustness to the reality gap: a champion scored on perturbed robots, what ``evobots
robustness`` (:mod:`evobots.runs.rescore`) and a run finishing with
``robustness.test_samples`` record.

The champion is simulated ``samples`` times, each on its own draw of the gap
(:mod:`evobots.sim.reality_gap`: masses, friction, servo strength, sensor noise, latency, dead
band) from its own evaluation key, on each engine asked for, and once on the nominal robot.
The **transfer score** is the fraction of its nominal fitness kept at the 10th percentile of
the perturbed ones: 1 means nine draws in ten lose nothing, 0 that one in ten walks not at
all. The results are data (``robustness.json``, best.json's ``robustness``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..artifacts import Artifact
from ..environments.quadruped import Quadruped
from ..keys import eval_keys
from ..problem import Champion
from ..sim.reality_gap import Gap

#: The generation of the evaluation keys the samples are drawn with: far from any run's.
SAMPLE_GENERATION = 2**31 - 7


@dataclass(frozen=True)
class RobustnessSamples(Artifact):
    """Each engine's perturbed fitness, to plot (``robustness.png``): ``engines`` as
    robustness.json has them, ``gap`` the perturbations in words."""

    engines: list[dict[str, Any]]
    gap: str
    title: str = ""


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


def engine_robustness(env: Quadruped, champ: Champion, samples: int) -> EngineRobustness:
    """The champion on its nominal robot and on ``samples`` robots across the gap of the
    environment's ``[robustness]`` section, on the environment's engine (the draws from keys
    of :data:`SAMPLE_GENERATION`, which no evaluation uses)."""
    genome, key = np.asarray(champ.genome)[None], np.asarray(champ.key)[None]
    nominal = float(env.evaluate_under(genome, key, Gap()).fitness[0])
    keys = eval_keys(env.seed, SAMPLE_GENERATION, samples)
    res = env.evaluate_under(np.repeat(genome, samples, 0), keys,
                             env.settings.robustness.gap())
    labels = [list((i or {}).get("labels") or []) for i in (res.info or [])]
    return EngineRobustness(env.settings.physics.engine, nominal, res.fitness, labels)


def robustness_test(env: Any, champ: Champion) -> dict[str, Any] | None:
    """What a finishing quadruped run records of its champion across the gap, with
    ``robustness.test_samples`` set (None otherwise): its own engine's transfer score."""
    section = getattr(env.settings, "robustness", None)
    if not isinstance(env, Quadruped) or section is None or not section.test_samples:
        return None
    r = engine_robustness(env, champ, section.test_samples).as_json()
    return {k: r[k] for k in ("engine", "nominal", "transfer", "p10", "median", "worst",
                              "samples")}
