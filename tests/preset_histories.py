"""Short settings per preset, and a run's history.csv without its wall-time column."""

from __future__ import annotations

import csv
import io
from pathlib import Path

SEED = 7
#: Short but not trivial: several generations, every part of each preset exercised.
SHORT: dict[str, list[str]] = {
    "x-squared": [],
    "x-squared-inbreeding": [],
    "x-squared-two-peaks": [],
    "onemax": ["ga.population=40", "ga.generations=8"],
    "light-seeker": ["ga.population=20", "ga.generations=6"],
    "light-seeker-fixed": ["ga.population=20", "ga.generations=6"],
    "quadruped-sine": ["optimizer.population=6", "optimizer.generations=3",
                       "physics.seconds=1.0"],
    "quadruped-sine-ga": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "quadruped-sine-stairs": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "quadruped-cgp": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "quadruped-cgp-sensors": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "quadruped-cgp-stairs": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "quadruped-cgp-boxes": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "cgp-parity3": ["es.generations=40"],
    "cgp-parity4": ["es.generations=40"],
    "cgp-parity5": ["es.generations=40"],
    "cgp-koza1": ["es.generations=40"],
    "cgp-koza2": ["es.generations=40"],
    "cgp-koza3": ["es.generations=40"],
    "creature-walk": ["ga.population=6", "ga.generations=3", "sim.seconds=1.0"],
    "creature-climb": ["ga.population=6", "ga.generations=3", "sim.seconds=1.0"],
    "creature-climb-compat": ["ga.population=6", "ga.generations=3", "sim.seconds=1.0"],
    "creature-cgp-walk": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "creature-cgp-climb": ["ga.population=6", "ga.generations=3", "physics.seconds=1.0"],
    "quadruped-map-elites": ["optimizer.population=8", "optimizer.generations=3",
                             "optimizer.cells=30", "optimizer.cvt_samples=1000",
                             "physics.seconds=1.0"],
    "quadruped-cgp-map-elites": ["optimizer.population=8", "optimizer.generations=3",
                                 "optimizer.cells=30", "optimizer.cvt_samples=1000",
                                 "physics.seconds=1.0"],
    "gym-pendulum": ["optimizer.generations=4", "gym.episodes=2", "gym.test_episodes=0"],
    "creature-map-elites": ["optimizer.population=6", "optimizer.generations=3",
                            "physics.seconds=1.0"],
}


def strip_wall(text: str) -> str:
    rows = list(csv.DictReader(io.StringIO(text)))
    if not rows:
        return text
    cols = [c for c in rows[0] if c != "wall_s"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def history_of(preset: str, run_dir: Path) -> str:
    """Run ``preset`` with its short settings (no media) and return its history sans wall."""
    from evobots.config import build_config
    from evobots.runs import RunLoop

    config, _ = build_config(preset, SHORT[preset], SEED)
    runner = RunLoop.create(config, run_dir, preset=preset)
    while not runner.optimizer.done:
        runner.step()
    return strip_wall((run_dir / "history.csv").read_text())
