"""Robustness to the reality gap: ``evobots robustness RUN_DIR [--samples N] [--engine E]``.

Re-scores a finished quadruped run's champion on ``N`` perturbed robots (masses, friction,
servo strength, sensor noise, latency, dead band; :mod:`evobots.runs.robustness`) on one or
both engines, prints the distribution and the transfer score, and writes
``robustness.json``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .argtypes import whole


def register(sub: Any) -> None:
    p = sub.add_parser("robustness", help="re-score a run's champion across the reality gap "
                       "(perturbed physics, noisy sensors, slow servos): the transfer score")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--samples", type=whole(1, 100_000), default=50, metavar="N",
                   help="perturbed robots to score it on (default 50)")
    p.add_argument("--engine", choices=("mujoco", "pybullet", "both"),
                   help="simulate on this engine, or both (default the run's)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="a key of [robustness] for this test: mass, friction, strength, "
                   "sensor_noise, latency, dead_band (default the run's, else the defaults)")
    p.set_defaults(func=cmd_robustness)


def _sets(sets: list[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as [robustness] keys (``robustness.`` in front is allowed),
    values read as TOML as ``evobots run --set`` reads them."""
    from ..config import parse_set

    out: dict[str, Any] = {}
    for s in sets:
        path, value = parse_set(s)
        out[".".join(path[1:] if path[0] == "robustness" else path)] = value
    return out


def cmd_robustness(args: argparse.Namespace) -> int:
    from ..runs.rescore import robustness

    engines = (["mujoco", "pybullet"] if args.engine == "both"
               else [args.engine] if args.engine else None)
    result, path = robustness(args.run_dir, samples=args.samples, engines=engines,
                              overrides=_sets(args.sets))
    gap = ", ".join(f"{k} {v:g}" if isinstance(v, int | float) else f"{k} {v}"
                    for k, v in result["gap"].items())
    print(f"{result['samples']} perturbed robots ({gap})")
    for e in result["engines"]:
        print(f"{e['engine']}: nominal {e['nominal']:.4g}, perturbed median {e['median']:.4g}, "
              f"10th percentile {e['p10']:.4g}, worst {e['worst']:.4g}: transfer score "
              f"{e['transfer']:.3f}")
    print(f"wrote {path}")
    return 0
