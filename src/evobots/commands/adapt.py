"""Damage recovery: ``evobots adapt RUN_DIR --damage SPEC [--trials N] [--engine E]``.

Takes a finished map (a ``map-elites`` or ``cma-me`` run), damages its robot and searches the
map for a gait that still works by Intelligent Trial and Error, one simulation a trial
(:mod:`evobots.runs.adapt`). Prints each trial, then writes ``adapt.json``, ``adapt.png``
and the recovered gait's video into the run directory (or ``--out``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .argtypes import above, whole


def register(sub: Any) -> None:
    p = sub.add_parser("adapt", help="recover from damage by trial and error over a run's "
                       "map of elites (Cully et al. 2015)")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--damage", required=True, metavar="SPEC",
                   help="what is broken: locked:JOINT, weak:JOINT=F, short:LEG, missing:LEG, "
                   "spine-locked, friction=F (several joined by commas)")
    p.add_argument("--trials", type=whole(1, 100_000), default=20, metavar="N",
                   help="at most this many trials (default 20)")
    p.add_argument("--alpha", type=above(0.0, 1.0), default=0.9, metavar="A",
                   help="stop once the best trial reaches this fraction of the highest upper "
                   "bound left (default 0.9, the paper's)")
    p.add_argument("--length-scale", type=above(0.0, 100.0), default=0.4, metavar="L",
                   help="the Matern kernel's length scale in the map's unit measure space "
                   "(default 0.4, the paper's)")
    p.add_argument("--engine", choices=("mujoco", "pybullet"),
                   help="simulate the damaged robot on this engine (default the run's)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="where adapt.json and the video go (default RUN_DIR)")
    p.add_argument("--no-video", action="store_true", help="the recovered gait's still only")
    p.set_defaults(func=cmd_adapt)


def cmd_adapt(args: argparse.Namespace) -> int:
    from ..algorithms.trial_and_error import TrialSettings
    from ..runs.adapt import adapt

    def show(t: dict[str, Any]) -> None:
        labels = f"  [{', '.join(t['labels'])}]" if t["labels"] else ""
        print(f"trial {t['trial']:>3}: elite {t['elite']:<5} (cell {t['cell']:<5}) predicted "
              f"{t['predicted']:9.4g}  measured {t['measured']:9.4g}  (intact "
              f"{t['intact']:.4g}){labels}", flush=True)

    result = adapt(args.run_dir, args.damage, trials=args.trials, engine=args.engine,
                   out=args.out, report=show,
                   settings=TrialSettings(alpha=args.alpha, length_scale=args.length_scale),
                   video=not args.no_video, quiet=False)
    b, base = result.best, result.baseline
    print(f"stopped after {len(result.trials)} trials ({result.stop_reason}): elite "
          f"{b['elite']} scores {b['measured']:.4g} on the damaged robot, where the intact "
          f"champion scores {base['fitness_damaged']:.4g} (it scored "
          f"{base['fitness_intact']:.4g} whole)")
    print("outputs:")
    for path in result.outputs:
        print(f"  {path}")
    return 0
