"""Fitness plots: seed 000's graph (max red, mean green, min blue, every individual a dot).

Figures are made with matplotlib's object API (``Figure`` + its Agg canvas), never pyplot:
drawing a file must not switch the backend of a user's notebook or open a window.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure


def plot_fitness(
    rows: Sequence[dict[str, Any]],
    individuals: Sequence[np.ndarray],
    path: Path,
    title: str = "",
    dot_color: str = "gold",
) -> Path:
    """Per generation: max (red), mean (green), min (blue); each individual a faint dot."""
    fig = fitness_figure(rows, individuals, title, dot_color)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def fitness_figure(rows: Sequence[dict[str, Any]], individuals: Sequence[np.ndarray],
                   title: str = "", dot_color: str = "gold") -> Figure:
    """The figure :func:`plot_fitness` saves: three lines and one collection of dots."""
    gens = np.array([r["generation"] for r in rows], dtype=float)
    fig = Figure(figsize=(8, 4.5), dpi=110)
    ax = fig.subplots()
    xs, ys = _dots(gens, individuals)
    if len(xs):
        # One collection for every dot: a (1+4)-ES of 100,000 generations is not 100,000
        # scatter calls.
        ax.scatter(xs, ys, s=6, color=dot_color, alpha=0.6, linewidths=0, zorder=1)
    ax.plot(gens, [r["best"] for r in rows], color="red", lw=1.8, label="max", zorder=3)
    ax.plot(gens, [r["mean"] for r in rows], color="green", lw=1.5, label="mean", zorder=3)
    ax.plot(gens, [r["min"] for r in rows], color="blue", lw=1.2, label="min", zorder=3)
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.25)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


#: Individuals drawn as dots at most; beyond it only every k-th generation's are drawn (a
#: picture cannot show more, and drawing them would take minutes).
MAX_DOTS = 100_000


def _dots(gens: np.ndarray, individuals: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Every individual's (generation + a small spread, fitness), of every generation or,
    past :data:`MAX_DOTS`, of evenly spaced generations."""
    pairs = [(g, np.asarray(f, dtype=float)) for g, f in zip(gens, individuals, strict=False)
             if len(f)]
    total = sum(len(f) for _, f in pairs)
    step = max(1, -(-total // MAX_DOTS))
    xs, ys = [], []
    for g, fit in pairs[::step]:
        xs.append(g + (np.linspace(-0.15, 0.15, len(fit)) if len(fit) > 1 else np.zeros(1)))
        ys.append(fit)
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(ys)
