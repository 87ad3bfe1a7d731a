"""Damage recovery: a finished map, a damage, and Intelligent Trial and Error on the damaged
robot (``evobots adapt``).

The run's config is rebuilt with ``[damage]`` set (and, if asked, another engine); every
trial is one simulation of one elite, with its own evaluation key, on the damaged robot;
:class:`~evobots.algorithms.trial_and_error.IntelligentTrialAndError` picks each next
elite from the map and the trials so far. The results are data (``adapt.json``) and
artifacts for report/: the trials' plot (``adapt.png``) and the recovered gait's replay
(``recovered.npz``, filmed as ``recovered.png`` and ``recovered.mp4``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..algorithms.trial_and_error import IntelligentTrialAndError, TrialSettings
from ..artifacts import Artifact, Output, ReplayMedia, render
from ..config import validate
from ..errors import UserError
from ..problem import Champion, Environment, environment_for
from .elites import elite_at
from .run_loop import RunLoop
from .store import atomic_write_text


@dataclass(frozen=True)
class AdaptTrials(Artifact):
    """The trials of one recovery, to plot (``adapt.png``): each trial's predicted and
    measured fitness, and the intact champion's fitness on the damaged robot."""

    trials: list[dict[str, Any]]
    damage: str
    baseline: float | None = None
    title: str = ""


@dataclass
class Recovery:
    """What a recovery found: every trial, the best, why it stopped, and the files."""

    damage: str
    trials: list[dict[str, Any]]
    best: dict[str, Any]
    stop_reason: str
    baseline: dict[str, Any]
    wall_s: float
    outputs: list[Path] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {"damage": self.damage, "stop_reason": self.stop_reason,
                "trials": self.trials, "best": self.best, "intact_champion": self.baseline,
                "wall_s": round(self.wall_s, 3)}


Report = Callable[[dict[str, Any]], None]


def damaged_environment(runner: RunLoop, damage: str, engine: str | None = None
                        ) -> Environment:
    """The run's environment with ``damage`` done to its robot (and on ``engine``)."""
    config = runner.config
    env_cls = type(runner.environment)
    if "damage" not in getattr(env_cls.Settings, "model_fields", {}):
        raise UserError(f"--damage: environment {config.environment.kind} has no damage to "
                        "apply (the quadruped's are locked:JOINT, weak:JOINT=F, short:LEG, "
                        "missing:LEG, spine-locked, friction=F)")
    data = config.model_dump(mode="json", exclude_none=True)
    data["damage"] = {"spec": damage}
    if engine is not None:
        data.setdefault("physics", {})["engine"] = engine
    try:
        env = environment_for(validate(data, "--damage"), data)
    except UserError as e:
        # The spec was given as --damage, not written in a config.
        raise UserError(str(e).replace("damage.spec: ", "--damage ", 1)) from None
    env.require()
    return env


def adapt(run_dir: Path, damage: str, *, trials: int = 20, engine: str | None = None,
          out: Path | None = None, settings: TrialSettings | None = None,
          report: Report | None = None, video: bool = True, quiet: bool = True) -> Recovery:
    """Recover from ``damage`` with the map of the finished run in ``run_dir``; writes
    ``adapt.json``, ``adapt.png`` and the recovered gait's replay and video into ``out``
    (default: the run directory). ``report`` is called with each trial as it is made."""
    runner = RunLoop.open(run_dir)
    champ = runner.finished_champion()
    arrays = runner.store.read_archive()
    env = damaged_environment(runner, damage, engine)
    t0 = time.perf_counter()
    try:
        seed, space = runner.config.seed, runner.optimizer.space
        lo, hi = arrays["ranges"][:, 0], arrays["ranges"][:, 1]
        points = np.clip((arrays["measures"] - lo) / (hi - lo), 0.0, 1.0)
        base = settings or TrialSettings()
        ite = IntelligentTrialAndError(points, arrays["fitness"],
                                       TrialSettings(trials=trials, alpha=base.alpha,
                                                     kappa=base.kappa,
                                                     length_scale=base.length_scale,
                                                     noise=base.noise))
        done: list[dict[str, Any]] = []
        while ite.stop_reason() is None:
            row = ite.ask()
            predicted = float(ite.posterior()[0][row])
            champion = elite_at(arrays, row, seed, space)
            res = env.evaluate(champion.genome[None], champion.key[None])
            value = float(res.fitness[0])
            ite.tell(row, value)
            info = res.info[0] if res.info else {}
            trial = {"trial": len(done) + 1, "elite": row, "cell": int(arrays["cell"][row]),
                     "predicted": round(predicted, 6), "measured": value,
                     "intact": float(arrays["fitness"][row]),
                     "labels": list(info.get("labels") or [])}
            done.append(trial)
            if report:
                report(trial)
        best_row, best_value = ite.best()
        # The best as the optimizer holds it: a map's environment is static, so that is the
        # champion, and re-scoring it on the whole robot would only repeat its simulation.
        whole = env.evaluate(champ.genome[None], champ.key[None])
        baseline = {"fitness_intact": float(champ.fitness),
                    "fitness_damaged": float(whole.fitness[0])}
        best = next(t for t in done if t["elite"] == best_row) | {"measured": best_value}
        recovery = Recovery(damage, done, best, ite.stop_reason() or "trials", baseline,
                            time.perf_counter() - t0)
        recovery.outputs = _write(recovery, env, elite_at(arrays, best_row, seed, space),
                                  out or run_dir, video=video, quiet=quiet,
                                  title=f"{runner.preset} (seed {seed})")
    finally:
        env.close()
        runner.environment.close()
    return recovery


def _write(recovery: Recovery, env: Any, best: Champion, out: Path, *, video: bool,
           quiet: bool, title: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    best.info = {**best.info, "damage": recovery.damage}
    saved = env.replay(best).save(out / "recovered.npz")
    items: list[Output] = [AdaptTrials(recovery.trials, recovery.damage,
                                       recovery.baseline["fitness_damaged"], title),
                           saved, ReplayMedia(saved, basename="recovered")]
    try:
        files = render(items, out, quiet=quiet, video=video)
        atomic_write_text(out / "adapt.json", json.dumps(recovery.as_json(), indent=1) + "\n")
    except OSError as e:
        raise UserError(f"{e.filename or out}: cannot write ({e.strerror or e})") from None
    return [out / "adapt.json", *files]
