"""How the champions of a thesis sweep move, in numbers, from their replays.

Seed 002 (``002_42885cbe6f1d3b39.txt``, 4.2.2, 4.4.2, 4.4.3) describes its champions'
gaits in words: the Basic runs moved "by twisting the central joint, and helping slightly
with the other legs"; a walk "with the diagonal legs"; gaits that "pull with one or two
legs"; champions that rise as high as they can and would fall "if run longer"; "little
symmetry". This script puts a number on each, for every finished run of a sweep folder:

- each joint's peak-to-peak swing over the champion's replay (the link's rotation relative
  to its parent about the joint axis), as a share of the joint's range: the spine, and the
  mean of the four hips and of the four knees;
- each leg's swing (the mean of its hip's and knee's), and ``legs``: how many legs swing at
  least half as much as the busiest one (1 or 2: a gait pulled by one or two legs);
- ``diag`` and ``lr``: the correlation of the hip angles of the diagonal pairs (FL-RR,
  FR-RL) and of the left/right pairs (FL-FR, RL-RR), each the mean of its two pairs. A trot
  has diag near +1 and lr near -1; a pace the reverse; near 0 both: no coupling between
  the legs, so little symmetry;
- ``rise``: the torso's highest point over the walk above where it started (cm);
- with ``--longer S``: the champion re-simulated for S s, and the first time at which its
  torso tilts past 60 degrees (the ``fell`` label's tilt), or "-" where it stays up; a
  time past the evaluation's end answers whether it would fall "if run longer".

It reads replays and run folders as data (nothing is unpickled).

    python benchmarks/thesis_gaits.py SWEEP_DIR [--json] [--longer 14]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=1)


def _conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


#: The legs, by the prefix of their joints' names; the pairs whose hips are correlated.
LEGS = ("FL", "FR", "RL", "RR")
DIAGONAL = (("FL", "RR"), ("FR", "RL"))
LEFT_RIGHT = (("FL", "FR"), ("RL", "RR"))
#: The ``fell`` label's tilt (evobots.sim.labels.LabelThresholds.fell_tilt_deg).
FELL_TILT_DEG = 60.0


def angles(replay: Any) -> dict[str, tuple[np.ndarray, float]]:
    """Each hinge's angle over the replay (relative to the first frame, so the joint's fixed
    placement drops out) and its range, by joint name."""
    names = [lk.name for lk in replay.plan.links]
    out = {}
    for i, lk in enumerate(replay.plan.links):
        if lk.parent is None or lk.joint is None or lk.joint.kind != "hinge":
            continue
        rel = _qmul(_conj(replay.quat[:, names.index(lk.parent)]), replay.quat[:, i])
        moved = _qmul(_conj(np.repeat(rel[:1], len(rel), axis=0)), rel)
        angle = 2 * np.arctan2(moved[:, 1:] @ np.asarray(lk.joint.axis, float), moved[:, 0])
        out[lk.joint.name] = (angle, float(lk.joint.upper - lk.joint.lower))
    return out


def swings(ang: dict[str, tuple[np.ndarray, float]]) -> dict[str, float]:
    """Each joint's peak-to-peak swing (of :func:`angles`), as a share of its range."""
    return {name: float((a.max() - a.min()) / span) if span > 0 else 0.0
            for name, (a, span) in ang.items()}


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's r of two angle series; 0 where either keeps still."""
    if a.std() < 1e-6 or b.std() < 1e-6:
        return 0.0
    return float(np.corrcoef(a, b)[0, 1])


def coupling(ang: dict[str, tuple[np.ndarray, float]]) -> dict[str, float]:
    """``diag`` and ``lr``: the mean correlation of the hips (of :func:`angles`) of the
    diagonal and of the left/right pairs (all hips turn about +y, so one motion has one
    sign on every leg)."""
    hip = {leg: ang[f"{leg}_hip"][0] for leg in LEGS if f"{leg}_hip" in ang}
    if len(hip) < 4:
        return {"diag": float("nan"), "lr": float("nan")}
    return {"diag": float(np.mean([_corr(hip[a], hip[b]) for a, b in DIAGONAL])),
            "lr": float(np.mean([_corr(hip[a], hip[b]) for a, b in LEFT_RIGHT]))}


def torso_up(replay: Any) -> np.ndarray:
    """The z component of the torso's up axis at each frame (1 upright, 0 on its side)."""
    q = replay.quat[:, 0]
    return np.asarray(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2))


def falls_after(run: Path, seconds: float) -> float | None:
    """The champion of ``run`` re-simulated for ``seconds``: the first time (s from the
    start of the walk) at which its torso tilts past :data:`FELL_TILT_DEG`, or None when it
    stays up."""
    import evobots

    replay = evobots.open_run(run).replay(seconds=seconds, fps=30)
    down = torso_up(replay) < np.cos(np.radians(FELL_TILT_DEG))
    return float(np.argmax(down) / replay.fps) if down.any() else None


def summarise(folder: Path, longer: float | None = None) -> list[dict[str, Any]]:
    from evobots.sim.replay import Replay

    rows = []
    for run in sorted(p for p in folder.iterdir() if (p / "replay.npz").exists()
                      and (p / "best.json").exists()):
        best = json.loads((run / "best.json").read_text())
        replay = Replay.load(run / "replay.npz")
        ang = angles(replay)
        sw = swings(ang)
        legs = {leg: float(np.mean([sw.get(f"{leg}_hip", 0.0), sw.get(f"{leg}_knee", 0.0)]))
                for leg in LEGS}
        busiest = max(legs.values())
        height = replay.pos[:, 0, 2]
        row = {
            "run": run.name, "fitness": best.get("fitness"),
            "labels": (best.get("info") or {}).get("labels") or [],
            "spine": sw.get("spine", float("nan")),
            "hips": float(np.mean([v for k, v in sw.items() if k.endswith("hip")])),
            "knees": float(np.mean([v for k, v in sw.items() if k.endswith("knee")])),
            **{f"leg_{leg}": v for leg, v in legs.items()},
            "legs": sum(v >= busiest / 2 for v in legs.values()) if busiest > 0 else 0,
            **coupling(ang),
            "rise_cm": float(100 * (height.max() - height[0])),
        }
        if longer is not None:
            row["falls_at_s"] = falls_after(run, longer)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--longer", type=float, metavar="S",
                    help="re-simulate each champion for S s and say when it falls")
    args = ap.parse_args(argv)
    rows = summarise(args.folder, args.longer)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("swing over the walk, peak to peak, as a share of the joint's range; legs: how "
          "many swing\nat least half as much as the busiest; diag, lr: hip correlation of "
          "the diagonal and\nleft/right pairs; rise: the torso's highest point above its "
          "start (cm)" + ("; falls: when it\ntips past 60 degrees, re-simulated for "
                          f"{args.longer:g} s" if args.longer else ""))
    falls = f" {'falls':>6}" if args.longer else ""
    print(f"{'run':<18} {'fitness':>8} {'spine':>5} {'hips':>5} {'knees':>5}   FL   FR   RL"
          f"   RR legs  diag    lr  rise{falls}  labels")
    for r in rows:
        fall = ""
        if args.longer:
            fall = f" {r['falls_at_s']:>6.1f}" if r["falls_at_s"] is not None else f" {'-':>6}"
        print(f"{r['run']:<18} {r['fitness']:>8.4f} {r['spine']:>5.2f} {r['hips']:>5.2f} "
              f"{r['knees']:>5.2f} " + " ".join(f"{r['leg_' + leg]:.2f}" for leg in LEGS)
              + f" {r['legs']:>4} {r['diag']:>5.2f} {r['lr']:>5.2f} {r['rise_cm']:>5.1f}"
              f"{fall}  {', '.join(r['labels'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
