"""How far MuJoCo's ``compat`` creatures are from PyBullet's: MuJoCo-compat ÷ PyBullet-compat.

Seed 001 (``001_e0ca6cfaada6d886.txt``, 4.1-4.4) evolves its creatures in PyBullet with a
public coursework framework. On PyBullet, ``physics.mode = "compat"`` runs that framework's
procedure call for call (``evobots.sim.pybullet.framework``); on MuJoCo, compat compiles the
engine-neutral body plan of ``creature_plan(..., mode="compat")`` with the framework's
numbers wherever MuJoCo can carry them (sizes and masses as written, PyBullet's inertia of
its mesh cylinders, friction 0.25, PyBullet's link damping 0.04; see docs/creatures.md).
MuJoCo still is not PyBullet (another contact model and solver, a velocity servo instead of
Bullet's velocity-motor constraint, exact cylinders instead of meshes), so this script
measures what is left, over seeded random DNAs of 1 to 6 genes (at most 64 links after
recurrence, gene spec 1/4):

- **flat**: ``terrain.kind = "flat"``, the drop from (0, 0, 2.5), fitness
  ``framework-distance`` (the framework's 3-D distance from the first to the last position,
  so about 2 m of it is the fall);
- **mountain**: ``terrain.kind = "framework-mountain"`` (the coursework's arena and mesh),
  the drop at (5, -4, 1), fitness ``final-height`` (the root's last height).

Per ground and MuJoCo variant it prints the median and interquartile range of the ratio
MuJoCo ÷ PyBullet of the raw measure (before any zeroing by labels), the share of
creatures within ±10 % and within ``evobots crosscheck``'s range [0.5, 2], and how many
MuJoCo runs were labelled ``unstable``. Variants (``--variants``):

- ``after``: the compat plan as built now;
- ``before``: the compat plan as it was built before it carried the framework's numbers:
  sizes raised to 1 cm radius and 2 cm length, mass π r² l of those sizes but at least 1 g,
  inertia from the exact cylinder, friction 0.5, no damping;
- ablations of ``after``, each undoing one thing: ``no-damping``, ``cylinder-inertia``
  (inertia of the exact cylinder), ``friction-0.5``, ``min-sizes`` (sizes and masses raised
  as in ``before``, with their own box inertia).

    python benchmarks/creature_mujoco_compat.py [--dnas 50] [--seed 16]
        [--variants before,after] [--grounds flat,mountain] [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import sys
import time
from typing import Any

import numpy as np

MAX_LINKS = 64
MEASURE = {"flat": "framework-distance", "mountain": "final-height"}
INFO_KEY = {"framework-distance": "framework_distance", "final-height": "final_height"}
TERRAIN = {"flat": "flat", "mountain": "framework-mountain"}
VARIANTS = ("before", "after", "no-damping", "cylinder-inertia", "friction-0.5", "min-sizes")
#: ``evobots crosscheck``'s range of engine ratios that are not flagged.
CROSSCHECK = (0.5, 2.0)


def random_dnas(n: int, seed: int) -> list[np.ndarray]:
    """``n`` seeded random DNAs of 1 to 6 genes, each at most ``MAX_LINKS`` links."""
    from evobots.robots.creature import decode_dna, expanded_count

    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < n:
        dna = rng.random((int(rng.integers(1, 7)), 17))
        if expanded_count(decode_dna(dna)) <= MAX_LINKS:
            out.append(dna)
    return out


def variant_plan(plan: Any, variant: str) -> Any:
    """The compat ``plan`` (as built now) turned into ``variant``."""
    from evobots.robots.creature import (
        MIN_LENGTH,
        MIN_MASS,
        MIN_RADIUS,
        bullet_cylinder_inertia,
    )

    if variant == "after":
        return plan
    links = []
    for lk in plan.links:
        (g,) = lk.geoms
        r, half = g.size
        new_lk = lk
        if variant in ("before", "min-sizes"):
            r2, h2 = max(r, MIN_RADIUS), max(half, 0.5 * MIN_LENGTH)
            mass = max(math.pi * r2 * r2 * 2.0 * h2, MIN_MASS)
            new_lk = dataclasses.replace(
                lk, mass=mass, geoms=(dataclasses.replace(g, size=(r2, h2)),),
                inertia=bullet_cylinder_inertia(r2, 2.0 * h2, mass))
        if variant == "before":
            new_lk = dataclasses.replace(
                new_lk, inertia=None, velocity_damping=0.0,
                geoms=(dataclasses.replace(new_lk.geoms[0], friction=0.5),))
        elif variant == "no-damping":
            new_lk = dataclasses.replace(lk, velocity_damping=0.0)
        elif variant == "cylinder-inertia":
            new_lk = dataclasses.replace(lk, inertia=None)
        elif variant == "friction-0.5":
            new_lk = dataclasses.replace(lk, geoms=(dataclasses.replace(g, friction=0.5),))
        links.append(new_lk)
    return dataclasses.replace(plan, links=tuple(links))


def environment(engine: str, ground: str) -> Any:
    from evobots.config import build_config
    from evobots.runs.experiment import build_environment

    sets = [f"physics.engine='{engine}'", "physics.mode='compat'",
            f"terrain.kind='{TERRAIN[ground]}'", f"fitness.measure='{MEASURE[ground]}'",
            "dna.max_genes=12",
            f"dna.max_links={MAX_LINKS}", "physics.threads=1"]
    config, _ = build_config("creature-climb", sets)
    return build_environment(config)


def pybullet_value(env: Any, dna: np.ndarray, ground: str) -> tuple[float, list[str]]:
    genome = env.space.from_genes(dna)
    result = env.evaluate(np.atleast_2d(genome), np.zeros((1, 3), dtype=np.uint64))
    info = result.info[0]
    return float(info[INFO_KEY[MEASURE[ground]]]), list(info.get("labels") or [])


def mujoco_value(env: Any, dna: np.ndarray, ground: str, variant: str
                 ) -> tuple[float, list[str]]:
    genome = env.space.from_genes(dna)
    plan, motors, notes = env.body(genome)
    plan = variant_plan(plan, variant)
    key = np.zeros(3, dtype=np.uint64)
    world = env.backend.compile(plan, env.terrain(key), env.physics)
    traj = env.backend.simulate(world, env.motors([motors]), env.settings.physics.seconds)[0]
    info = env.score(traj, world, notes)[1]
    return float(info[INFO_KEY[MEASURE[ground]]]), list(info.get("labels") or [])


def ratio(mj: float, pb: float) -> float:
    if mj == 0 and pb == 0:
        return 1.0
    return math.inf if pb == 0 else mj / pb


def summary(ratios: list[float], unstable: int) -> dict[str, Any]:
    r = np.array(ratios, dtype=np.float64)
    finite = r[np.isfinite(r)]
    q25, q50, q75 = (np.percentile(finite, [25, 50, 75]).tolist() if finite.size
                     else [math.nan] * 3)
    return {
        "n": int(r.size), "median": q50, "q25": q25, "q75": q75,
        "within_10pct": float(np.mean(np.abs(r - 1.0) <= 0.1)),
        "within_crosscheck": float(np.mean((r >= CROSSCHECK[0]) & (r <= CROSSCHECK[1]))),
        "unstable": unstable,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dnas", type=int, default=50, help="random DNAs (default 50)")
    ap.add_argument("--seed", type=int, default=16, help="seed of the DNAs (default 16)")
    ap.add_argument("--variants", default="before,after",
                    help=f"MuJoCo variants, comma-separated, of: {', '.join(VARIANTS)}")
    ap.add_argument("--grounds", default="flat,mountain", help="flat, mountain or both")
    ap.add_argument("--json", metavar="FILE", help="also write every value and the summary")
    args = ap.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    grounds = [g for g in args.grounds.split(",") if g]
    for v in variants:
        if v not in VARIANTS:
            ap.error(f"--variants: unknown variant {v!r} (known: {', '.join(VARIANTS)})")
    for g in grounds:
        if g not in MEASURE:
            ap.error(f"--grounds: unknown ground {g!r} (flat or mountain)")
    import pybullet  # noqa: F401  (fail early: the comparison needs it)

    dnas = random_dnas(args.dnas, args.seed)
    rows: list[dict[str, Any]] = []
    summaries: dict[str, dict[str, Any]] = {}
    t0 = time.perf_counter()
    for ground in grounds:
        pb_env, mj_env = environment("pybullet", ground), environment("mujoco", ground)
        try:
            for i, dna in enumerate(dnas):
                pb, pb_labels = pybullet_value(pb_env, dna, ground)
                row: dict[str, Any] = {"ground": ground, "dna": i, "genes": len(dna),
                                       "links": len(mj_env.body(mj_env.space.from_genes(
                                           dna))[0].links),
                                       "pybullet": pb, "pybullet_labels": pb_labels}
                for v in variants:
                    mj, labels = mujoco_value(mj_env, dna, ground, v)
                    row[v] = mj
                    row[f"{v}_labels"] = labels
                    row[f"{v}_ratio"] = ratio(mj, pb)
                rows.append(row)
                print(f"  {ground:8} dna {i:2} links {row['links']:2}  pybullet {pb:8.4f}  "
                      + "  ".join(f"{v} {row[v]:8.4f} ({row[f'{v}_ratio']:6.3f})"
                                  for v in variants), file=sys.stderr, flush=True)
        finally:
            pb_env.close()
            mj_env.close()
        for v in variants:
            rs = [r[f"{v}_ratio"] for r in rows if r["ground"] == ground]
            bad = sum("unstable" in r[f"{v}_labels"] for r in rows if r["ground"] == ground)
            summaries[f"{ground}/{v}"] = summary(rs, bad)
    wall = time.perf_counter() - t0

    print(f"MuJoCo-compat ÷ PyBullet-compat over {len(dnas)} random DNAs (seed {args.seed}, "
          f"1-6 genes, <= {MAX_LINKS} links), raw measure before zeroing")
    print(f"{'ground':9} {'measure':19} {'variant':17} {'median':>7} {'IQR':>15} "
          f"{'±10%':>5} {'[0.5,2]':>7} {'unstable':>8}")
    for key, s in summaries.items():
        ground, v = key.split("/")
        print(f"{ground:9} {MEASURE[ground]:19} {v:17} {s['median']:7.3f} "
              f"{s['q25']:7.3f}-{s['q75']:<7.3f} {s['within_10pct']:5.0%} "
              f"{s['within_crosscheck']:7.0%} {s['unstable']:8d}")
    print(f"{wall:.0f} s on {platform.machine()} ({platform.python_version()})")
    if args.json:
        def clean(x: Any) -> Any:
            return None if isinstance(x, float) and not math.isfinite(x) else x

        out = {"dnas": len(dnas), "seed": args.seed, "variants": variants,
               "summary": summaries, "wall_s": wall,
               "rows": [{k: clean(v) for k, v in r.items()} for r in rows]}
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
            f.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
