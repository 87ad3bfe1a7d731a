"""Creature commands (seed 001): ``import-dna``, ``evaluate`` and ``crosscheck``.

- ``evobots import-dna FILE.csv [--out RUN_DIR]``: the creature framework's elite CSV
  becomes a run directory whose champion is that DNA, so ``replay``, ``export-model``,
  ``evaluate`` and ``crosscheck`` work on it like on any evolved run.
- ``evobots evaluate RUN_DIR|DNA.csv [--engine] [--mode] [--terrain] [--fitness]``: score
  one creature under other settings and print its fitness, distance and labels.
- ``evobots crosscheck RUN_DIR [--top K]``: re-score the champion (or the top K of the
  final population) in the other engine; a ratio outside [1/2, 2] labels the creature
  ``engine-dependent``, the mark of an exploit of one engine's contact model.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from .argtypes import whole

#: The preset an imported DNA is evaluated under unless --preset names another.
IMPORT_PRESET = "creature-climb"
#: ``--fitness`` choices: every measure (see :mod:`evobots.environments.creature`).
MEASURE_CHOICES = ("distance", "framework-distance", "max-distance", "final-height",
                   "max-height", "climb", "height-naive")
#: Fitness ratios between engines beyond which a creature is engine-dependent.
RATIO_RANGE = (0.5, 2.0)


def register(sub: Any) -> None:
    p = sub.add_parser("import-dna", help="make a run directory from a creature framework "
                       "elite CSV (one gene of 17 values per line)")
    p.add_argument("csv", type=Path, metavar="FILE.csv")
    p.add_argument("--out", type=Path, help="run directory (default runs/import-<name>)")
    p.add_argument("--preset", default=IMPORT_PRESET,
                   help=f"creature preset or config to evaluate it under (default "
                        f"{IMPORT_PRESET})")
    _sim_flags(p)
    p.add_argument("--force", action="store_true", help="replace a run already in --out")
    p.set_defaults(func=cmd_import_dna)

    p = sub.add_parser("evaluate", help="score one creature (a run's champion or a DNA "
                       "CSV) and print its fitness, distance and labels; with --terrains, "
                       "any physics run's champion on held-out worlds")
    p.add_argument("source", type=Path, metavar="RUN_DIR|DNA.csv")
    _sim_flags(p)
    p.add_argument("--terrains", type=whole(1, 10_000), metavar="N",
                   help="score the run's champion on N held-out worlds of its terrain's "
                   "family (terrain.family ranges) and print the generalisation score: "
                   "mean, worst and 95%% CI (quadruped and creature runs)")
    p.add_argument("--family", metavar="KIND",
                   help="with --terrains: the held-out worlds' terrain kind (default the "
                   "run's own), e.g. stairs, room, corridor, flat, mountain")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("crosscheck", help="re-score a run's champion (or top K) in the other "
                       "physics engine and compare")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--top", type=whole(1, 1000), default=1, metavar="K",
                   help="the K best of the final population (default 1: the champion)")
    p.set_defaults(func=cmd_crosscheck)


def _sim_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--engine", choices=("mujoco", "pybullet"))
    p.add_argument("--mode", choices=("compat", "default"))
    p.add_argument("--terrain", choices=("flat", "mountain", "framework-mountain"))
    p.add_argument("--fitness", choices=MEASURE_CHOICES)
    p.add_argument("--gene-spec", metavar="NAME",
                   help="how the CSV's genes decode: a variant of the framework's "
                        "get_gene_spec (1/4, 2/3, 2/2, 1/3-r0.5; default: the run's, "
                        "else 1/4)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key (repeatable)")


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for flag, key in (("engine", "physics.engine"), ("mode", "physics.mode"),
                      ("terrain", "terrain.kind"), ("fitness", "fitness.measure"),
                      ("gene_spec", "dna.gene_spec")):
        if getattr(args, flag, None) is not None:
            out[key] = getattr(args, flag)
    return out


def _dna_overrides(genes: np.ndarray) -> dict[str, Any]:
    """Config keys that make generation 0 this DNA (and allow as many genes)."""
    return {"dna.initial": genes.tolist(), "dna.max_genes": max(12, len(genes)),
            "dna.start_genes": min(3, len(genes)), "dna.min_genes": 1}


def _check_creature(config: Any, where: str) -> None:
    if config.environment.kind != "creature":
        raise UserError(f"{where}: environment {config.environment.kind!r} has no creatures "
                        "(use a creature preset: creature-walk, creature-climb, "
                        "creature-climb-compat)")


# ---------------------------------------------------------------------------- import-dna
def cmd_import_dna(args: argparse.Namespace) -> int:
    from ..config import build_config
    from ..runs import RunLoop
    from ..sim.dna_csv import read_dna_csv

    genes = read_dna_csv(args.csv)
    _say_spec(args, args.csv)
    base, _ = build_config(args.preset)
    _check_creature(base, f"--preset {args.preset}")
    over = _dna_overrides(genes) | _overrides(args)
    # Two copies of the DNA for one generation: the smallest GA run, whose champion is it.
    over |= {"optimizer.population": 2, "optimizer.generations": 1, "optimizer.elitism": 1}
    config: Any
    config, _ = build_config(args.preset, args.sets, overrides=over,
                             overrides_from=f"{args.csv}")
    out = args.out or Path("runs") / f"import-{args.csv.stem}"
    runner = RunLoop.create(config, out, preset=f"import-dna {args.csv.name}", force=args.force)
    args.active_run = out
    result = runner.run(quiet=True)
    best = runner.store.read_best()
    info = best.get("info") or {}
    print(f"imported {len(genes)} genes from {args.csv} (gene spec "
          f"{info.get('gene_spec', '1/4')}): fitness {result.best_fitness:.6g} "
          f"({config.fitness.measure}), labels: {', '.join(info.get('labels') or []) or 'none'}")
    print(f"run: {out}")
    return 0


def _say_spec(args: argparse.Namespace, csv: Path) -> None:
    """Read the gene spec a DNA file's sidecar names (``FILE.csv.json``, written by
    ``export --format dna-csv``) when ``--gene-spec`` is not given, or say in one line
    which spec is assumed: a CSV does not record its spec."""
    if getattr(args, "gene_spec", None) is not None or any(
            s.split("=", 1)[0].strip() == "dna.gene_spec" for s in args.sets):
        return
    from ..sim.dna_csv import read_gene_spec

    spec = read_gene_spec(csv)
    if spec is not None:
        args.gene_spec = spec
        return
    print(f"{csv}: assuming gene spec 1/4 (the common get_gene_spec); a CSV does not "
          "record its spec: pass --gene-spec 2/3 (or another) for files of other framework "
          "copies")


# ---------------------------------------------------------------------------- evaluate
def _environment(config: Any) -> Any:
    from ..runs.experiment import build_environment

    return build_environment(config)


def score_genome(config: Any, genome: np.ndarray, key: np.ndarray) -> tuple[float, dict[str, Any]]:
    env = _environment(config)
    try:
        result = env.evaluate(np.atleast_2d(genome), np.atleast_2d(key))
    finally:
        env.close()
    assert result.info is not None
    return float(result.fitness[0]), result.info[0]


def _source(args: argparse.Namespace) -> tuple[Any, np.ndarray, np.ndarray, str]:
    """(config, genome, key, name) of the creature to evaluate."""
    from ..config import build_config

    src: Path = args.source
    over = _overrides(args)
    if src.is_dir():
        from ..runs import RunLoop

        runner = RunLoop.open(src)
        _check_creature(runner.config, str(src))
        champ = runner.champion() if runner.optimizer.best_genome is not None else None
        runner.environment.close()
        if champ is None:
            raise UserError(f"{src}: the run has no champion yet")
        config, _ = build_config(str(runner.store.config), args.sets, overrides=over,
                                 overrides_from="the command line")
        args.config_source, args.config_overrides = runner.store.config, over
        return config, champ.genome, np.asarray(champ.key), str(src)
    if not src.exists():
        raise UserError(f"{src}: no such run directory or DNA file")
    from ..sim.dna_csv import read_dna_csv

    genes = read_dna_csv(src)
    _say_spec(args, src)
    over |= _overrides(args)
    config, _ = build_config(IMPORT_PRESET, args.sets, overrides=_dna_overrides(genes) | over,
                             overrides_from="the command line")
    args.config_source, args.config_overrides = IMPORT_PRESET, _dna_overrides(genes) | over
    env = _environment(config)
    genome = env.initial_population(np.random.default_rng(0), 1)[0]
    env.close()
    return config, genome, np.array([config.seed, 0, 0]), str(src)


def cmd_evaluate(args: argparse.Namespace) -> int:
    if args.terrains is not None:
        from .generalisation import cmd_generalisation

        return cmd_generalisation(args)
    if args.family is not None:
        raise UserError("--family: held-out worlds are asked for with --terrains N")
    config, genome, key, name = _source(args)
    fitness, info = score_genome(config, genome, key)
    physics, fit = config.physics, config.fitness
    print(f"{name}: {physics.engine}, {physics.mode} mode, {config.terrain.kind} terrain, "
          f"gene spec {info.get('gene_spec', '1/4')}")
    print(f"  fitness   {fitness:.6g} ({fit.measure})")
    print(f"  distance  {info.get('distance', 0.0):.4f} m (horizontal, start to end)")
    if "framework_distance" in info:
        print(f"  framework {info['framework_distance']!r} m (the framework's distance "
              "travelled: 3-D, first to last step)")
    if physics.engine == "pybullet" and physics.mode == "compat" and config.terrain.kind != "flat":
        # The figure the framework's run_creature prints for this DNA is on its plane.
        from ..config import build_config

        flat, _ = build_config(str(args.config_source), args.sets,
                               overrides=args.config_overrides | {"terrain.kind": "flat"},
                               overrides_from="the command line")
        _, flat_info = score_genome(flat, genome, key)
        print(f"  run_creature {flat_info['framework_distance']!r} m (the framework's "
              "distance travelled on its flat ground, as its run_creature measures it)")
        if config.terrain.kind == "mountain":
            print("  note      compat on our own mountain builds the body plan; the "
                  "framework's own arena and mesh is --terrain framework-mountain")
    print(f"  climb     {info.get('climb', 0.0):.4f} m")
    print(f"  height    {info.get('max_height', 0.0):.4f} m (highest root)")
    print(f"  labels    {', '.join(info.get('labels') or []) or 'none'}")
    for note in info.get("notes") or []:
        print(f"  note      {note}")
    return 0


# ---------------------------------------------------------------------------- crosscheck
def other_engine(engine: str) -> str:
    return "pybullet" if engine == "mujoco" else "mujoco"


def engine_ratio(a: float, b: float) -> float:
    """``b / a``, with 0/0 = 1 (both engines agree the creature goes nowhere)."""
    if a == 0 and b == 0:
        return 1.0
    return math.inf if a == 0 else b / a


def cmd_crosscheck(args: argparse.Namespace) -> int:
    from ..config import build_config
    from ..problem import eval_keys
    from ..runs import RunLoop
    from ..runs.store import atomic_write_text
    from ..sim.backend import require_engine

    runner = RunLoop.open(args.run_dir)
    run_config: Any = runner.config
    try:
        _check_creature(runner.config, str(args.run_dir))
        opt = runner.optimizer
        if opt.best_genome is None or opt.population is None or opt.fitness is None:
            raise UserError(f"{args.run_dir}: the run has no champion yet")
        champ = runner.champion()
        if args.top == 1:
            picks = [(champ.genome, np.asarray(champ.key))]
        else:
            order = np.argsort(-opt.fitness, kind="stable")[: args.top]
            keys = eval_keys(runner.config.seed, opt.generation, len(opt.fitness))
            picks = [(opt.population[i], keys[i]) for i in order]
    finally:
        runner.environment.close()
    here = run_config.physics.engine
    there = other_engine(here)
    # Before the first line of the table: both engines score every creature.
    require_engine(there, f"crosscheck on {there}")
    config_here = run_config
    config_there, _ = build_config(str(runner.store.config), overrides={"physics.engine": there},
                                   overrides_from="crosscheck")
    rows = []
    print(f"{args.run_dir}: {here} (evolved) vs {there}, {run_config.physics.mode} mode, "
          f"fitness {run_config.fitness.measure}")
    print(f"{'#':>3} {here:>10} {there:>10} {'ratio':>7}  labels")
    for i, (genome, key) in enumerate(picks, 1):
        fa, ia = score_genome(config_here, genome, key)
        fb, ib = score_genome(config_there, genome, key)
        ratio = engine_ratio(fa, fb)
        labels = sorted(set(ia.get("labels") or []) | set(ib.get("labels") or []))
        if not RATIO_RANGE[0] <= ratio <= RATIO_RANGE[1]:
            labels.append("engine-dependent")
        rows.append({"rank": i, here: fa, there: fb,
                     "ratio": ratio if math.isfinite(ratio) else None, "labels": labels})
        shown = f"{ratio:7.3f}" if math.isfinite(ratio) else f"{'inf':>7}"
        print(f"{i:>3} {fa:>10.4g} {fb:>10.4g} {shown}  {', '.join(labels) or 'none'}")
    out = runner.store.root / "crosscheck.json"
    atomic_write_text(out, json.dumps({"engines": [here, there], "range": RATIO_RANGE,
                                       "creatures": rows}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0
