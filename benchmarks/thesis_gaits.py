"""How the champions of a thesis sweep move: each joint's swing over the walk, from replays.

Seed 002 (``002_42885cbe6f1d3b39.txt``, 4.2.2) describes its champions' gaits in words: the
Basic runs moved "by twisting the central joint, and helping slightly with the other legs".
This script puts a number on that for every finished run of a sweep folder: for each joint,
the peak-to-peak swing of its angle over the champion's replay (the link's rotation relative
to its parent about the joint axis, from ``replay.npz``), as a share of the joint's range;
the spine, and the mean of the four hips and of the four knees. It reads the replays as data
(``Replay.load``; nothing is unpickled).

    python benchmarks/thesis_gaits.py SWEEP_DIR [--json]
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


def swings(replay_path: Path) -> dict[str, float]:
    """Each joint's peak-to-peak swing over the replay, as a share of its range."""
    from evobots.sim.replay import Replay

    r = Replay.load(replay_path)
    names = [lk.name for lk in r.plan.links]
    out = {}
    for i, lk in enumerate(r.plan.links):
        if lk.parent is None or lk.joint is None or lk.joint.kind != "hinge":
            continue
        rel = _qmul(_conj(r.quat[:, names.index(lk.parent)]), r.quat[:, i])
        # Relative to the first frame, so the joint's fixed placement drops out.
        moved = _qmul(_conj(np.repeat(rel[:1], len(rel), axis=0)), rel)
        angle = 2 * np.arctan2(moved[:, 1:] @ np.asarray(lk.joint.axis, float), moved[:, 0])
        span = lk.joint.upper - lk.joint.lower
        out[lk.joint.name] = float((angle.max() - angle.min()) / span) if span > 0 else 0.0
    return out


def summarise(folder: Path) -> list[dict[str, Any]]:
    rows = []
    for run in sorted(p for p in folder.iterdir() if (p / "replay.npz").exists()
                      and (p / "best.json").exists()):
        best = json.loads((run / "best.json").read_text())
        sw = swings(run / "replay.npz")
        rows.append({
            "run": run.name, "fitness": best.get("fitness"),
            "labels": (best.get("info") or {}).get("labels") or [],
            "spine": sw.get("spine", float("nan")),
            "hips": float(np.mean([v for k, v in sw.items() if k.endswith("hip")])),
            "knees": float(np.mean([v for k, v in sw.items() if k.endswith("knee")])),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = summarise(args.folder)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("swing over the walk, peak to peak, as a share of the joint's range")
    print(f"{'run':<12} {'fitness':>8} {'spine':>6} {'hips':>6} {'knees':>6}  labels")
    for r in rows:
        print(f"{r['run']:<12} {r['fitness']:>8.4f} {r['spine']:>6.2f} {r['hips']:>6.2f} "
              f"{r['knees']:>6.2f}  {', '.join(r['labels'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
