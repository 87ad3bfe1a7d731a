"""Generalisation: ``evobots evaluate RUN_DIR --terrains N [--family KIND]``.

Scores a finished physics run's champion on ``N`` held-out worlds of its terrain's random
family (:mod:`evobots.runs.generalisation`), prints each world and the generalisation
score (mean, worst, 95% CI), and writes ``generalisation.json``.
"""

from __future__ import annotations

import argparse

from ..errors import UserError


def cmd_generalisation(args: argparse.Namespace) -> int:
    from ..runs.rescore import evaluate_run

    unused = [f"--{k.replace('_', '-')}" for k in ("mode", "terrain", "fitness", "gene_spec")
              if getattr(args, k, None) is not None]
    if unused:
        raise UserError(f"{unused[0]}: with --terrains the run's own settings are used "
                        "(change one for the test with --set KEY=VALUE)")
    if not args.source.is_dir():
        raise UserError(f"{args.source}: --terrains scores a run's champion; give its run "
                        "directory")
    result, path = evaluate_run(args.source, terrains=args.terrains, family=args.family,
                                engine=args.engine, sets=args.sets)
    width = max(len(w) for w in result["worlds"])
    for world, f, labels in zip(result["worlds"], result["fitness"], result["labels"],
                                strict=True):
        note = f"  ({', '.join(labels)})" if labels else ""
        print(f"  {world:<{width}}  {f:.4g}{note}")
    lo, hi = result["ci95"]
    print(f"{result['terrains']} held-out {result['family']} worlds ({result['engine']}): "
          f"mean {result['mean']:.4g} (95% CI [{lo:.4g}, {hi:.4g}]), worst "
          f"{result['worst']:.4g}; in training {result['champion_fitness']:.4g}")
    print(f"wrote {path}")
    return 0
