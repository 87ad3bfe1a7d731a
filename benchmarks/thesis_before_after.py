"""Two thesis sweeps side by side, run by run: the effect of one change (seed 002, 4.4: the
anti-cheat sensor added to the new physics of 4.3).

The two sweeps name their runs alike (``BasicFunc01`` in both) and give a run of one name
the same seed, so each pair differs only in the change. Where no individual of a run ever
met the change (no back ever touched the ground), the two runs are the same to the last
bit; the rest show what the change did. Printed: each pair's best fitness and labels,
whether they are identical, and for each sweep the mean, median, best and the number of
champions that carry a label; then a Wilcoxon signed-rank test of the pairs (scipy) and,
for comparison with the thesis's own tables, a Mann-Whitney U test of the two sets. It
reads each run's ``best.json`` as data.

    python benchmarks/thesis_before_after.py BEFORE_DIR AFTER_DIR [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path
from typing import Any


def champions(folder: Path) -> dict[str, dict[str, Any]]:
    """Each finished run's best fitness and labels, by run name."""
    out = {}
    for best in sorted(folder.glob("*/best.json")):
        data = json.loads(best.read_text())
        out[best.parent.name] = {"fitness": float(data["fitness"]),
                                 "labels": (data.get("info") or {}).get("labels") or []}
    return out


def compare(before: Path, after: Path) -> dict[str, Any]:
    from scipy.stats import mannwhitneyu, wilcoxon

    b, a = champions(before), champions(after)
    names = [n for n in b if n in a]
    pairs = [{"run": n, "before": b[n]["fitness"], "after": a[n]["fitness"],
              "before_labels": b[n]["labels"], "after_labels": a[n]["labels"],
              "identical": b[n]["fitness"] == a[n]["fitness"]} for n in names]

    def side(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
        f = [rows[n]["fitness"] for n in names]
        best = max(names, key=lambda n: rows[n]["fitness"]) if names else None
        return {"mean": statistics.fmean(f) if f else float("nan"),
                "median": statistics.median(f) if f else float("nan"),
                "best": best, "best_fitness": rows[best]["fitness"] if best else float("nan"),
                "labelled": sum(bool(rows[n]["labels"]) for n in names)}

    diff = [p["after"] - p["before"] for p in pairs]
    w = (wilcoxon([p["after"] for p in pairs], [p["before"] for p in pairs])
         if any(diff) else None)
    u = mannwhitneyu([p["after"] for p in pairs], [p["before"] for p in pairs],
                     alternative="two-sided") if pairs else None
    return {"pairs": pairs, "before": side(b), "after": side(a),
            "identical": sum(p["identical"] for p in pairs),
            "wilcoxon_p": float(w.pvalue) if w is not None else None,
            "mannwhitney_u": float(u.statistic) if u is not None else None,
            "mannwhitney_p": float(u.pvalue) if u is not None else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    r = compare(args.before, args.after)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"{'run':<18} {'before':>9} {'after':>9}  same  labels before -> after")
    for p in r["pairs"]:
        print(f"{p['run']:<18} {p['before']:>9.4f} {p['after']:>9.4f}  "
              f"{'yes ' if p['identical'] else 'no  '}  "
              f"{', '.join(p['before_labels']) or '-'} -> {', '.join(p['after_labels']) or '-'}")
    for k in ("before", "after"):
        s = r[k]
        print(f"{k}: mean {s['mean']:.3f}, median {s['median']:.3f}, best {s['best']} "
              f"{s['best_fitness']:.4f}, {s['labelled']} of {len(r['pairs'])} labelled")
    print(f"identical pairs: {r['identical']} of {len(r['pairs'])}")
    wp = "-" if r["wilcoxon_p"] is None else f"{r['wilcoxon_p']:.3g}"
    print(f"Wilcoxon signed-rank p = {wp}; Mann-Whitney U = {r['mannwhitney_u']:g}, "
          f"p = {r['mannwhitney_p']:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
