"""adapt.png: the trials of one damage recovery, predicted against measured.

Each trial's elite is drawn at what the map and the trials before it predicted (open
circle) and what it scored on the damaged robot (filled), beside the fitness it had on the
intact robot (grey); the best so far is a line, and the intact champion's fitness on the
damaged robot, what the robot would do without adapting, a dashed one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure


def trials_figure(trials: list[dict[str, Any]], damage: str, baseline: float | None = None,
                  title: str = "") -> Figure:
    fig = Figure(figsize=(7.5, 4.2), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    n = np.arange(1, len(trials) + 1)
    measured = np.array([t["measured"] for t in trials], dtype=np.float64)
    ax.scatter(n, [t["intact"] for t in trials], color="#bbbbbb", s=22, label="intact robot")
    ax.scatter(n, [t["predicted"] for t in trials], facecolors="none", edgecolors="tab:orange",
               s=40, label="predicted")
    ax.scatter(n, measured, color="tab:blue", s=28, label="measured, damaged", zorder=3)
    ax.step(n, np.maximum.accumulate(measured), where="post", color="tab:blue", lw=1.2,
            label="best so far")
    if baseline is not None:
        ax.axhline(baseline, color="tab:red", ls="--", lw=1,
                   label=f"intact champion, damaged ({baseline:.3g})")
    ax.set_xlabel("trial")
    ax.set_ylabel("fitness")
    ax.set_xticks(n if len(n) <= 20 else np.linspace(1, len(n), 10).round())
    ax.set_title(f"{title}\n{damage}: best {measured.max():.4g} after {len(trials)} trials"
                 if title else f"{damage}: best {measured.max():.4g} after {len(trials)} trials",
                 fontsize=10)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def plot_trials(trials: list[dict[str, Any]], out: Path, damage: str,
                baseline: float | None = None, title: str = "") -> Path:
    fig = trials_figure(trials, damage, baseline, title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
