"""robustness.png: a champion's fitness across the reality gap, one panel per engine.

Each panel is the histogram of the perturbed robots' fitness, with the nominal robot's (a
solid line) and the 10th percentile (dashed), whose ratio is the transfer score
(:mod:`evobots.runs.robustness`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator


def robustness_figure(engines: list[dict[str, Any]], gap: str, title: str = "") -> Figure:
    fig = Figure(figsize=(4.2 * max(1, len(engines)) + 0.8, 3.6), dpi=100)
    axes = fig.subplots(1, max(1, len(engines)), squeeze=False)[0]
    for ax, e in zip(axes, engines, strict=False):
        s = np.asarray(e["samples"], dtype=np.float64)
        ax.hist(s, bins=min(30, max(5, len(s) // 3)), color="tab:blue", alpha=0.75,
                label=f"{len(s)} perturbed robots")
        ax.axvline(e["nominal"], color="black", lw=1.5, label=f"nominal {e['nominal']:.3g}")
        ax.axvline(e["p10"], color="tab:red", ls="--", lw=1.2,
                   label=f"10th percentile {e['p10']:.3g}")
        ax.set_title(f"{e['engine']}: transfer {e['transfer']:.3f}", fontsize=10)
        ax.set_xlabel("fitness")
        ax.set_ylabel("robots")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=7, loc="best", framealpha=0.85)
    fig.suptitle(f"{title}\n{gap}" if title else gap, fontsize=9)
    fig.tight_layout()
    return fig


def plot_robustness(engines: list[dict[str, Any]], out: Path, gap: str,
                    title: str = "") -> Path:
    fig = robustness_figure(engines, gap, title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
