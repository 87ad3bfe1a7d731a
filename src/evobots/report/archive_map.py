"""archive.png: a map of elites as a picture (its coverage, where the good behaviours are,
and which elites carry cheat labels).

Two measure dimensions draw as a heatmap of the cells (a grid's cells, or a CVT's regions,
each pixel coloured by the elite of the nearest centroid); more draw as a grid of 2-D
slices, each bin showing the best elite projected onto that pair of dimensions; one as
fitness against the measure. Elites carrying any label (``airborne``, ``back-contact``,
``fell``...) are circled in red, with their share and the commonest labels in the title: a
map of cheats shows as one.
"""

from __future__ import annotations

from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

#: Pixels along each side of a CVT heatmap; bins along each side of a slice.
PIXELS, BINS = 300, 24
#: At most this many dimensions are sliced (their pairs are drawn).
MAX_SLICED = 5


def _cell_image(arrays: dict[str, np.ndarray], i: int, j: int) -> np.ndarray:
    """The heatmap of dimensions (i, j) of a 2-D map: each pixel the fitness of the elite
    in its cell (NaN where the cell is empty)."""
    lo, hi = arrays["ranges"][:, 0], arrays["ranges"][:, 1]
    fitness, cells = arrays["fitness"], arrays["cell"]
    if str(arrays["kind"]) == "grid":
        dims = arrays["grid"]
        image = np.full(int(np.prod(dims)), np.nan)
        image[cells] = fitness
        # ribs numbers grid cells in row-major order of the dimensions.
        return image.reshape(tuple(int(d) for d in dims)).T
    from scipy.spatial import cKDTree

    xs = np.linspace(lo[i], hi[i], PIXELS)
    ys = np.linspace(lo[j], hi[j], PIXELS)
    gx, gy = np.meshgrid(xs, ys)
    nearest = cKDTree(arrays["centroids"]).query(np.column_stack([gx.ravel(), gy.ravel()]))[1]
    by_cell = np.full(int(arrays["cells"]), np.nan)
    by_cell[cells] = fitness
    return by_cell[nearest].reshape(PIXELS, PIXELS)


def _slice_image(arrays: dict[str, np.ndarray], i: int, j: int) -> np.ndarray:
    """The best elite in each bin of dimensions (i, j) (NaN where none falls)."""
    lo, hi = arrays["ranges"][:, 0], arrays["ranges"][:, 1]
    m, fitness = arrays["measures"], arrays["fitness"]
    bi = np.clip(((m[:, i] - lo[i]) / (hi[i] - lo[i]) * BINS).astype(int), 0, BINS - 1)
    bj = np.clip(((m[:, j] - lo[j]) / (hi[j] - lo[j]) * BINS).astype(int), 0, BINS - 1)
    image = np.full((BINS, BINS), -np.inf)
    np.maximum.at(image, (bj, bi), fitness)
    image[np.isinf(image)] = np.nan
    return image


def archive_figure(arrays: dict[str, np.ndarray], title: str = "") -> Figure:
    names = [str(n) for n in arrays["measure_names"]]
    ranges = arrays["ranges"]
    d = len(names)
    fitness, measures = arrays["fitness"], arrays["measures"]
    labels = np.asarray(arrays.get("labels", np.zeros((len(fitness), 0))), dtype=bool)
    label_names = [str(x) for x in arrays.get("label_names", [])]
    flagged = (labels.any(axis=1) if labels.ndim == 2 and labels.shape[1]
               else np.zeros(len(fitness), dtype=bool))
    pairs = list(combinations(range(min(d, MAX_SLICED)), 2)) if d > 1 else []
    cols = 1 if len(pairs) <= 1 else min(3, len(pairs))
    rows = max(1, -(-len(pairs) // cols))
    fig = Figure(figsize=(4.6 * cols + 0.8, 4.0 * rows + 0.6), dpi=100)
    finite = fitness[np.isfinite(fitness)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    cells = int(arrays["cells"])
    share = f"{len(fitness)} of {cells} cells ({100 * len(fitness) / max(cells, 1):.1f}%)"
    best = f", best {vmax:.4g}" if finite.size else ""
    cheats = ""
    if flagged.any():
        counts = sorted(((int(labels[:, k].sum()), name) for k, name in
                         enumerate(label_names) if labels[:, k].any()), reverse=True)
        common = ", ".join(f"{name} {c}" for c, name in counts[:3])
        cheats = (f"\n{int(flagged.sum())} elites labelled ({100 * flagged.mean():.0f}%, "
                  f"circled red): {common}")
    fig.suptitle(f"{title}\n{share}{best}{cheats}" if title else f"{share}{best}{cheats}",
                 fontsize=10)
    image: Any = None
    if d == 1:
        ax = fig.add_subplot(1, 1, 1)
        image = ax.scatter(measures[:, 0], fitness, c=fitness, s=12, cmap="viridis",
                           vmin=vmin, vmax=vmax)
        ax.scatter(measures[flagged, 0], fitness[flagged], s=40, facecolors="none",
                   edgecolors="red", linewidths=0.8)
        ax.set_xlim(*ranges[0])
        ax.set_xlabel(names[0])
        ax.set_ylabel("fitness")
    for k, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(rows, cols, k + 1)
        img = _cell_image(arrays, i, j) if d == 2 else _slice_image(arrays, i, j)
        image = ax.imshow(img, origin="lower", aspect="auto", cmap="viridis", vmin=vmin,
                          vmax=vmax, interpolation="nearest",
                          extent=(ranges[i, 0], ranges[i, 1], ranges[j, 0], ranges[j, 1]))
        if flagged.any():
            ax.scatter(measures[flagged, i], measures[flagged, j], s=18, facecolors="none",
                       edgecolors="red", linewidths=0.7)
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[j])
        ax.set_facecolor("#eeeeee")
    if image is not None:
        fig.colorbar(image, ax=fig.axes, label="fitness", shrink=0.85)
    return fig


def plot_archive(arrays: dict[str, np.ndarray], out: Path, title: str = "") -> Path:
    """Draw a map of elites (the arrays of a run's ``archive.npz``) to ``out``."""
    fig = archive_figure(arrays, title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
